"""Monte Carlo uncertainty (issue 10) against terminal_state and first-order propagation."""
import json
import math

import numpy as np
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.model.return_map import terminal_state
from flapping_ros.model.stability import critical_re_f_eq_5_2, tau_prime_eq_5_3
from flapping_ros.studies.uncertainty import (
    ConstantsDistribution,
    distribution_from_fit,
    distribution_from_yaml,
    propagate,
)
from flapping_ros.util.errors import FlappingInputError


@pytest.mark.slow
def test_zero_width_distribution_collapses_onto_terminal_state(tmp_path):
    path = tmp_path / 'dist.yaml'
    path.write_text('c_l_i: {normal: [4.5, 0.0]}\nc_d_pi2_hr: {uniform: [1.9, 1.9]}\n')
    dist = distribution_from_yaml(path, PAPER)
    c = PAPER.replace(c_l_i=4.5, c_d_pi2_hr=1.9)
    re_f = np.array([20.0, 300.0, 1.0e5])
    result = propagate(dist, 1.0, 1.0, re_f, samples=2, seed=5, fold=True)
    for j, r in enumerate(re_f):
        state = terminal_state(1.0, 1.0, r, constants=c)
        for q in result.bands('strouhal')[:, j]:
            if math.isinf(state.strouhal):
                assert math.isinf(q)
            else:
                assert q == pytest.approx(state.strouhal, rel=1e-7)
        # eq. 5.3 (closed form) equals the Floquet tau' up to the ~1e-12 blend-slope term
        assert result.bands('tau_prime')[:, j] == pytest.approx(
            float(tau_prime_eq_5_3(1.0, 1.0, r, constants=c)), rel=1e-9)
    assert math.isinf(result.bands('strouhal')[2, 0])      # Re_f = 20 < Re_f*: stationary
    assert result.bands('re_f_star') == pytest.approx(critical_re_f_eq_5_2(constants=c), rel=1e-9)
    assert result.bands('re_f_star')[0] == pytest.approx(20 / (4 * (2 - 1.9)), rel=1e-9)
    fold = result.bands('fold_re_f')
    assert np.all(fold == fold[0]) and fold[0] < critical_re_f_eq_5_2(constants=c)


def _fit_json(tmp_path, mean, se, corr):
    names = list(mean)
    doc = {'constants': dict(PAPER.as_dict(), **mean), 'free': names,
           'standard_errors': dict(zip(names, se)), 'correlation': corr,
           'residual_rms': 0.0}
    path = tmp_path / 'fit.json'
    path.write_text(json.dumps(doc))
    return path


def test_small_covariance_band_matches_first_order_propagation(tmp_path):
    """68 % half-width of tau' and Re_f* vs sqrt(g^T C g), g by central differences of the
    closed forms eq. 5.3 and eq. 5.2."""
    mean = {'c_d_pi2_hr': 1.8, 'c_l_pi4': 1.0, 'c_d_pi2_lr': 20.0}
    se = [0.004, 0.002, 0.2]
    corr = [[1.0, 0.5, 0.0], [0.5, 1.0, -0.3], [0.0, -0.3, 1.0]]
    dist = distribution_from_fit(_fit_json(tmp_path, mean, se, corr))
    cov = np.array(corr) * np.outer(se, se)
    re_f = np.array([100.0, 1.0e5])
    result = propagate(dist, 2.0, 0.5, re_f, samples=4000, seed=1, fold=False, flight=False)

    def gradient(func):
        g = []
        for name, s in zip(mean, se):
            h = 0.01 * s
            up = func(PAPER.replace(**{name: mean[name] + h}))
            down = func(PAPER.replace(**{name: mean[name] - h}))
            g.append((up - down) / (2 * h))
        return np.array(g)

    for j, r in enumerate(re_f):
        g = gradient(lambda c: float(tau_prime_eq_5_3(2.0, 0.5, r, constants=c)))
        q = result.bands('tau_prime')[:, j]
        assert 0.5 * (q[3] - q[1]) == pytest.approx(math.sqrt(g @ cov @ g), rel=0.1)
        assert q[2] == pytest.approx(float(tau_prime_eq_5_3(2.0, 0.5, r, constants=PAPER)),
                                     rel=0.02)
    g = gradient(lambda c: critical_re_f_eq_5_2(constants=c))
    q = result.bands('re_f_star')
    assert 0.5 * (q[3] - q[1]) == pytest.approx(math.sqrt(g @ cov @ g), rel=0.1)
    assert 0.25 * (q[4] - q[0]) == pytest.approx(math.sqrt(g @ cov @ g), rel=0.15)


def test_samples_are_seeded_and_inside_the_valid_ranges():
    dist = ConstantsDistribution(('c_d_0_ft',), PAPER, 'independent',
                                 specs={'c_d_0_ft': ('normal', 0.1, 0.1)})
    a, redrawn = dist.sample(500, seed=3)
    b, _ = dist.sample(500, seed=3)
    assert np.array_equal(a, b)
    assert redrawn > 0 and np.all(a >= 0)   # ~16 % of N(0.1, 0.1) is negative


@pytest.mark.parametrize('text, match', [
    ('c_l_x: {normal: [1, 2]}', 'unknown constant'),
    ('c_l_i: {normal: [5, -1]}', 'standard deviation'),
    ('c_l_i: {uniform: [6, 5]}', 'low'),
    ('c_l_i: {lognormal: [1, 2]}', 'expected'),
    ('c_l_i: {normal: [5]}', 'two numbers'),
])
def test_bad_distribution_files_are_one_line_errors(tmp_path, text, match):
    path = tmp_path / 'd.yaml'
    path.write_text(text + '\n')
    with pytest.raises(FlappingInputError, match=match):
        distribution_from_yaml(path, PAPER)
