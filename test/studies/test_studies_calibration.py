"""Calibration (issue 10) against data made by independent code.

Coefficient data come from test/paper_reference.py, the literal transcription of eq. 2.4,
with altered constants and seeded Gaussian noise; free-flight St comes from
``integrate.run_until_settled`` (solve_ivp, LSODA, rtol 1e-10), not from the return map the
fit uses.
"""
import math

import numpy as np
import paper_reference as ref
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import run_until_settled
from flapping_ros.studies.calibration import (
    CoefficientProblem,
    FlightProblem,
    calibrate,
    parse_free,
)
from flapping_ros.studies.calibration_data import CoefficientData, FlightData
from flapping_ros.util.errors import FlappingInputError

TRUE = {'C_L_I': 4.5, 'C_D_PI2_HR': 2.0}
ANGLES = np.arange(0.0, 91.0, 3.0)
RES = (1.0e3, 1.0e4, 1.0e5)


def synthetic(monkeypatch, seed, noise=0.02, res=RES, angles=ANGLES, with_sigma=False):
    """C_L, C_D of the literal eq. 2.4 at altered constants plus N(0, noise^2) noise."""
    for name, value in TRUE.items():
        monkeypatch.setattr(ref, name, value)
    rng = np.random.default_rng(seed)
    alpha = np.radians(np.tile(angles, len(res)))
    re = np.repeat(np.array(res, dtype=float), angles.size)
    c_l = np.array([ref.c_l(a, r) for a, r in zip(alpha, re)]) + rng.normal(0, noise, alpha.size)
    c_d = np.array([ref.c_d(a, r) for a, r in zip(alpha, re)]) + rng.normal(0, noise, alpha.size)
    sigma = np.full(alpha.size, noise) if with_sigma else None
    return CoefficientData(alpha, re, c_l, c_d, sigma, sigma)


def test_altered_constants_recovered_within_three_standard_errors(monkeypatch):
    data = synthetic(monkeypatch, seed=7)
    result = calibrate(CoefficientProblem(data), PAPER, ('c_l_i', 'c_d_pi2_hr', 'c_l_pi4'))
    assert result.free == ('c_l_i', 'c_d_pi2_hr', 'c_l_pi4') and not result.notes
    assert result.covariance_scale == 'residual variance'
    truth = {'c_l_i': 4.5, 'c_d_pi2_hr': 2.0, 'c_l_pi4': 1.0}
    for name, value in truth.items():
        se = result.standard_errors[name]
        assert 0 < se < 0.1 * value
        assert abs(getattr(result.constants, name) - value) < 3 * se, name
    # the residual RMS estimates the noise level (0.02) that was put in
    assert result.residual_rms == pytest.approx(0.02, rel=0.2)
    assert np.allclose(np.diag(result.correlation), 1.0)
    assert np.all(np.abs(result.correlation) <= 1.0 + 1e-12)


def test_two_sigma_intervals_cover_the_truth_in_80_to_100_percent(monkeypatch):
    covered = total = 0
    for seed in range(20):
        data = synthetic(monkeypatch, seed, res=(1e3, 1e5), angles=np.arange(0.0, 91.0, 5.0),
                         with_sigma=True)
        result = calibrate(CoefficientProblem(data), PAPER, ('c_l_i', 'c_d_pi2_hr'))
        assert result.covariance_scale == 'measurement sigmas'
        for name, value in (('c_l_i', 4.5), ('c_d_pi2_hr', 2.0)):
            total += 1
            covered += abs(getattr(result.constants, name) - value) \
                <= 2 * result.standard_errors[name]
    assert 0.8 <= covered / total <= 1.0, (covered, total)


def test_given_sigmas_are_absolute_and_unscaled(monkeypatch):
    """With sigmas the covariance is (J^T J)^-1 of r / sigma: doubling every sigma doubles the
    standard errors; without sigmas (scaled by the residual variance) they do not change."""
    data = synthetic(monkeypatch, seed=3, with_sigma=True)
    doubled = CoefficientData(data.alpha, data.re, data.c_l, data.c_d, 2 * data.sigma_c_l,
                              2 * data.sigma_c_d)
    plain = CoefficientData(data.alpha, data.re, data.c_l, data.c_d, None, None)
    free = ('c_l_i', 'c_d_pi2_hr')
    se1 = calibrate(CoefficientProblem(data), PAPER, free).standard_errors
    se2 = calibrate(CoefficientProblem(doubled), PAPER, free).standard_errors
    se0 = calibrate(CoefficientProblem(plain), PAPER, free).standard_errors
    for name in free:
        assert se2[name] == pytest.approx(2 * se1[name], rel=1e-6)
        # the true sigma (0.02) and the residual variance agree to sampling error
        assert se0[name] == pytest.approx(se1[name], rel=0.25)


