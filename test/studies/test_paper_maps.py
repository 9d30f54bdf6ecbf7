"""Fig. 4 maps: Re_f* uniform near 25, tau' and St against independent computations."""
import math

import numpy as np
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import reference_run, run_until_settled
from flapping_ros.model.stability import floquet_critical_re_f
from flapping_ros.studies.parameter_maps import compute_parameter_maps


def eq_5_2(c):
    """The paper's closed form, written out here."""
    return c.c_d_pi2_lr / (4 * (2 * c.c_l_pi4 - c.c_d_pi2_hr))


def fitted_slope(mass, amplitude, re_f, t_end):
    t_end = 0.5 * math.ceil(2 * t_end)
    t = np.arange(0.0, t_end + 0.25, 0.5)
    run = reference_run(mass, amplitude, re_f, t_end, v0=1e-5 * amplitude, t_eval=t,
                        rtol=1e-11, atol=1e-16)
    return np.polyfit(run.t, np.log(np.abs(run.y[1])), 1)[0]


@pytest.fixture(scope='module')
def maps():
    return compute_parameter_maps(masses=(0.5, 4.0), amplitudes=np.geomspace(0.2, 5.0, 3),
                                  re_f=np.array([12.0, 24.0, 40.0, 3.0e3]),
                                  map_masses=np.geomspace(0.1, 10.0, 7),
                                  map_amplitudes=np.geomspace(0.1, 10.0, 7), workers=2,
                                  progress=False)


def test_re_f_star_map_is_uniform_at_25(maps):
    assert maps.re_f_star.shape == (7, 7)
    assert np.all(np.abs(maps.re_f_star - 25.0) < 1e-6)
    assert np.ptp(maps.re_f_star) < 1e-9
    assert maps.re_f_star == pytest.approx(eq_5_2(PAPER), abs=1e-6)


def test_re_f_star_is_the_sign_change_of_brute_force_growth():
    """At an (M, A) far from 1, runs just below and above the map's Re_f* decay and grow."""
    mass, amplitude = 0.3, 3.0
    star = floquet_critical_re_f(mass, amplitude)
    assert fitted_slope(mass, amplitude, 0.97 * star, 8.0) < 0.0
    assert fitted_slope(mass, amplitude, 1.03 * star, 8.0) > 0.0
    changed = PAPER.replace(c_l_pi4=1.2, c_d_pi2_hr=2.0)
    assert floquet_critical_re_f(mass, amplitude, constants=changed) == pytest.approx(
        eq_5_2(changed), rel=1e-6)


def test_tau_map_and_scaled_tau_star(maps):
    # tau' from brute-force line fits at two cells (the paper's definition)
    for i, j, k in ((0, 2, 3), (1, 0, 2)):
        m, a, r = maps.masses[i], maps.amplitudes[j], maps.re_f[k]
        tau_fit = 1.0 / fitted_slope(m, a, r, min(12.0, 3 * abs(maps.tau_prime[i, j, k])))
        assert maps.tau_prime[i, j, k] == pytest.approx(tau_fit, rel=1e-3)
    assert np.all(maps.tau_prime[:, :, 0] < 0) and np.all(maps.tau_prime[:, :, 2:] > 0)
    # A tau'*/M at Re_f = 1e5: eq. 5.3 with its 1/(4 Re_f) term, 1/(2 (0.2 - 5e-5))
    assert maps.tau_star_scaled == pytest.approx(1 / (2 * (0.2 - 20 / 4e5)), rel=1e-8)


def test_strouhal_map_against_settled_runs(maps):
    assert np.all(np.isinf(maps.strouhal[:, :, :2]))          # below Re_f* = 25: stationary
    assert np.all(np.isfinite(maps.strouhal[:, :, 2:]))
    i, j, k = 0, 1, 3
    run = run_until_settled(maps.masses[i], maps.amplitudes[j], maps.re_f[k])
    assert run.settled
    assert maps.strouhal[i, j, k] == pytest.approx(run.strouhal, rel=1e-6)
    assert maps.re_u[i, j, k] == pytest.approx(maps.re_f[k] * run.mean_speed
                                               / maps.amplitudes[j], rel=1e-6)
    # St* ~ 0.2 at high Re_f for every M and A (the paper's universality)
    assert np.all(np.abs(maps.strouhal[:, :, 3] - 0.2) < 0.03)
    summary = maps.summary()
    assert summary['re_f_star']['min'] == pytest.approx(25.0, abs=1e-6)
    assert math.isclose(summary['stationary_fraction'], 0.5)
