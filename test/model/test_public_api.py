"""The notebook API: lazy top-level names, one argument order, strouhal, and the docstring
examples (run here as doctests)."""
import dataclasses
import doctest
import importlib
import inspect
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import flapping_ros
from flapping_ros.model.constants import PAPER
from flapping_ros.model.dynamics import equations_of_motion
from flapping_ros.model.return_map import terminal_state
from flapping_ros.util.errors import FlappingInputError

#: Modules whose public functions must follow (mass, amplitude, re_f, *, constants=, v0=).
ORDERED_MODULES = (
    'flapping_ros.model.coefficients', 'flapping_ros.model.dynamics',
    'flapping_ros.model.growth_fit', 'flapping_ros.model.inputs',
    'flapping_ros.model.integrate', 'flapping_ros.model.return_map',
    'flapping_ros.model.scaling', 'flapping_ros.model.solution',
    'flapping_ros.model.stability', 'flapping_ros.studies.bifurcation',
    'flapping_ros.studies.parameter_maps', 'flapping_ros.studies.sensitivity',
    'flapping_ros.studies.stepwise_sweeps', 'flapping_ros.paper.data',
)
#: Modules whose docstring Examples are part of the API documentation.
DOCTEST_MODULES = ('flapping_ros', 'flapping_ros.model.constants', 'flapping_ros.model.scaling',
                   'flapping_ros.model.stability', 'flapping_ros.model.integrate',
                   'flapping_ros.model.return_map', 'flapping_ros.model.solution')
INPUTS = ('mass', 'amplitude', 're_f')


