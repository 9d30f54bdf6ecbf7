"""Every node executable refuses bad ROS arguments with one line and exit status 2."""
import subprocess

import pytest
from helpers.processes import venv_bin

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('command', [['sim'], ['record'], ['replay', 'somewhere'],
                                     ['flapping-ros', 'sim'], ['flapping-ros', 'record'],
                                     ['foxglove'], ['flapping-ros', 'foxglove']])
@pytest.mark.parametrize('ros_args', [['--ros-args', '-r'], ['--ros-args', '-p'],
                                      ['--ros-args', '--bogus']])
def test_bad_ros_arguments_are_one_line(command, ros_args, ros_env):
    result = subprocess.run([venv_bin(command[0]), *command[1:], *ros_args], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert 'bad ROS arguments' in lines[0] and 'Traceback' not in result.stderr


@pytest.mark.parametrize('how', ['-p', '--params-file'])
def test_sim_refuses_a_dt_off_the_quarter_stroke_grid(how, ros_env, tmp_path):
    """``sim --ros-args -p dt:=0.02`` (0.25 / 0.02 = 12.5 steps per quarter stroke): read
    through public rclpy API, validated by the one dt rule, refused with one line, exit 2."""
    from flapping_ros.model.integrate import STEP_RULE

    if how == '-p':
        ros_args = ['-p', 'dt:=0.02']
    else:
        path = tmp_path / 'dt.yaml'
        path.write_text('/**/flapping_sim:\n  ros__parameters:\n    dt: 0.02\n')
        ros_args = ['--params-file', str(path)]
    result = subprocess.run([venv_bin('sim'), '--ros-args', *ros_args], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith('sim: error: bad start-up parameter: dt = 0.02 '), lines[0]
    assert STEP_RULE in lines[0] and 'Traceback' not in result.stderr


def test_the_dt_rule_has_one_home():
    """The settings' refusal, the node's descriptor and the stepper use the same rule."""
    from flapping_ros.model.integrate import STEP_RULE, FixedStepStepper
    from flapping_ros.rig.settings import SIM_PARAMETERS, SimSettings
    from flapping_ros.ros.sim_parameters import descriptor
    from flapping_ros.util.errors import FlappingInputError

    assert descriptor(SIM_PARAMETERS['dt']).additional_constraints == STEP_RULE
    assert STEP_RULE in SIM_PARAMETERS['dt'].description
    for refuse in (lambda: SimSettings(dt=0.02), lambda: FixedStepStepper(1.0, 1.0, 1e4, dt=0.02)):
        with pytest.raises(FlappingInputError, match='does not divide a quarter stroke') as info:
            refuse()
        assert STEP_RULE in str(info.value)
    assert SimSettings(dt=0.0025).steps_per_period == 400    # 1/(4k), k = 100: accepted


def test_start_up_values_are_read_through_public_rclpy_api_only():
    """No module of the package reads rclpy's private ``_parameter_overrides`` (issue 8)."""
    import pathlib

    import flapping_ros

    package = pathlib.Path(flapping_ros.__file__).parent
    users = [str(path.relative_to(package)) for path in package.rglob('*.py')
             if '_parameter_overrides' in path.read_text()]
    assert users == []
