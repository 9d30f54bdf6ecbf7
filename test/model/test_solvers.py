"""The fast solvers against brute-force integration with scipy's solve_ivp at tight tolerance."""
import math
from functools import partial

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flapping_ros.model.constants import AeroConstants
from flapping_ros.model.dynamics import equations_of_motion
from flapping_ros.model.integrate import FixedStepStepper, reference_run, run_until_settled
from flapping_ros.model.return_map import (
    flight_branches,
    half_stroke_map,
    terminal_state,
    terminal_states_batch,
)
from flapping_ros.model.stability import (
    critical_re_f,
    critical_re_f_eq_5_2,
    tau_prime,
    tau_prime_eq_5_3,
    tau_prime_star_eq_5_3,
)


def ivp_half_stroke(v0, mass, amplitude, re_f, c=AeroConstants()):
    """v_x'(1/2) from v_x'(0) = v0 with solve_ivp (DOP853, rtol 1e-12): independent of our RK4."""
    sol = solve_ivp(partial(equations_of_motion, constants=c), (0.0, 0.5), [0.0, v0],
                    method='DOP853', rtol=1e-12, atol=1e-14, args=(mass, amplitude, re_f))
    return sol.y[1, -1], 2.0 * sol.y[0, -1]


def fitted_tau_prime(mass, amplitude, re_f, constants=AeroConstants(), half_strokes=8, v0=1e-9):
    """tau' from a log-linear fit to |v_x'| at stroke phases 0, 1/2, 1, ... of a solve_ivp run
    started in the linear regime (the paper's method, Fig. 3b inset)."""
    t = 0.5 * np.arange(half_strokes + 1)
    run = reference_run(mass, amplitude, re_f, t[-1], v0=v0, constants=constants, t_eval=t,
                        atol=1e-22)
    slope = np.polyfit(t, np.log(np.abs(run.y[1])), 1)[0]
    return 1.0 / slope


@pytest.mark.slow
@pytest.mark.parametrize('case', [(1, 1, 1e4), (0.1, 10, 1e5), (10, 10, 1e3), (0.1, 0.1, 300),
                                  (1, 1, 40), (10, 3, 3e4), (0.3, 3, 100)])
def test_terminal_strouhal_matches_long_brute_force_runs(case):
    brute = run_until_settled(*case)
    assert brute.settled
    fast = terminal_state(*case)
    assert fast.strouhal == pytest.approx(brute.strouhal, rel=2e-6)
    batch = terminal_states_batch(*case)
    assert float(batch.strouhal) == pytest.approx(brute.strouhal, rel=2e-6)


@pytest.mark.slow
@pytest.mark.parametrize('case', [(1, 1, 20), (1, 1, 1e4), (0.1, 10, 1e5), (10, 0.1, 30),
                                  (3, 0.3, 22)])
def test_every_branch_is_a_fixed_point_with_the_right_stability(case):
    branches = flight_branches(*case)
    assert branches, 'a flight branch exists for these inputs'
    for branch in branches:
        v = branch.speed_at_stroke_start
        p, mean = ivp_half_stroke(v, *case)
        # RK4 with 200 steps per half stroke: ~1e-8 near the slow branches (docs/model.md).
        assert p == pytest.approx(v, rel=5e-8)
        assert branch.mean_speed == pytest.approx(mean, rel=5e-8)
        h = 1e-5 * v
        slope = (ivp_half_stroke(v + h, *case)[0] - ivp_half_stroke(v - h, *case)[0]) / (2 * h)
        assert branch.multiplier == pytest.approx(slope, rel=1e-4, abs=1e-9)
        assert branch.stable == (slope < 1.0)
        assert branch.strouhal == pytest.approx(2 * case[1] / mean, rel=1e-8)


@pytest.mark.slow
def test_bistable_window_has_an_unstable_and_a_stable_branch_and_brute_force_agrees():
    case = (1.0, 1.0, 20.0)
    slow, fast = flight_branches(*case)
    assert not slow.stable and fast.stable
    # Started just below the unstable branch the plate stops, just above it it takes off.
    below = run_until_settled(*case, v0=0.97 * slow.speed_at_stroke_start)
    above = run_until_settled(*case, v0=1.03 * slow.speed_at_stroke_start)
    assert below.strouhal == math.inf
    assert above.strouhal == pytest.approx(fast.strouhal, rel=1e-5)
    # From the paper's v0 = 0.01 the stationary state (stable here) is reached.
    assert terminal_state(*case).strouhal == math.inf


def test_half_stroke_map_matches_solve_ivp_over_the_parameter_range():
    cases = [(10.0, 1, 1, 1e4), (3.0, 1, 1, 20), (100.0, 0.1, 10, 1e5),
             (0.5, 10, 0.1, 30), (0.01, 1, 1, 100), (2.0, 0.1, 0.1, 10)]
    v0, m, a, r = (np.array(x, dtype=float) for x in zip(*cases))
    p, mean = half_stroke_map(v0, m, a, r)
    for i, case in enumerate(cases):
        p_ref, mean_ref = ivp_half_stroke(*case)
        # Measured: ~1e-7 for slow plates and in the stiff corner (M = 0.1, A = 10) away from
        # the periodic orbit, 1e-9 or better elsewhere; on the orbits themselves see the
        # branch test above and benchmarks/bench_terminal_state.py.
        assert p[i] == pytest.approx(p_ref, rel=1e-6)
        assert mean[i] == pytest.approx(mean_ref, rel=1e-6)


