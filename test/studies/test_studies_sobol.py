"""Sobol indices (SALib wiring) on the Ishigami function and on constants with no effect."""
import numpy as np
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.studies.global_sensitivity import ConstantsModel, sobol_indices

# Ishigami, a = 7, b = 0.1: analytic indices (Ishigami & Homma 1990; Sobol' 1993)
A, B = 7.0, 0.1
VAR = A ** 2 / 8 + B * np.pi ** 4 / 5 + B ** 2 * np.pi ** 8 / 18 + 0.5
V1 = 0.5 * (1 + B * np.pi ** 4 / 5) ** 2
V2 = A ** 2 / 8
V13 = B ** 2 * np.pi ** 8 * (1 / 18 - 1 / 50)
S1 = np.array([V1, V2, 0.0]) / VAR
ST = np.array([V1 + V13, V2, V13]) / VAR


def ishigami(rows):
    x = np.asarray(rows)
    return {'y': np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2
            + B * x[:, 2] ** 4 * np.sin(x[:, 0])}


def test_ishigami_indices_match_the_analytic_values():
    bounds = {f'x{i}': (-np.pi, np.pi) for i in (1, 2, 3)}
    result = sobol_indices(ishigami, bounds, n=4096, seed=2, chunk=4096)
    idx = result.indices['y']
    assert np.allclose(idx['S1'], S1, atol=0.03)
    assert np.allclose(idx['ST'], ST, atol=0.03)
    assert result.evaluations == 4096 * 5


def test_constants_without_effect_get_zero_indices():
    """tau'* and Re_f* (stationary plate, separated flow) do not depend on the attached-flow
    C_L^I and C_D^{0,SF} (only through a ~1e-12 blend slope); C_D^{pi/2,HR} carries them."""
    bounds = {'c_l_i': (4.0, 6.0), 'c_d_0_sf': (1.0, 1.6), 'c_d_pi2_hr': (1.7, 1.9)}
    model = ConstantsModel(tuple(bounds), PAPER, outputs=('tau_star', 're_f_star'))
    result = sobol_indices(model, bounds, n=64, seed=0)
    for q in ('tau_star', 're_f_star'):
        idx = result.indices[q]
        assert abs(idx['S1'][0]) < 1e-6 and abs(idx['ST'][0]) < 1e-6
        assert abs(idx['S1'][1]) < 1e-6 and abs(idx['ST'][1]) < 1e-6
        assert idx['ST'][2] == pytest.approx(1.0, abs=0.05)


@pytest.mark.slow
def test_low_re_constant_does_not_move_st_at_high_re_f():
    bounds = {'c_l_i': (4.75, 5.25), 'c_d_pi2_lr': (15.0, 25.0)}
    model = ConstantsModel(tuple(bounds), PAPER, re_f=1.0e5, outputs=('st_star',))
    result = sobol_indices(model, bounds, n=8, seed=0)
    idx = result.indices['st_star']
    assert abs(idx['ST'][1]) < 1e-3 and abs(idx['S1'][1]) < 1e-3
    assert idx['ST'][0] > 0.5


def test_non_finite_outputs_are_reported_not_analysed():
    # 2 C_L^{pi/4} below C_D^{pi/2,HR} for part of the box: no take-off, Re_f* = inf there
    bounds = {'c_l_pi4': (0.8, 1.0)}
    model = ConstantsModel(tuple(bounds), PAPER, outputs=('re_f_star',))
    result = sobol_indices(model, bounds, n=16, seed=0)
    assert 're_f_star' not in result.indices and result.non_finite['re_f_star'] > 0
    assert 'not finite' in result.notes()[0]


def test_seed_zero_also_fixes_the_confidence_intervals():
    """SALib seeds its bootstrap only for a truthy seed; the default --seed is 0."""
    bounds = {f'x{i}': (-np.pi, np.pi) for i in (1, 2, 3)}
    a, b = (sobol_indices(ishigami, bounds, n=64, seed=0, chunk=64) for _ in range(2))
    assert a.indices == b.indices
    assert sobol_indices(ishigami, bounds, n=64, seed=1, chunk=64).indices['y']['S1_conf'] != \
        a.indices['y']['S1_conf']
