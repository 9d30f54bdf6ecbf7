"""The Sobol model vectorised over samples of the constants agrees with the per-sample solvers:
St* with ``return_map.terminal_states_batch``, the fold with ``bifurcation.find_fold``."""
import math

import numpy as np
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.model.return_map import terminal_states_batch
from flapping_ros.studies import batched_fold
from flapping_ros.studies.batched_fold import lowest_folds
from flapping_ros.studies.batched_terminal import terminal_strouhal
from flapping_ros.studies.bifurcation import find_fold
from flapping_ros.studies.constants_batch import ConstantsBatch
from flapping_ros.studies.global_sensitivity import ConstantsModel

SAMPLES = [PAPER.replace(c_l_i=4.6, c_d_i=5.3, c_l_pi4=1.04),
           PAPER.replace(c_d_pi2_hr=1.72, alpha_s=0.27, delta_s=0.09, c_d_pi2_lr=21.0),
           PAPER.replace(c_l_pi4=0.85)]   # 2 C_L^{pi/4} < C_D^{pi/2,HR}: v = 0 stays stable


@pytest.fixture(scope='module')
def folds():
    return lowest_folds(1.0, 1.0, ConstantsBatch(SAMPLES[:2]))


def test_terminal_strouhal_matches_terminal_states_batch():
    batch = ConstantsBatch(SAMPLES)
    for re_f in (3.0e2, 1.0e5):
        got = terminal_strouhal(1.0, 2.0, re_f, batch)
        want = np.array([float(terminal_states_batch(1.0, 2.0, re_f, c).strouhal)
                         for c in SAMPLES])
        assert np.isinf(got[2]) and np.isinf(want[2])   # ends stationary
        np.testing.assert_allclose(got, want, rtol=1e-10)


def test_lowest_folds_match_find_fold(folds):
    """find_fold integrates with LSODA (rtol 1e-11), the batch with RK4 (200+ steps; 400
    steps moved the fold by 4e-11): they agree to ~1e-9 (docs/calibration.md)."""
    assert folds.fallbacks == 0
    for c, re_f, speed in zip(SAMPLES, folds.re_f, folds.speed_at_stroke_start):
        fold = find_fold(1.0, 1.0, c)
        assert re_f == pytest.approx(fold.re_f, rel=1e-8)
        # R(v) is flat at the fold: the speed is known less well than the Re_f
        assert speed == pytest.approx(fold.speed_at_stroke_start, rel=1e-3)


def test_a_sample_does_not_depend_on_its_batch(folds):
    alone = lowest_folds(1.0, 1.0, ConstantsBatch(SAMPLES[1:2]))
    assert alone.re_f[0] == folds.re_f[1]
    mixed = ConstantsBatch([SAMPLES[1], SAMPLES[0], SAMPLES[2]])
    assert np.array_equal(terminal_strouhal(1.0, 1.0, 1e4, mixed)[:2],
                          terminal_strouhal(1.0, 1.0, 1e4, ConstantsBatch(SAMPLES[1::-1])))


def test_newton_failure_falls_back_to_find_fold(monkeypatch, folds):
    monkeypatch.setattr(batched_fold, 'MAX_NEWTON', 0)
    result = lowest_folds(1.0, 1.0, ConstantsBatch(SAMPLES[:1]))
    assert result.fallbacks == 1
    assert result.re_f[0] == pytest.approx(folds.re_f[0], rel=1e-8)


def test_constants_model_batched_equals_one_by_one():
    names = ('c_l_i', 'c_l_pi4')
    rows = np.array([[4.8, 1.02], [5.1, 0.97]])
    fast = ConstantsModel(names, PAPER, re_f=1e4, outputs=('st_star', 'tau_star'))(rows)
    slow = ConstantsModel(names, PAPER, re_f=1e4, outputs=('st_star', 'tau_star'),
                          batched=False)(rows)
    for q in fast:
        np.testing.assert_allclose(fast[q], slow[q], rtol=1e-10)
    assert all(math.isfinite(v) for v in fast['st_star'])