def test_rank_deficient_pair_is_named_and_fixed(monkeypatch):
    """At one Re, C_D^{0,FT} and C_D^{0,SF} enter only as C_D^{0,FT} + C_D^{0,SF}/sqrt(Re)."""
    data = synthetic(monkeypatch, seed=1, res=(1e4,))
    result = calibrate(CoefficientProblem(data), PAPER, ('c_l_i', 'c_d_0_ft', 'c_d_0_sf'))
    assert len(result.notes) == 1
    note = result.notes[0]
    assert 'rank-deficient' in note and 'c_d_0_ft' in note and 'c_d_0_sf' in note
    assert len(result.unidentifiable) == 1
    fixed = result.unidentifiable[0]
    assert getattr(result.constants, fixed) == getattr(PAPER, fixed)
    assert set(result.free) == {'c_l_i', 'c_d_0_ft', 'c_d_0_sf'} - {fixed}
    assert abs(result.constants.c_l_i - 4.5) < 3 * result.standard_errors['c_l_i']


def test_low_re_constant_from_high_re_data_is_flat(monkeypatch):
    """Two high Re: C_D^{pi/2,LR}/Re is not collinear with C_D^{pi/2,HR} but far below the
    noise, so its direction is flat rather than rank-deficient."""
    data = synthetic(monkeypatch, seed=2, res=(3e4, 1e5))
    result = calibrate(CoefficientProblem(data), PAPER, ('c_d_pi2_hr', 'c_d_pi2_lr'))
    assert result.unidentifiable == ('c_d_pi2_lr',)
    assert 'c_d_pi2_lr' in result.notes[0] and 'relative standard error' in result.notes[0]
    assert result.constants.c_d_pi2_lr == PAPER.c_d_pi2_lr
    assert abs(result.constants.c_d_pi2_hr - 2.0) < 3 * result.standard_errors['c_d_pi2_hr']


def test_bootstrap_is_seeded_and_agrees_with_the_jacobian(monkeypatch):
    data = synthetic(monkeypatch, seed=4)
    free = ('c_l_i', 'c_d_pi2_hr')
    a = calibrate(CoefficientProblem(data), PAPER, free, bootstrap=60, seed=11)
    b = calibrate(CoefficientProblem(data), PAPER, free, bootstrap=60, seed=11)
    c = calibrate(CoefficientProblem(data), PAPER, free, bootstrap=60, seed=12)
    assert a.bootstrap == b.bootstrap
    assert a.bootstrap != c.bootstrap
    assert a.bootstrap['failed'] == 0
    for name in free:
        assert a.bootstrap['standard_errors'][name] == \
            pytest.approx(a.standard_errors[name], rel=0.4)


@pytest.mark.slow
def test_free_flight_st_from_solve_ivp_is_fitted_back():
    true = PAPER.replace(c_l_i=4.5)
    rows = [(1.0, 1.0, 1.0e5), (2.0, 0.5, 1.0e4)]
    st = [run_until_settled(m, a, r, constants=true).strouhal for m, a, r in rows]
    assert all(math.isfinite(s) for s in st)
    m, a, r = (np.array(x) for x in zip(*rows))
    data = FlightData(m, a, r, 'strouhal', np.array(st), None)
    result = calibrate(FlightProblem(data, PAPER), PAPER, ('c_l_i',), jacobian_step=1e-4,
                       diff_step=1e-5)
    # no noise: only the RK4-vs-LSODA difference (~1e-8 in St) separates model and data
    assert result.constants.c_l_i == pytest.approx(4.5, rel=1e-5)
    assert result.residual_rms < 1e-6


def test_free_names_are_checked():
    assert parse_free('c_l_i, c_d_i') == ('c_l_i', 'c_d_i')
    for bad in ('c_l_x', '', 'c_l_i,c_l_i'):
        with pytest.raises(FlappingInputError):
            parse_free(bad)


def test_fewer_rows_than_free_constants_is_refused(monkeypatch):
    data = synthetic(monkeypatch, seed=0, res=(1e4,), angles=np.array([10.0, 40.0]))
    with pytest.raises(FlappingInputError, match='at least'):
        calibrate(CoefficientProblem(data), PAPER, ('c_l_i', 'c_d_i', 'c_l_pi4'))
