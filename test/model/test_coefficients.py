"""C_L and C_D (eq. 2.4): the paper's values, the plate's symmetries and the limits."""
import math
import warnings

import numpy as np
import paper_reference as ref
import pytest

from flapping_ros.model.coefficients import (
    attached_drag,
    attached_lift,
    drag_coefficient,
    fold_attack_angle,
    lift_coefficient,
    separated_drag,
    separated_lift,
    stall_blend,
)
from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.dynamics import aero_forces, horizontal_acceleration

ALPHAS = np.radians(np.linspace(0.0, 90.0, 181))
RES = [10.0, 1e2, 1e3, 1e4, 1e5]


@pytest.mark.parametrize('re', RES)
def test_matches_the_papers_formula_on_0_to_90_degrees(re):
    ours_l = lift_coefficient(ALPHAS, re)
    ours_d = drag_coefficient(ALPHAS, re)
    for alpha, cl, cd in zip(ALPHAS, ours_l, ours_d):
        # The renormalised blend differs from the paper's by < 1e-12 (documented).
        assert cl == pytest.approx(ref.c_l(alpha, re), abs=1e-11)
        assert cd == pytest.approx(ref.c_d(alpha, re), abs=1e-11)


def test_lift_is_odd_and_drag_even_in_the_attack_angle():
    alpha = np.radians(np.linspace(-90.0, 90.0, 721))
    for re in RES:
        np.testing.assert_allclose(lift_coefficient(-alpha, re), -lift_coefficient(alpha, re),
                                   atol=1e-15)
        np.testing.assert_allclose(drag_coefficient(-alpha, re), drag_coefficient(alpha, re),
                                   atol=1e-15)


def test_fore_aft_symmetry_period_pi():
    alpha = np.radians(np.linspace(-89.0, 89.0, 179))
    np.testing.assert_allclose(fold_attack_angle(alpha + np.pi), alpha, atol=1e-12)
    np.testing.assert_allclose(fold_attack_angle(alpha - np.pi), alpha, atol=1e-12)
    np.testing.assert_allclose(lift_coefficient(alpha + np.pi, 100.0),
                               lift_coefficient(alpha, 100.0), atol=1e-12)


def test_limits():
    # Zero lift edge-on and face-on; drag face-on is the normal-plate drag.
    assert lift_coefficient(0.0, 100.0) == 0.0
    assert lift_coefficient(math.pi / 2, 100.0) == pytest.approx(0.0, abs=1e-15)
    for re in RES:
        assert drag_coefficient(math.pi / 2, re) == pytest.approx(1.8 + 20.0 / re, rel=1e-13)
    # Fully separated far above stall, attached far below: the blend selects the forms.
    assert stall_blend(0.0) == pytest.approx(0.5 * (1 + math.tanh(3.0)), rel=1e-12)
    assert stall_blend(math.pi / 2) == 0.0
    small = math.radians(1.0)
    assert lift_coefficient(small, 1e3) == pytest.approx(
        stall_blend(small) * attached_lift(small)
        + (1 - stall_blend(small)) * separated_lift(small))
    big = math.radians(80.0)
    assert drag_coefficient(big, 1e3) == pytest.approx(separated_drag(big, 1e3), rel=1e-5)
    assert drag_coefficient(small, 1e3) == pytest.approx(attached_drag(small, 1e3), rel=5e-3)
    # Peak separated lift at 45 degrees.
    assert separated_lift(math.pi / 4) == pytest.approx(PAPER.c_l_pi4)


def test_forces_are_finite_and_continuous_at_vx_zero_and_at_rest():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for vy in (-3.0, -1e-3, 1e-3, 3.0):
            at_zero = np.array(aero_forces(0.0, vy, re_f=100.0, amplitude=1.0))
            for eps in (1e-9, -1e-9):
                near = np.array(aero_forces(eps, vy, re_f=100.0, amplitude=1.0))
                np.testing.assert_allclose(near, at_zero, atol=1e-7 * max(1, vy * vy))
        rest = np.array(aero_forces(0.0, 0.0, re_f=100.0, amplitude=1.0))
        assert np.all(rest == 0.0)
        # Stroke reversal while moving: finite, and continuous in v_y through 0.
        a = horizontal_acceleration(0.25, np.array([0.5, 0.5]), 1.0, 1.0, 100.0)
        assert np.all(np.isfinite(a))
        left = aero_forces(0.5, -1e-9, re_f=100.0, amplitude=1.0)
        right = aero_forces(0.5, 1e-9, re_f=100.0, amplitude=1.0)
        np.testing.assert_allclose(left[0], right[0], atol=1e-8)


def test_vectorised_over_arrays():
    alpha = np.radians(np.linspace(0, 90, 12)).reshape(3, 4)
    re = np.array([10.0, 100.0, 1000.0, 1e4])
    assert lift_coefficient(alpha, re).shape == (3, 4)
    assert drag_coefficient(alpha, re).shape == (3, 4)
    assert drag_coefficient(alpha, re)[1, 2] == pytest.approx(ref.c_d(alpha[1, 2], re[2]),
                                                              abs=1e-11)


def test_changed_constants_are_used():
    c = AeroConstants(c_l_pi4=1.2, c_d_pi2_hr=2.0)
    assert drag_coefficient(math.pi / 2, 100.0, constants=c) == pytest.approx(2.0 + 0.2)
    assert separated_lift(math.pi / 4, constants=c) == pytest.approx(1.2)
