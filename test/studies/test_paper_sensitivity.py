"""Fig. 5 sensitivity scores against finite differences of independent brute-force runs.

Brute force here means what one would do without the return map and the Floquet analysis:
St* from ``integrate.run_until_settled`` (solve_ivp stroke after stroke until settled), tau'
from a line fitted to ln v_x' of a ``reference_run`` (the paper's method, written out here),
Re_f* as the Re_f where that fitted slope changes sign (a root search over runs).
"""
import concurrent.futures
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import reference_run, run_until_settled
from flapping_ros.studies.sensitivity import OUTPUTS, PAPER_ORDER, sensitivity_scores

pytestmark = pytest.mark.slow

STEP = 0.1


def brute_st(c):
    run = run_until_settled(1.0, 1.0, 1.0e5, constants=c)
    assert run.settled
    return run.strouhal


def brute_growth_rate(c, re_f, t_end=10.0):
    """Slope of ln v_x' over half-stroke samples of an early-time run from a tiny v_x'(0)."""
    t = np.arange(0.0, t_end + 0.25, 0.5)
    run = reference_run(1.0, 1.0, re_f, t_end, v0=1e-5, constants=c, t_eval=t, rtol=1e-11,
                        atol=1e-15)
    slope = np.polyfit(run.t, np.log(np.abs(run.y[1])), 1)[0]
    return slope


def brute_tau(c):
    return 1.0 / brute_growth_rate(c, 1.0e5, t_end=4.0)


def brute_re_f_star(c):
    return math.exp(brentq(lambda x: brute_growth_rate(c, math.exp(x)), math.log(5.0),
                           math.log(2000.0), xtol=1e-7))


def central_score(q_minus, q_plus, q0):
    return abs((q_plus - q_minus) / (2 * STEP * q0))


def varied(name):
    p0 = getattr(PAPER, name)
    return [PAPER.replace(**{name: p0 * (1 - STEP)}), PAPER.replace(**{name: p0 * (1 + STEP)})]


@pytest.fixture(scope='module')
def scores():
    return sensitivity_scores(step=STEP, workers=2, progress=False)


@pytest.fixture(scope='module')
def pool():
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as executor:
        yield executor


def test_nominal_outputs(scores):
    assert scores.nominal['re_f_star'] == pytest.approx(25.0, abs=1e-6)
    # eq. 5.3 with the 1/(4 Re_f) term kept: 1 / (2 (0.2 - 20 / 4e5))
    assert scores.nominal['tau_star'] == pytest.approx(1 / (2 * (0.2 - 5e-5)), rel=1e-8)
    assert 0.18 < scores.nominal['st_star'] < 0.2
    assert set(scores.scores()) == set(OUTPUTS)
    assert list(scores.scores()['st_star']) == list(PAPER_ORDER)


def test_st_star_scores_match_brute_force(scores, pool):
    names = ['c_l_i', 'alpha_s', 'delta_s']
    cases = [PAPER] + [c for name in names for c in varied(name)]
    st = list(pool.map(brute_st, cases))
    assert st[0] == pytest.approx(scores.nominal['st_star'], rel=1e-6)
    for i, name in enumerate(names):
        brute = central_score(st[1 + 2 * i], st[2 + 2 * i], st[0])
        ours = scores.score('st_star', name)
        if name == 'delta_s':   # a "dot" in Fig. 5: below 1 %
            assert brute < 0.01 and ours < 0.01
            assert ours == pytest.approx(brute, rel=1e-3)
        else:
            assert brute > 0.1
            assert ours == pytest.approx(brute, rel=1e-4)


def test_tau_star_scores_match_brute_force(scores, pool):
    names = ['c_d_pi2_hr', 'c_l_i']
    cases = [PAPER] + [c for name in names for c in varied(name)]
    tau = list(pool.map(brute_tau, cases))
    assert tau[0] == pytest.approx(scores.nominal['tau_star'], rel=1e-6)
    hr = central_score(tau[1], tau[2], tau[0])
    assert hr > 10 and scores.score('tau_star', 'c_d_pi2_hr') == pytest.approx(hr, rel=1e-4)
    # attached-flow constants do not move tau'* (the stationary plate is in separated flow)
    assert central_score(tau[3], tau[4], tau[0]) < 0.01
    assert scores.score('tau_star', 'c_l_i') < 0.01


def test_re_f_star_scores_match_brute_force(scores, pool):
    names = ['c_d_pi2_hr', 'c_d_pi2_lr']
    cases = [PAPER] + [c for name in names for c in varied(name)]
    re_star = list(pool.map(brute_re_f_star, cases))
    assert re_star[0] == pytest.approx(25.0, rel=1e-4)
    for i, name in enumerate(names):
        brute = central_score(re_star[1 + 2 * i], re_star[2 + 2 * i], re_star[0])
        assert scores.score('re_f_star', name) == pytest.approx(brute, rel=1e-4)
    assert scores.score('re_f_star', 'c_d_pi2_lr') == pytest.approx(1.0, rel=1e-6)


def test_the_paper_perturbation_of_c_l_pi4_is_degenerate(scores):
    """-10 % gives 2 C_L^{pi/4} = C_D^{pi/2,HR}: the stationary state never loses stability
    (Re_f* = inf) and no flight state exists, so those two-sided scores are unbounded."""
    assert math.isinf(scores.minus['re_f_star']['c_l_pi4'])
    assert math.isinf(scores.minus['st_star']['c_l_pi4'])
    assert math.isinf(scores.score('re_f_star', 'c_l_pi4'))
    # the +10 % side is finite: Re_f* = 20 / (4 (2.2 - 1.8)) = 12.5
    assert scores.plus['re_f_star']['c_l_pi4'] == pytest.approx(12.5, rel=1e-8)
