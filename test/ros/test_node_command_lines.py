"""Every node executable refuses bad ROS arguments with one line and exit status 2."""
import subprocess

import pytest
from helpers.processes import venv_bin

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('command', [['sim'], ['record'], ['replay', 'somewhere'],
                                     ['flapping-ros', 'sim'], ['flapping-ros', 'record']])
@pytest.mark.parametrize('ros_args', [['--ros-args', '-r'], ['--ros-args', '-p'],
                                      ['--ros-args', '--bogus']])
def test_bad_ros_arguments_are_one_line(command, ros_args, ros_env):
    result = subprocess.run([venv_bin(command[0]), *command[1:], *ros_args], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert 'bad ROS arguments' in lines[0] and 'Traceback' not in result.stderr