def _public_callables(module):
    for name, obj in vars(module).items():
        if name.startswith('_') or getattr(obj, '__module__', None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr == '__init__' and dataclasses.is_dataclass(obj):
                    continue   # a record's fields, not a call with inputs
                if inspect.isfunction(member) and (attr == '__init__' or not attr.startswith('_')):
                    yield f'{name}.{attr}', member


def signature_problems(name, func):
    """What is wrong with one signature (empty list: it follows the rule)."""
    params = inspect.signature(func).parameters
    problems = []
    if 'c' in params:
        problems.append(f'{name}: constants must be named `constants`, not `c`')
    if 'constants' in params and params['constants'].kind is not inspect.Parameter.KEYWORD_ONLY:
        problems.append(f'{name}: `constants` must be keyword-only')
    order = [p for p in params if p in INPUTS]
    if order != [p for p in INPUTS if p in order]:
        problems.append(f'{name}: inputs in the order {order}, not (mass, amplitude, re_f)')
    positional = [p for p, v in params.items() if v.kind in (
        inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    if 'v0' in params and 'mass' in params and positional and positional[0] != 'v0' and \
            params['v0'].kind is not inspect.Parameter.KEYWORD_ONLY:
        problems.append(f'{name}: v0 must be keyword-only (or the first, state, argument)')
    return problems


def test_the_signature_rule_catches_drift():
    def drifted(vx, re_f, amplitude, c=PAPER):
        pass

    def fine(t, vx, mass, amplitude, re_f, *, constants=PAPER, v0=0.01):
        pass

    def positional_v0(mass, amplitude, re_f, v0=0.01):
        pass

    assert len(signature_problems('drifted', drifted)) == 2
    assert signature_problems('fine', fine) == []
    assert len(signature_problems('positional_v0', positional_v0)) == 1


@pytest.mark.parametrize('module_name', ORDERED_MODULES)
def test_public_functions_take_mass_amplitude_re_f_then_keyword_constants(module_name):
    module = importlib.import_module(module_name)
    checked = list(_public_callables(module))
    assert checked, f'{module_name} has no public functions'
    problems = [p for name, func in checked for p in signature_problems(name, func)]
    assert problems == []


def test_positional_constants_are_refused_not_silently_taken_as_an_input():
    from flapping_ros.model.stability import tau_prime
    with pytest.raises(TypeError):
        tau_prime(1.0, 1.0, 100.0, PAPER)


def test_import_and_the_record_replay_nodes_do_not_load_scipy_or_matplotlib():
    code = ('import json, sys, flapping_ros, flapping_ros.ros.record_node, '
            'flapping_ros.ros.replay_node; '
            'print(json.dumps(sorted(m for m in sys.modules '
            'if m.split(".")[0] in ("scipy", "matplotlib"))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert json.loads(out) == []
    lazy = ('import json, sys, flapping_ros; flapping_ros.strouhal; '
            'print(json.dumps("scipy" in sys.modules))')
    used = subprocess.run([sys.executable, '-c', lazy], capture_output=True, text=True,
                          timeout=120, check=True).stdout
    assert json.loads(used) is True   # the name loads its module when first used


def test_every_public_name_resolves_and_is_listed():
    for name in flapping_ros.__all__:
        assert getattr(flapping_ros, name) is not None
        assert name in dir(flapping_ros)
    assert flapping_ros.PAPER_CONSTANTS is PAPER
    assert flapping_ros.strouhal.__module__ == 'flapping_ros.model.solution'
    with pytest.raises(AttributeError, match='no_such_name'):
        flapping_ros.no_such_name   # noqa: B018


@pytest.mark.parametrize('module_name', DOCTEST_MODULES)
def test_docstring_examples_run(module_name):
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, module_name) if t.examples]
    assert tests, f'{module_name} has no Examples'
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0 and result.attempted > 0


def test_strouhal_broadcasts_and_matches_terminal_state_element_by_element():
    mass = np.array([[0.5], [2.0]])              # (2, 1)
    amplitude = np.array([0.5, 1.5])             # (2,)
    re_f = 3.0e3
    got = flapping_ros.strouhal(mass, amplitude, re_f)
    assert got.shape == (2, 2)
    for i, j in np.ndindex(got.shape):
        expected = terminal_state(mass[i, 0], amplitude[j], re_f).strouhal
        assert got[i, j] == pytest.approx(expected, rel=1e-7)
    # a stationary plate (Re_f far below Re_f* = 25) and a flying one, broadcast in Re_f
    mixed = flapping_ros.strouhal(1.0, 1.0, [5.0, 3.0e3])
    assert mixed[0] == math.inf and math.isfinite(mixed[1])
    assert isinstance(flapping_ros.strouhal(1.0, 1.0, 5.0), float)


def test_strouhal_against_an_independent_solve_ivp_fixed_point():
    mass, amplitude, re_f = 1.0, 0.8, 2.0e3

    def half_stroke(v):
        sol = solve_ivp(equations_of_motion, (0.0, 0.5), [0.0, v], method='DOP853',
                        rtol=1e-12, atol=1e-14, args=(mass, amplitude, re_f))
        return sol.y[1, -1], 2.0 * sol.y[0, -1]

    # bracket of the fixed point from the return-map solver; brentq checks the sign change
    near = terminal_state(mass, amplitude, re_f).branch.speed_at_stroke_start
    v_star = brentq(lambda v: half_stroke(v)[0] - v, 0.99 * near, 1.01 * near, xtol=1e-13)
    expected = 2.0 * amplitude / half_stroke(v_star)[1]
    assert flapping_ros.strouhal(mass, amplitude, re_f) == pytest.approx(expected, rel=1e-7)


@pytest.mark.parametrize('args', [(0.0, 1.0, 100.0), (1.0, math.nan, 100.0),
                                  (1.0, [1.0, -1.0], 100.0), (1e-9, 1.0, 100.0)])
def test_strouhal_refuses_bad_inputs_in_one_line(args):
    with pytest.raises(FlappingInputError) as error:
        flapping_ros.strouhal(*args)
    assert '\n' not in str(error.value)


def test_solve_returns_what_the_cli_prints_and_agrees_with_its_parts():
    from flapping_ros.model.stability import critical_re_f_eq_5_2, tau_prime_eq_5_3
    solution = flapping_ros.solve(1.0, 1.0, 1.0e3)
    assert solution.tau_prime == pytest.approx(float(tau_prime_eq_5_3(1.0, 1.0, 1.0e3)),
                                               rel=1e-9)
    assert solution.re_f_star_eq_5_2 == pytest.approx(critical_re_f_eq_5_2())
    assert solution.strouhal == terminal_state(1.0, 1.0, 1.0e3).strouhal
    as_dict = solution.as_dict()
    assert as_dict['strouhal'] == solution.strouhal
    assert as_dict['inputs']['constants'] == PAPER.as_dict()
    assert [b['strouhal'] for b in as_dict['branches']] == [b.strouhal
                                                           for b in solution.branches]
    with pytest.raises(Exception):
        solution.strouhal = 0.0   # frozen
