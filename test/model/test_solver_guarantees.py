"""What `solve` guarantees (issue 12, items 4, 5, 7), each against an independent computation.

* Fixed points right up to the fold, against the bifurcation module's fold and R(v), and
  against the half-stroke map of the paper's literal equations (test/paper_reference.py)
  integrated by solve_ivp at rtol 1e-12.
* Tiny initial speeds (1e-16 .. 1e-6): against a solve_ivp run from that speed on an
  independent transcription of the (renormalised) model written with the complement angle.
* The live rig's stepper near rest: against the exact Floquet multiplier and solve_ivp split
  at the stroke reversals (the kinks), and the take-off Re_f against eq. 5.2.
* Inputs far outside the paper's range are refused in one line; no numpy warning anywhere.
"""
import math
import subprocess
import warnings

import numpy as np
import paper_reference as ref
import pytest
from helpers.processes import venv_bin
from scipy.integrate import solve_ivp

from flapping_ros.model.constants import AeroConstants
from flapping_ros.model.integrate import FixedStepStepper
from flapping_ros.model.return_map import flight_branches, terminal_state
from flapping_ros.model.stability import stationary_multiplier, tau_prime
from flapping_ros.studies.bifurcation import HalfStrokeMap, branch_re_f, find_fold
from flapping_ros.util.errors import FlappingInputError


# --- independent references -----------------------------------------------------------------
def reference_gap(v, mass, amplitude, re_f):
    """G(v) = P(v) - v: the paper's literal eq. 2.3/2.4, solve_ivp DOP853 at rtol 1e-12."""
    result = solve_ivp(lambda t, y: [ref.acceleration(t, y[0], mass, amplitude, re_f)],
                       (0.0, 0.5), [v], method='DOP853', rtol=1e-12, atol=1e-14 * v)
    assert result.success
    return result.y[0, -1] - v


def _blend(alpha):
    """The paper's f renormalised, zero at 90 deg (docs/model.md 'Flight in every direction')."""
    return (ref.f(alpha) - ref.f(math.pi / 2)) / (1.0 - ref.f(math.pi / 2))


def rest_safe_acceleration(t, vx, mass, amplitude, re_f):
    """Eq. 2.3 for v_x > 0 with the renormalised blend, written with the complement angle
    beta = 90 deg - alpha = atan(v_x/|v_y|) so that it stays exact for v_x/|v_y| << 1e-16
    (sin 2 alpha = sin 2 beta, sin^2 alpha = cos^2 beta, sin alpha = cos beta)."""
    vy = abs(2.0 * math.pi * amplitude * math.cos(2.0 * math.pi * t))
    speed = math.hypot(vx, vy)
    beta = math.atan2(vx, vy)
    f = _blend(math.pi / 2 - beta)
    c_l = f * ref.C_L_I * math.cos(beta) + (1 - f) * ref.C_L_PI4 * math.sin(2 * beta)
    # |v| C_D with Re = Re_f |v| / A multiplied out: |v| / sqrt(Re) = sqrt(|v| A / Re_f)
    speed_cd = (f * ((ref.C_D_0_FT * speed + ref.C_D_0_SF * math.sqrt(speed * amplitude / re_f))
                     + ref.C_D_I * math.cos(beta) ** 2 * speed)
                + (1 - f) * (ref.C_D_PI2_HR * speed + ref.C_D_PI2_LR * amplitude / re_f)
                * math.cos(beta) ** 2)
    return (speed * c_l * vy - speed_cd * vx) / (2.0 * mass)


def ivp_between_reversals(v0, mass, amplitude, re_f, t_end, rtol=1e-12):
    """v_x'(t_end) from v_x'(0) = v0 by solve_ivp, restarted at every stroke reversal
    t' = 1/4 + k/2 (the kink of |v_y|), so no step straddles it."""
    edges = np.concatenate([[0.0], np.arange(0.25, t_end, 0.5), [t_end]])
    v = v0
    for a, b in zip(edges[:-1], edges[1:]):
        result = solve_ivp(lambda t, y: [rest_safe_acceleration(t, y[0], mass, amplitude,
                                                                re_f)],
                           (a, b), [v], method='DOP853', rtol=rtol, atol=1e-14 * v)
        assert result.success
        v = result.y[0, -1]
    return v


# --- A: branches right up to the fold ---------------------------------------------------------
@pytest.fixture(scope='module', params=[(1.0, 1.0), (2.0, 0.5), (0.25, 1.0)],
                ids=['A/M=1', 'A/M=0.25', 'A/M=4'])
def fold(request):
    mass, amplitude = request.param
    return mass, amplitude, find_fold(mass, amplitude)


