"""Bad input gets one clear error; `flapping-ros solve` prints what the solvers compute."""
import json
import math
import subprocess

import pytest
from helpers.processes import venv_bin

from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.return_map import flight_branches, terminal_state, terminal_states_batch
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.model.stability import critical_re_f, tau_prime
from flapping_ros.util.errors import FlappingInputError


@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf, 'abc', None])
@pytest.mark.parametrize('position', [0, 1, 2])
def test_solvers_refuse_bad_m_a_re_f(bad, position):
    args = [1.0, 1.0, 100.0]
    args[position] = bad
    with pytest.raises(FlappingInputError):
        terminal_state(*args)
    with pytest.raises(FlappingInputError):
        flight_branches(*args)


def test_batch_refuses_bad_entries():
    with pytest.raises(FlappingInputError, match='re_f'):
        terminal_states_batch(1.0, 1.0, [100.0, math.nan])


@pytest.mark.parametrize('name,value', [('c_l_pi4', math.nan), ('delta_s', 0.0),
                                        ('alpha_s', 2.0), ('c_d_i', -1.0), ('c_l_i', True)])
def test_constants_are_validated(name, value):
    with pytest.raises(FlappingInputError, match=name):
        AeroConstants(**{name: value})
    with pytest.raises(FlappingInputError, match=name):
        PAPER.replace(**{name: value})


def test_constants_are_immutable_and_default_to_the_paper():
    with pytest.raises(Exception):
        PAPER.c_l_pi4 = 2.0
    assert PAPER.as_dict() == {
        'alpha_s': math.radians(15), 'delta_s': math.radians(5), 'c_l_i': 5.0,
        'c_d_0_ft': 0.1, 'c_d_0_sf': 1.3, 'c_d_i': 5.0, 'c_l_pi4': 1.0,
        'c_d_pi2_hr': 1.8, 'c_d_pi2_lr': 20.0}


def test_yaml_loading(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text('aero_constants:\n  c_l_pi4: 1.2\n')
    assert AeroConstants.from_yaml(good) == PAPER.replace(c_l_pi4=1.2)
    flat = tmp_path / 'flat.yaml'
    flat.write_text('c_d_pi2_lr: 10\n')
    assert AeroConstants.from_yaml(flat).c_d_pi2_lr == 10.0
    cases = {'unknown.yaml': ('c_l_pi5: 1.0\n', 'unknown key'),
             'broken.yaml': ('c_l_pi4: [1.0\n', 'not valid YAML'),
             'list.yaml': ('- 1\n- 2\n', 'expected a YAML mapping'),
             'text.yaml': ('c_l_pi4: one\n', 'must be a number')}
    for name, (text, message) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(FlappingInputError, match=message):
            AeroConstants.from_yaml(path)
    with pytest.raises(FlappingInputError, match='no such file'):
        AeroConstants.from_yaml(tmp_path / 'missing.yaml')


def test_rig_dimensions_are_validated():
    with pytest.raises(FlappingInputError, match='chord'):
        RigDimensions(chord=-0.1)
    with pytest.raises(FlappingInputError, match='density'):
        RigDimensions(density=math.nan)


def solve(*args):
    return subprocess.run([venv_bin('flapping-ros'), 'solve', *args], capture_output=True,
                          text=True, timeout=60)


def test_solve_json_reports_what_the_solvers_compute():
    result = solve('--mass', '1', '--amplitude', '1', '--re-f', '20', '--json')
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)  # strict JSON: no NaN/Infinity literals
    assert data['stationary']['stable'] is True
    assert data['stationary']['tau_prime'] == pytest.approx(tau_prime(1, 1, 20))
    assert data['re_f_star'] == pytest.approx(critical_re_f())
    branches = flight_branches(1, 1, 20)
    assert [b['stable'] for b in data['branches']] == [b.stable for b in branches] == [False, True]
    assert data['branches'][1]['strouhal'] == pytest.approx(branches[1].strouhal)
    assert data['strouhal'] == 'inf'  # ends stationary from v0 = 0.01


def test_solve_text_and_constant_override():
    result = solve('-M', '1', '-A', '1', '--re-f', '1e4', '--set', 'c_l_pi4=1.2')
    assert result.returncode == 0, result.stderr
    expected = terminal_state(1, 1, 1e4, constants=PAPER.replace(c_l_pi4=1.2))
    assert f'St = {expected.strouhal:.6g}' in result.stdout
    assert 'Re_f*' in result.stdout and 'stable' in result.stdout


@pytest.mark.parametrize('args,message', [
    (['-M', '0', '-A', '1', '--re-f', '10'], 'must be finite and > 0'),
    (['-M', 'nan', '-A', '1', '--re-f', '10'], 'must be finite and > 0'),
    (['-M', '1', '-A', '1'], 'required'),
    (['-M', '1', '-A', '1', '--re-f', '10', '--set', 'c_l_pi4=x'], 'not a number'),
    (['-M', '1', '-A', '1', '--re-f', '10', '--set', 'bogus=1'], 'unknown aerodynamic constant'),
    (['-M', '1', '-A', '1', '--re-f', '10', '--constants', '/nonexistent.yaml'], 'no such file'),
])
def test_solve_bad_input_is_one_line_and_nonzero(args, message):
    result = solve(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert message in lines[0] and 'Traceback' not in result.stderr
    assert result.stdout == ''


def test_unknown_subcommand():
    result = subprocess.run([venv_bin('flapping-ros'), 'fly'], capture_output=True, text=True)
    assert result.returncode == 2
    assert "unknown command 'fly'" in result.stderr
