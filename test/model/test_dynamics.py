"""Eq. 2.3 against the paper's text, force geometry, and the dimensional rig (eq. 2.1)."""
import math

import numpy as np
import paper_reference as ref
import pytest

from flapping_ros.model.dynamics import (
    ScalarMath,
    aero_forces,
    equations_of_motion,
    horizontal_acceleration,
)
from flapping_ros.model.scaling import RigDimensions, dimensionless_inputs

rng = np.random.default_rng(7)
CASES = [(m, a, r, t, v) for m, a, r, t, v in zip(
    10 ** rng.uniform(-1, 1, 40), 10 ** rng.uniform(-1, 1, 40), 10 ** rng.uniform(1, 5, 40),
    rng.uniform(0, 1, 40), 10 ** rng.uniform(-2, 1.5, 40))]


@pytest.mark.parametrize('mass,amplitude,re_f,t,vx', CASES[:20])
def test_acceleration_matches_the_papers_equation(mass, amplitude, re_f, t, vx):
    expected = ref.acceleration(t, vx, mass, amplitude, re_f)
    # Lift and drag nearly cancel at times, so compare on the scale of either force; the
    # renormalised stall blend (coefficients.py) moves them by ~1e-13 of that scale.
    scale = (vx ** 2 + (2 * math.pi * amplitude) ** 2) / mass
    assert horizontal_acceleration(t, vx, mass, amplitude, re_f) == pytest.approx(
        expected, rel=1e-10, abs=1e-11 * scale)
    # The float fast path used by the live rig is the same function.
    assert horizontal_acceleration(t, vx, mass, amplitude, re_f, xp=ScalarMath) == pytest.approx(
        horizontal_acceleration(t, vx, mass, amplitude, re_f), rel=1e-13, abs=1e-14 * scale)


def test_force_geometry_and_symmetries():
    vx = 10 ** rng.uniform(-2, 1.5, 200) * rng.choice([-1, 1], 200)
    vy = rng.normal(0, 5, 200)
    lift_x, lift_y, drag_x, drag_y = aero_forces(vx, vy, re_f=1e3, amplitude=1.0)
    np.testing.assert_allclose(lift_x * vx + lift_y * vy, 0.0, atol=1e-9)  # lift perpendicular
    cross = drag_x * vy - drag_y * vx
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)                    # drag parallel...
    assert np.all(drag_x * vx + drag_y * vy <= 0.0)                        # ...and opposed
    # Horizontal force depends on |v_y| only, and is odd in v_x (fore-aft mirror).
    fx = lift_x + drag_x
    up = aero_forces(vx, -vy, re_f=1e3, amplitude=1.0)
    np.testing.assert_allclose(up[0] + up[2], fx, rtol=1e-12, atol=1e-12)
    mirror = aero_forces(-vx, vy, re_f=1e3, amplitude=1.0)
    np.testing.assert_allclose(mirror[0] + mirror[2], -fx, rtol=1e-12, atol=1e-12)


def test_state_derivative_shape_for_batches():
    state = np.array([[0.0, 1.0, 2.0], [0.5, 1.0, 2.0]])
    out = equations_of_motion(0.1, state, 1.0, 1.0, 100.0)
    assert out.shape == (2, 3)
    np.testing.assert_array_equal(out[0], state[1])


def test_dimensional_rig_reproduces_eq_2_1_in_si_units():
    rig = RigDimensions(chord=0.04, span=0.2, frequency=2.5, density=1000.0)
    mass, amplitude, re_f = 1.7, 0.8, 350.0
    mu = rig.viscosity(amplitude, re_f)
    m_eff = rig.effective_mass_per_span(mass)
    a = rig.amplitude_m(amplitude)
    assert rig.density * a * rig.frequency * rig.chord / mu == pytest.approx(re_f)
    assert m_eff / (rig.density * rig.chord ** 2) == pytest.approx(mass)
    # Eq. 2.1 in SI at one instant, with the paper's coefficients evaluated at the SI Re.
    t, vx_si = 0.13, 0.21
    vy_si = 2 * math.pi * a * rig.frequency * math.cos(2 * math.pi * rig.frequency * t)
    speed = math.hypot(vx_si, vy_si)
    re = rig.density * rig.chord * speed / mu
    alpha = math.atan(abs(vy_si) / vx_si)  # the paper's range; lift x-component uses |v_y|
    accel_si = (rig.density * rig.chord / (2 * m_eff) * speed
                * (ref.c_l(alpha, re) * abs(vy_si) - ref.c_d(alpha, re) * vx_si))
    accel = horizontal_acceleration(t * rig.frequency, vx_si / rig.speed_scale, mass,
                                    amplitude, re_f)
    scale = rig.density * rig.chord * speed ** 2 / m_eff
    assert accel * rig.speed_scale * rig.frequency == pytest.approx(accel_si, abs=1e-11 * scale)
    # Force in newtons for the whole span = effective mass x acceleration.
    lift_x, _, drag_x, _ = aero_forces(vx_si / rig.speed_scale, vy_si / rig.speed_scale, re_f=re_f,
                                       amplitude=amplitude)
    assert (lift_x + drag_x) * rig.force_scale == pytest.approx(
        rig.effective_mass(mass) * accel_si, abs=1e-11 * scale * rig.effective_mass(mass))


def test_dimensionless_inputs_round_trip():
    mass, amplitude, re_f = dimensionless_inputs(
        chord=0.05, frequency=1.0, density=1000.0, viscosity=1e-3, amplitude_m=0.05,
        plate_mass_per_span=2.0, added_mass_per_span=0.5)
    assert amplitude == pytest.approx(1.0)
    assert re_f == pytest.approx(1000 * 0.05 * 1.0 * 0.05 / 1e-3)
    assert mass == pytest.approx(2.5 / (1000 * 0.05 ** 2))
    rig = RigDimensions(chord=0.05, frequency=1.0, density=1000.0)
    assert rig.viscosity(amplitude, re_f) == pytest.approx(1e-3)