@pytest.mark.slow
@pytest.mark.parametrize('offset', [1e-4, 1e-3, 1e-2, 5e-2])
def test_both_branches_are_found_just_above_the_fold(fold, offset):
    mass, amplitude, f = fold
    re_f = f.re_f + offset
    branches = flight_branches(mass, amplitude, re_f)
    assert len(branches) == 2, f'fold at {f.re_f}: expected two branches at +{offset}'
    slow, fast = branches
    assert not slow.stable and fast.stable
    # bifurcation module: each speed is a fixed point at exactly R(v) = Re_f, and the two
    # straddle the fold speed (R's minimum)
    v1, v2 = slow.speed_at_stroke_start, fast.speed_at_stroke_start
    assert v1 < f.speed_at_stroke_start < v2
    r = branch_re_f([v1, v2], HalfStrokeMap(mass, amplitude))
    np.testing.assert_allclose(r, re_f, rtol=0, atol=2e-5 * offset ** 0.5 + 1e-7)
    # independent map: G > 0 between the two roots, and G changes sign at each root
    # within 2 % of their separation
    gap = v2 - v1
    mid = 0.5 * (v1 + v2)
    assert reference_gap(mid, mass, amplitude, re_f) > 0
    for v in (v1, v2):
        outside = v + (0.02 * gap if v == v2 else -0.02 * gap)
        inside = v + (-0.02 * gap if v == v2 else 0.02 * gap)
        assert reference_gap(outside, mass, amplitude, re_f) < 0
        assert reference_gap(inside, mass, amplitude, re_f) > 0


def test_below_the_fold_there_is_no_branch(fold):
    mass, amplitude, f = fold
    assert flight_branches(mass, amplitude, f.re_f - 1e-3) == []


# --- A: tiny initial speeds ---------------------------------------------------------------------
def test_rest_safe_reference_matches_the_papers_text_away_from_rest():
    for t, vx in ((0.1, 0.3), (0.2, 5.0), (0.3, 1e-3)):
        assert rest_safe_acceleration(t, vx, 1.0, 1.0, 300.0) == pytest.approx(
            ref.acceleration(t, vx, 1.0, 1.0, 300.0), rel=1e-9, abs=1e-12)


@pytest.fixture(scope='module')
def flight_from_paper_start():
    return terminal_state(1.0, 1.0, 1e4)


@pytest.mark.slow
@pytest.mark.parametrize('v0', [1e-16, 1e-12, 1e-6])
def test_tiny_initial_speed_grows_by_the_floquet_rate_to_the_flight_state(
        v0, flight_from_paper_start):
    mass, amplitude, re_f = 1.0, 1.0, 1e4
    state = terminal_state(mass, amplitude, re_f, v0=v0)
    assert state.undetermined is None
    # independent run from v0 itself: 8 half strokes grow by lambda_0^8 (the linear regime),
    # then the orbit reaches the flight state of the return map
    v8 = ivp_between_reversals(v0, mass, amplitude, re_f, 4.0)
    assert v8 / v0 == pytest.approx(stationary_multiplier(mass, amplitude, re_f) ** 8,
                                    rel=1e-6)
    t_grow = 2 * tau_prime(mass, amplitude, re_f) * math.log(10.0 / v0) + 20.0
    t_end = math.ceil(t_grow)
    run = solve_ivp(lambda t, y: [y[1], rest_safe_acceleration(t, y[1], mass, amplitude,
                                                                re_f)],
                    (0.0, t_end + 1.0), [0.0, v0], method='LSODA', rtol=1e-10,
                    atol=[1e-12, 1e-14 * v0], t_eval=[t_end, t_end + 1.0])
    strouhal = 2 * amplitude / (run.y[0, 1] - run.y[0, 0])
    assert strouhal == pytest.approx(flight_from_paper_start.strouhal, rel=1e-6)
    assert state.strouhal == pytest.approx(strouhal, rel=1e-6)
    if v0 < 1e-6:
        assert state.linear_half_strokes == pytest.approx(
            math.log(1e-6 / v0) / math.log(stationary_multiplier(mass, amplitude, re_f)))


def test_tiny_initial_speed_below_re_f_star_decays():
    state = terminal_state(1.0, 1.0, 24.0, v0=1e-12)
    assert state.strouhal == math.inf and state.undetermined is None
    # the unstable branch it must stay below is far above 1e-12
    assert state.all_branches[0].speed_at_stroke_start > 1e-3


# --- C: the live rig near rest --------------------------------------------------------------
def rig_multiplier(re_f, dt, v0=1e-9, mass=1.0, amplitude=1.0):
    stepper = FixedStepStepper(mass, amplitude, re_f, dt=dt, v0=v0)
    n = int(round(0.5 / dt))
    stepper.step(n)
    start = stepper.vx
    stepper.step(n)
    return stepper.vx / start


