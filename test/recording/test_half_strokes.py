"""The analysis' pieces on their own: Hermite interpolation against scipy's
CubicHermiteSpline (an independent implementation), and the tau' fit on exact exponentials."""
import math

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from flapping_ros.model.growth_fit import GrowthFit, fit_growth
from flapping_ros.recording.half_strokes import hermite
from flapping_ros.recording.tau_fit import fit_growth_time


def test_hermite_is_scipys_cubic_and_refuses_to_bridge_holes():
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 10.0, 400))
    t = np.concatenate([t[t < 4.0], t[t > 4.6]])          # one hole of 0.6 periods
    x = np.sin(3.0 * t) + 0.5 * t
    v = 3.0 * np.cos(3.0 * t) + 0.5
    at = np.linspace(-0.5, 10.5, 2001)
    value, speed = hermite(t, x, v, at, max_gap=0.3)
    expected = CubicHermiteSpline(t, x, v)(at)
    inside = (at >= t[0]) & (at <= t[-1])
    interval = np.searchsorted(t, at, side='right') - 1
    in_hole = inside & (interval >= 0) & (interval < len(t) - 1) & \
        (t[np.clip(interval + 1, 0, len(t) - 1)] - t[np.clip(interval, 0, len(t) - 1)] > 0.3)
    good = inside & ~in_hole
    assert in_hole.sum() > 50 and good.sum() > 1500
    np.testing.assert_allclose(value[good], expected[good], rtol=0, atol=1e-12)
    assert np.isnan(value[~good]).all() and np.isnan(speed[~good]).all()
    # v is interpolated linearly between the samples
    np.testing.assert_allclose(speed[good], np.interp(at[good], t, v), rtol=0, atol=1e-12)


@pytest.mark.parametrize('tau', [3.0, -2.0])
def test_tau_fit_of_half_stroke_averages_is_exact_on_an_exponential(tau):
    midpoints = 0.25 + 0.5 * np.arange(40)
    speed = 1e-3 * np.exp(midpoints / tau)
    fit = fit_growth_time(midpoints, speed, amplitude=1.0)
    assert isinstance(fit, GrowthFit)
    used = midpoints[speed < 0.02 * 4.0]        # the linear regime: |U'| < 0.02 x 4A
    # 3 ln(0.08 / 1e-3) = 13.15: t'_k = 0.25 .. 12.75 for growth; all 40 for decay
    assert used.size == (26 if tau > 0 else 40)
    assert fit.tau_prime == pytest.approx(tau, rel=1e-9)
    assert (fit.t_from, fit.t_to, fit.points) == (used[0], used[-1], used.size)
    assert fit.intercept == pytest.approx(math.log(1e-3), rel=1e-9)
    assert fit.rms_residual < 1e-9
    assert fit.note.startswith('growth' if tau > 0 else 'decay')


def test_the_papers_fit_and_the_recordings_fit_are_one_class():
    t = 0.5 * np.arange(30)
    fit = fit_growth(t, 0.01 * np.exp(t / 2.5), max_factor=3.0, t_max=12.0)
    assert isinstance(fit, GrowthFit)
    assert fit.tau_prime == pytest.approx(2.5, rel=1e-9)
    # within a factor 3 of v(0): t <= 2.5 ln 3 = 2.75, i.e. t = 0 .. 2.5 (6 samples)
    assert (fit.t_from, fit.t_to, fit.points) == (0.0, 2.5, 6)
    assert fit.intercept == pytest.approx(math.log(0.01), rel=1e-9)
    none = fit_growth_time(np.arange(3.0), np.full(3, 0.5), amplitude=1.0)
    assert none.tau_prime is None and 'never below' in none.note
