"""The dimensionless equations of motion of the heaving plate (paper eq. 2.3).

Scales: length = chord l, time = 1/f, speed = l f, force per unit span = rho l^3 f^2.
Inputs: M = (m + m11)/(rho l^2), A = a/l, Re_f = rho a f l / mu.

    y'(t')   = A sin(2 pi t'),  v_y'(t') = 2 pi A cos(2 pi t')        (imposed heave)
    dx'/dt'  = v_x'
    dv_x'/dt' = 1/(2M) |v'| [C_L(alpha, Re) v_y' - C_D(alpha, Re) v_x']
    alpha = arctan(v_y'/v_x'),  Re = (Re_f / A) |v'|

Lift is perpendicular to the velocity, ``L = 1/2 |v| C_L (v_y, -v_x)``, drag opposite to it,
``D = -1/2 |v| C_D (v_x, v_y)``. The Re-dependent parts are multiplied out with |v| so the forces
stay finite (and go to zero) at v = 0, where C_D itself diverges like 1/Re: there the low-Re
drag becomes the linear drag C_D^{pi/2,LR} A / Re_f. Every function is numpy-vectorised.
This module has the only copy of the equations; every tool calls it.
"""
import numpy as np

from flapping_ros.model.coefficients import (
    HALF_PI,
    ScalarMath,
    blend_from_components,
    fold_half_turn,
    stall_blend_slope_at_normal,
)
from flapping_ros.model.constants import PAPER

TWO_PI = 2.0 * np.pi


def heave_position(t, amplitude, xp=np):
    """y'(t') = A sin(2 pi t') [chords]; the paper's vertical y is ROS z."""
    return amplitude * xp.sin(TWO_PI * xp.asarray(t, dtype=float))


def heave_velocity(t, amplitude, xp=np):
    """v_y'(t') = 2 pi A cos(2 pi t') [chords per period]."""
    return TWO_PI * amplitude * xp.cos(TWO_PI * xp.asarray(t, dtype=float))


def attack_angle(vx, vy, xp=np):
    """alpha = arctan(v_y / v_x) folded onto (-pi/2, pi/2] [rad]; pi/2 at v_x = 0, 0 at v = 0."""
    return fold_half_turn(xp.arctan2(vy, vx))


def instantaneous_reynolds(vx, vy, amplitude, re_f, *, xp=np):
    """Re = (Re_f / A) |v'| (paper section 2.2)."""
    return (re_f / amplitude) * xp.hypot(vx, vy)


def _force_products(vx, vy, amplitude, re_f, c, xp):
    """|v| C_L and |v| C_D of eq. 2.4, the 1/Re and 1/sqrt(Re) terms multiplied out (finite at v=0).

    The trigonometric functions of the folded attack angle are written with the components
    (|v| sin alpha = v_y sgn v_x, |v| sin 2 alpha = 2 v_x v_y / |v|, sin^2 alpha = v_y^2/|v|^2),
    so every term keeps its relative precision for any v_x/v_y: near rest (v_x -> 0) the lift
    is ~ 2 C_L^{pi/4} v_x exactly, where sin(2 arctan2(v_y, v_x)) would be rounding noise once
    v_x/v_y < 1e-16. At v = 0 every product is 0.
    """
    speed = xp.hypot(vx, vy)
    inverse = (speed != 0) / (speed + (speed == 0))  # 1/|v|, and 0 at v = 0
    abs_vx, abs_vy = xp.abs(vx), xp.abs(vy)
    f = blend_from_components(abs_vx, abs_vy, constants=c, xp=xp)
    sin2 = (vy * inverse) ** 2
    speed_cl = (f * c.c_l_i * xp.copysign(1.0, vx) * vy
                + (1.0 - f) * c.c_l_pi4 * 2.0 * vx * vy * inverse)
    speed_cd_attached = (c.c_d_0_ft * speed + c.c_d_0_sf * xp.sqrt(speed * amplitude / re_f)
                         + c.c_d_i * sin2 * speed)
    speed_cd_separated = (c.c_d_pi2_hr * speed + c.c_d_pi2_lr * amplitude / re_f) * sin2
    return speed_cl, f * speed_cd_attached + (1.0 - f) * speed_cd_separated


def aero_forces(vx, vy, amplitude, re_f, *, constants=PAPER, xp=np):
    """Dimensionless lift and drag per unit span, each as (x, y) components.

    Returns ``(lift_x, lift_y, drag_x, drag_y)`` in units of rho l^3 f^2 (per unit span):
    lift 1/2 |v| C_L (v_y, -v_x), drag -1/2 |v| C_D (v_x, v_y) (eq. 2.3 with eq. 2.4).
    """
    speed_cl, speed_cd = _force_products(vx, vy, amplitude, re_f, constants, xp)
    return 0.5 * speed_cl * vy, -0.5 * speed_cl * vx, -0.5 * speed_cd * vx, -0.5 * speed_cd * vy


def horizontal_acceleration(t, vx, mass, amplitude, re_f, *, constants=PAPER, xp=np):
    """dv_x'/dt' of eq. 2.3 at time t' [periods] and speed v_x' [chords per period]."""
    vy = heave_velocity(t, amplitude, xp)
    speed_cl, speed_cd = _force_products(vx, vy, amplitude, re_f, constants, xp)
    return (0.5 / mass) * (speed_cl * vy - speed_cd * vx)


def equations_of_motion(t, state, mass, amplitude, re_f, *, constants=PAPER):
    """Right-hand side of eq. 2.3 for the state (x', v_x'); shaped for scipy's solve_ivp.

    ``state`` may be (2,) or (2, n) for a batch of plates.
    """
    vx = np.asarray(state[1], dtype=float)
    return np.stack([vx, horizontal_acceleration(t, vx, mass, amplitude, re_f,
                                                 constants=constants)])


def stationary_growth_rate(t, mass, amplitude, re_f, *, constants=PAPER):
    """d(dv_x'/dt')/dv_x' at v_x' = 0: the linearised rate k(t') of the stationary state [1/period].

    Exact linearisation of eq. 2.3 about v_x = 0 (alpha = +-pi/2, where f~ = 0):
    k = |v_y|/(2M) [-C_L'(pi/2) - C_D^{pi/2,HR}] - C_D^{pi/2,LR} A / (2 M Re_f), with the lift
    slope C_L'(pi/2) = f~'(pi/2) C_L^I - 2 C_L^{pi/4}. Section 5 keeps only 2 C_L^{pi/4}.
    """
    vy_abs = np.abs(heave_velocity(t, amplitude))
    c = constants
    lift_slope = stall_blend_slope_at_normal(constants=c) * c.c_l_i - 2.0 * c.c_l_pi4
    return (vy_abs * (-lift_slope - c.c_d_pi2_hr) - c.c_d_pi2_lr * amplitude / re_f) / (2.0 * mass)


__all__ = ['HALF_PI', 'ScalarMath', 'heave_position', 'heave_velocity', 'attack_angle',
           'instantaneous_reynolds', 'aero_forces', 'horizontal_acceleration',
           'equations_of_motion', 'stationary_growth_rate']