@pytest.mark.parametrize('dt', [2e-3, 1e-3, 5e-4])
def test_rig_multiplier_near_rest_is_exact_not_first_order(dt):
    # before the fix: 0.996198 / 0.996062 / 0.995994 against 0.995927 (error ~ dt)
    exact = stationary_multiplier(1.0, 1.0, 24.5)
    ivp = ivp_between_reversals(1e-9, 1.0, 1.0, 24.5, 1.0) / ivp_between_reversals(
        1e-9, 1.0, 1.0, 24.5, 0.5)
    assert ivp == pytest.approx(exact, abs=1e-9)
    assert rig_multiplier(24.5, dt) == pytest.approx(exact, abs=1e-9)


def test_rig_take_off_re_f_is_25():
    # ln(multiplier) is affine in 1/Re_f near rest: two rig runs locate its root
    g1, g2 = (math.log(rig_multiplier(r, 1e-3)) for r in (24.0, 26.0))
    x1, x2 = 1 / 24.0, 1 / 26.0
    take_off = 1.0 / (x1 - g1 * (x2 - x1) / (g2 - g1))
    assert take_off == pytest.approx(20.0 / (4 * (2 * 1.0 - 1.8)), abs=1e-3)  # eq. 5.2


@pytest.mark.parametrize('v0', [1e-4, 1e-2, 1.0])
def test_rig_matches_solve_ivp_from_slow_starts(v0):
    exact = ivp_between_reversals(v0, 1.0, 1.0, 24.5, 1.0)
    stepper = FixedStepStepper(1.0, 1.0, 24.5, dt=1e-3, v0=v0)
    stepper.step(1000)
    assert stepper.vx == pytest.approx(exact, rel=1e-6)


# --- B: no silent hang, no warnings -----------------------------------------------------------
def test_far_outside_inputs_are_refused_in_one_line():
    with pytest.raises(FlappingInputError, match=r'A/M = 100000 is outside'):
        flight_branches(1e-3, 100.0, 1e7)
    result = subprocess.run([venv_bin('flapping-ros'), 'solve', '-M', '1e-3', '-A', '100',
                             '--re-f', '1e7'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'A/M = 100000' in lines[0] and '[1e-07, 1000]' in lines[0]
    assert result.stdout == ''
    with pytest.raises(FlappingInputError, match=r'A/M = 1e-08 is outside'):
        terminal_state(1e4, 1e-4, 1e4)


def test_low_re_f_uses_monotonicity_and_says_stationary():
    # P rises with Re_f: no branch at Re_f = 10 means none below (checked directly at 5)
    assert flight_branches(1.0, 1.0, 10.0) == []
    state = terminal_state(1.0, 1.0, 1e-6)
    assert state.strouhal == math.inf and state.stationary_multiplier < 1e-100
    assert all(reference_gap(v, 1.0, 1.0, 5.0) < 0 for v in (0.1, 1.0, 3.8, 10.0))


@pytest.mark.parametrize('delta_s', [5e-324, 1e-300, 1e-6, 1e-3])
def test_a_tiny_stall_width_gives_no_warning_and_a_step_blend(delta_s):
    c = AeroConstants(delta_s=delta_s)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        from flapping_ros.model.coefficients import lift_coefficient, stall_blend
        from flapping_ros.model.dynamics import horizontal_acceleration
        below, above = math.radians(14.0), math.radians(16.0)
        assert stall_blend(below, constants=c) == pytest.approx(1.0, abs=1e-12)
        assert stall_blend(above, constants=c) == pytest.approx(0.0, abs=1e-12)
        assert lift_coefficient(above, 100.0, constants=c) == pytest.approx(math.sin(2 * above))
        horizontal_acceleration(0.1, 0.5, 1.0, 1.0, 100.0, constants=c)
        tau_prime(1.0, 1.0, 100.0, constants=c)
        FixedStepStepper(1.0, 1.0, 100.0, constants=c).step(10)


def test_a_stall_too_narrow_for_the_map_is_refused_with_the_limit():
    with pytest.raises(FlappingInputError, match=r'delta_s = 1e-09 rad is too narrow.*>= 2e-05'):
        flight_branches(1.0, 1.0, 100.0, constants=AeroConstants(delta_s=1e-9))


def test_huge_multiplier_is_inf_without_a_warning():
    c = AeroConstants(c_l_pi4=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert stationary_multiplier(1e-3, 1.0, 1e4, constants=c) == math.inf
