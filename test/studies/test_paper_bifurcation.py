"""The fold and the branches of the bifurcation diagram, checked against independent integration.

The reference half-stroke map is scipy's solve_ivp at rtol 1e-12 on the literal transcription
of the paper's eq. 2.3/2.4 in test/paper_reference.py (no package model code involved).
"""
import math

import numpy as np
import paper_reference as ref
import pytest
from scipy.integrate import solve_ivp

from flapping_ros.model.return_map import flight_branches
from flapping_ros.studies.bifurcation import (
    HalfStrokeMap,
    bifurcation_diagram,
    branch_re_f,
    find_fold,
    find_folds,
)
from flapping_ros.studies.stepwise_sweeps import stepwise_sweep

pytestmark = pytest.mark.slow


def reference_map_gap(v, mass, amplitude, re_f):
    """G(v) = P(v) - v by tight solve_ivp on the paper's equations, for v > 0."""
    result = solve_ivp(lambda t, y: [ref.acceleration(t, y[0], mass, amplitude, re_f)],
                       (0.0, 0.5), [v], method='DOP853', rtol=1e-12, atol=1e-14)
    assert result.success
    return result.y[0, -1] - v


@pytest.fixture(scope='module')
def fold_m1():
    return find_fold(1.0, 1.0)


def test_fold_is_where_the_flight_state_disappears_to_1e_4(fold_m1):
    """Above the fold by 1e-4 a fixed point exists (G changes sign); below by 1e-4, G < 0 for
    every speed, i.e. P(v) < v: no flight state at all."""
    fold = fold_m1
    assert 18.0 < fold.re_f < 19.5
    assert fold.multiplier == pytest.approx(1.0, abs=1e-4)
    v = fold.speed_at_stroke_start
    above = reference_map_gap(v, 1.0, 1.0, fold.re_f + 1e-4)
    assert above > 0.0
    speeds = np.concatenate([v * np.linspace(0.8, 1.2, 9), np.geomspace(0.05, 15.0, 12)])
    below = [reference_map_gap(s, 1.0, 1.0, fold.re_f - 1e-4) for s in speeds]
    assert max(below) < 0.0
    # and the gap at the fold itself is second order: tiny compared with the change over 1e-4
    at = reference_map_gap(v, 1.0, 1.0, fold.re_f)
    assert abs(at) < 0.05 * above


def test_branches_match_the_core_fixed_points_and_are_subcritical():
    diagram = bifurcation_diagram(1.0, 1.0, re_f_max=200.0)
    assert diagram.criticality == 'subcritical'
    assert diagram.re_f_star == pytest.approx(25.0, abs=1e-6)
    low, high = diagram.hysteresis_window
    assert low == pytest.approx(diagram.fold.re_f) and high == diagram.re_f_star
    # At Re_f = 20 the core's root finder (a different algorithm) finds two branches,
    # unstable (slower) and stable; R(v) puts both speeds at Re_f = 20, and the diagram's
    # curve passes through their St values.
    branches = flight_branches(1.0, 1.0, 20.0)
    assert [b.stable for b in branches] == [False, True]
    speeds = [b.speed_at_stroke_start for b in branches]
    assert branch_re_f(speeds, HalfStrokeMap(1.0, 1.0)) == pytest.approx([20.0, 20.0], abs=1e-6)
    for b in branches:
        side = (diagram.stable == b.stable) & (np.abs(diagram.re_f - 20.0) < 0.5)
        assert np.min(np.abs(diagram.strouhal[side] / b.strouhal - 1.0)) < 0.02
    # stability follows the slope of R(v): increasing R(v) <=> multiplier < 1
    slope = np.gradient(diagram.re_f, diagram.speed)
    clear = np.abs(diagram.multiplier - 1.0) > 1e-3
    assert np.all((slope[clear] > 0) == diagram.stable[clear])


def test_fold_depends_on_a_over_m_only():
    """Exact similarity u = v/A: (M, A) and (kM, kA) share the fold Re_f and St."""
    a = find_folds(0.5, 0.5)[0]
    b = find_folds(2.0, 2.0)[0]
    assert a.re_f == pytest.approx(b.re_f, abs=1e-6)
    assert a.strouhal == pytest.approx(b.strouhal, rel=1e-5)
    assert b.speed_at_stroke_start == pytest.approx(4 * a.speed_at_stroke_start, rel=1e-5)


def test_stepwise_sweeps_bracket_the_fold_and_re_f_star():
    """The paper's procedure (brute-force solve_ivp, each step from the last speed) loses the
    flight state between the steps around the fold and takes off between those around Re_f*."""
    mass, amplitude = 0.5, 1.0
    fold = find_fold(mass, amplitude)
    # 0.4 apart around the fold; fewer, wider steps up to a take-off well above Re_f*
    # (growth from the resting speed is slow just above it: tau' ~ 1/(Re_f - Re_f*)).
    values = np.round(np.concatenate([np.arange(18.1, 19.8, 0.4), [21.0, 23.0, 24.5, 26.5]]), 6)
    sweep = stepwise_sweep(mass, amplitude, values, workers=2, progress=False)
    assert all(s.state != 'unsettled' for s in sweep.up + sweep.down)
    last_flight, first_rest = sweep.landing
    assert first_rest < fold.re_f < last_flight
    assert last_flight - first_rest == pytest.approx(0.4)
    before, after = sweep.take_off
    assert (before, after) == (24.5, 26.5)
    # hysteresis: inside the window the two sweeps end in different states
    inside = [r for r in values if fold.re_f < r < 25.0]
    up = {s.re_f: s.state for s in sweep.up}
    down = {s.re_f: s.state for s in sweep.down}
    assert inside and all(up[r] == 'stationary' and down[r] == 'flight' for r in inside)
    # the brute-force flight speeds lie on the stable branch of the return map
    step = next(s for s in sweep.down if s.state == 'flight' and s.re_f < 22)
    branch = [b for b in flight_branches(mass, amplitude, step.re_f) if b.stable][-1]
    assert step.strouhal == pytest.approx(branch.strouhal, rel=1e-5)
    assert math.isinf(sweep.up[0].strouhal)