@pytest.mark.parametrize('case', [(1, 1, 10), (1, 1, 100), (1, 1, 1e4), (10, 0.3, 1e3),
                                  (0.5, 2, 50)])
def test_tau_prime_matches_an_exponential_fit_to_brute_force(case):
    assert tau_prime(*case) == pytest.approx(fitted_tau_prime(*case), rel=1e-5)


def test_critical_re_f_is_where_brute_force_tau_changes_sign():
    # 1/tau' is affine in 1/Re_f, so two brute-force fits locate the root exactly.
    r1, r2 = 20.0, 30.0
    g1, g2 = 1 / fitted_tau_prime(1, 1, r1), 1 / fitted_tau_prime(1, 1, r2)
    assert g1 < 0 < g2
    x1, x2 = 1 / r1, 1 / r2
    root = 1.0 / (x1 - g1 * (x2 - x1) / (g2 - g1))
    assert critical_re_f() == pytest.approx(root, rel=1e-5)
    assert critical_re_f_eq_5_2() == pytest.approx(25.0)
    assert critical_re_f() == pytest.approx(25.0, rel=1e-9)


def test_closed_form_eq_5_3_is_exact_for_the_papers_constants():
    rng = np.random.default_rng(3)
    for m, a, r in zip(10 ** rng.uniform(-1, 1, 20), 10 ** rng.uniform(-1, 1, 20),
                       10 ** rng.uniform(1, 5, 20)):
        # Compare the rates 1/tau' (tau' itself diverges at Re_f*): they differ by the stall
        # blend's slope at 90 deg, 2A/M x ~1e-11.
        difference = 1 / tau_prime(m, a, r) - 1 / tau_prime_eq_5_3(m, a, r)
        assert abs(difference) < 1e-10 * 2 * a / m
    assert tau_prime_star_eq_5_3(1, 1) == pytest.approx(2.5)


def test_closed_form_eq_5_3_is_only_approximate_for_a_broad_stall():
    # A stall reaching 90 deg adds the blend's slope to the lift slope: eq. 5.3 misses it,
    # the Floquet multiplier does not.
    broad = AeroConstants(alpha_s=math.radians(40), delta_s=math.radians(25))
    case = (1.0, 1.0, 1e3)
    fitted = fitted_tau_prime(*case, constants=broad)
    assert tau_prime(*case, constants=broad) == pytest.approx(fitted, rel=1e-5)
    assert abs(tau_prime_eq_5_3(*case, constants=broad) - fitted) > 0.5 * abs(fitted)


def test_fixed_step_stepper_is_fourth_order_and_close_to_the_reference():
    # Steps of 1/(4k) land on the stroke reversals, where the drag has a kink (|alpha| blend).
    case, t_end, v0 = (1.0, 1.0, 1e4), 4.0, 8.0
    exact = reference_run(*case, t_end, v0=v0, rtol=1e-13, atol=1e-16).y[:, -1]
    errors = []
    for dt in (1 / 200, 1 / 400):
        stepper = FixedStepStepper(*case, dt=dt, v0=v0)
        stepper.step(int(round(t_end / dt)))
        assert stepper.t == pytest.approx(t_end, abs=1e-12)
        errors.append(abs(stepper.vx - exact[1]))
    order = math.log2(errors[0] / errors[1])
    assert 3.5 < order < 4.5
    assert errors[1] < 1e-9 * abs(exact[1])


def test_stepper_times_do_not_drift_and_reset_restores():
    stepper = FixedStepStepper(1, 1, 100, dt=1e-3)
    stepper.step(100000)
    assert stepper.t == 100.0
    stepper.reset()
    assert (stepper.t, stepper.x, stepper.vx) == (0.0, 0.0, 0.01)


@pytest.mark.parametrize('dt', [0.0, -1e-3, 0.1, math.nan, 0.004, 'x'])
def test_stepper_refuses_steps_that_miss_the_stroke_reversal_or_are_out_of_range(dt):
    from flapping_ros.util.errors import FlappingInputError

    with pytest.raises(FlappingInputError, match='dt'):
        FixedStepStepper(1, 1, 100, dt=dt)


def test_closed_forms_at_the_degenerate_point_give_inf_not_an_exception():
    degenerate = AeroConstants(c_l_pi4=0.9)   # 2 C_L^{pi/4} = C_D^{pi/2,HR}
    assert tau_prime_star_eq_5_3(1, 1, constants=degenerate) == math.inf
    assert critical_re_f_eq_5_2(constants=degenerate) == math.inf
    # the stall-blend term keeps it finite but huge
    assert critical_re_f(constants=degenerate) > 1e10
