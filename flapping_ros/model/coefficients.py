"""Lift and drag coefficients C_L(alpha, Re), C_D(alpha, Re) of eq. 2.4, for every flight direction.

The paper writes them for alpha in [0, pi/2]. A thin flat plate is symmetric fore-aft and
top-bottom, so for any direction of the velocity the attack angle is folded into
(-pi/2, pi/2] (``alpha = arctan(v_y / v_x)``), lift is odd and drag even in it, and the stall
blend is evaluated on ``|alpha|``.

One deliberate detail: the paper's blend f(alpha) = (1 - tanh((alpha - alpha_S)/delta_S))/2 is
not exactly zero at alpha = pi/2 (9.4e-14 for the paper's constants), which would give a
plate in face-on flow a spurious lift ~5e-13 whose sign jumps at v_x = 0. We use the blend
renormalised so that it vanishes at pi/2,
``f~ = (f - f(pi/2)) / (1 - f(pi/2))``; with the paper's constants the coefficients change by
less than 1e-12 (far below the paper's RelTol 1e-10), and C_L is then exactly zero and
continuous at alpha = +-pi/2, so the stationary state v_x = 0 is an exact equilibrium.
The blend is evaluated as (1 - e^{-2 beta/delta_S}) / (1 + e^z) (beta = pi/2 - |alpha|,
z = 2 (|alpha| - alpha_S)/delta_S, arguments clipped): the same function, without cancellation
near 90 deg and without overflow for any delta_S > 0 (5e-324 gave a numpy overflow warning,
1e-3 a math range error in the Floquet slope).
All functions are numpy-vectorised (scalars or broadcastable arrays).
"""
import math

import numpy as np

from flapping_ros.model.constants import PAPER

HALF_PI = 0.5 * math.pi


class ScalarMath:
    """The few numpy functions the model uses, on plain Python floats (5-10x faster per call).

    Pass ``xp=ScalarMath`` to the model's functions to evaluate them on floats, as the live
    rig's stepper does; the default ``xp=numpy`` handles scalars and arrays alike.
    """

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    tanh = staticmethod(math.tanh)
    cosh = staticmethod(math.cosh)
    sqrt = staticmethod(math.sqrt)
    hypot = staticmethod(math.hypot)
    arctan2 = staticmethod(math.atan2)
    abs = staticmethod(abs)
    exp = staticmethod(math.exp)
    expm1 = staticmethod(math.expm1)
    copysign = staticmethod(math.copysign)
    pi = math.pi

    @staticmethod
    def clip(value, low, high):
        return min(max(value, low), high)

    @staticmethod
    def asarray(value, dtype=float):
        return float(value)


def fold_attack_angle(alpha, xp=np):
    """Fold any angle [rad] onto (-pi/2, pi/2] (fore-aft symmetry, period pi).

    Angles outside [-pi, pi] are first wrapped (numpy path only).
    """
    if xp is np:
        alpha = np.asarray(alpha, dtype=float)
        alpha = np.where(np.abs(alpha) > np.pi, np.mod(alpha + np.pi, 2 * np.pi) - np.pi, alpha)
    return fold_half_turn(alpha)


def fold_half_turn(alpha):
    """Fold an angle in [-pi, pi] (e.g. from arctan2) onto (-pi/2, pi/2]; floats or arrays."""
    return alpha - math.pi * (alpha > HALF_PI) + math.pi * (alpha <= -HALF_PI)


#: Blend arguments are clipped to +-BLEND_CLIP delta_S: there the logistic is 0 or 1 to far below
#: rounding (exp(-2 BLEND_CLIP) ~ 1e-35), and no division by a tiny delta_S can overflow.
BLEND_CLIP = 40.0


def _logistic(u, xp=np):
    """1 / (1 + exp(-u)) with full relative precision on both tails, no overflow."""
    e = xp.exp(-xp.abs(u))
    return ((u >= 0) + (u < 0) * e) / (1.0 + e)


def _blend_from_angles(abs_alpha, complement, c, xp=np):
    """f~(|alpha|) from |alpha| and its complement beta = pi/2 - |alpha| (both in [0, pi/2]).

    With z = 2 (|alpha| - alpha_S) / delta_S the paper's blend is f = 1 / (1 + e^z), and the
    renormalised one is exactly f~ = (f - f(pi/2)) / (1 - f(pi/2)) = (1 - e^{-2 beta/delta_S})
    / (1 + e^z): no difference of nearly equal numbers, so it keeps its relative precision as
    beta -> 0 (a plate almost at rest, v_x << v_y), and, with the arguments clipped, no
    overflow for any delta_S > 0 (a tiny delta_S is a step at alpha_S).
    """
    width = c.delta_s
    limit = BLEND_CLIP * width
    z = 2.0 * xp.clip(abs_alpha - c.alpha_s, -limit, limit) / width
    gap = 2.0 * xp.clip(complement, 0.0, limit) / width
    return -xp.expm1(-gap) * _logistic(-z, xp)


def blend_from_components(abs_vx, abs_vy, *, constants=PAPER, xp=np):
    """f~ of eq. 2.4 for the velocity (|v_x|, |v_y|): |alpha| = arctan(|v_y|/|v_x|) [-].

    Both angles come from arctan2 of the components, so the complement beta = arctan(|v_x|/|v_y|)
    is accurate even when v_x/v_y is below rounding of pi/2 (see :func:`_blend_from_angles`).
    """
    return _blend_from_angles(xp.arctan2(abs_vy, abs_vx), xp.arctan2(abs_vx, abs_vy), constants, xp)


def stall_blend(alpha, *, constants=PAPER, xp=np):
    """Weight f~(|alpha|) of the attached-flow form in eq. 2.4 (1 attached, 0 separated).

    The paper's f renormalised to vanish at |alpha| = pi/2 (see module docstring).
    """
    return _blend_folded(fold_attack_angle(alpha, xp), constants, xp)


def stall_blend_slope_at_normal(*, constants=PAPER):
    """d f~ / d|alpha| at |alpha| = pi/2 [1/rad] (enters the exact Floquet rate, stability.py).

    Exactly -(2/delta_S) / (1 + exp(2 (pi/2 - alpha_S)/delta_S)), evaluated in logarithms so
    that it underflows to 0 (never overflows) for a narrow stall.
    """
    alpha_s, delta_s = constants.alpha_s, constants.delta_s
    x = 2.0 * (HALF_PI - alpha_s) / delta_s if delta_s > 1e-300 else math.inf
    if x > 1400.0:
        return 0.0  # below the smallest float: exp(-1400) < 1e-600
    log_tail = -x - math.log1p(math.exp(-x)) if x > 0 else -math.log1p(math.exp(x))
    return -math.exp(math.log(2.0) - math.log(delta_s) + log_tail)


def skin_friction_drag(re, *, constants=PAPER, xp=np):
    """C_D^0(Re) = C_D^{0,FT} + C_D^{0,SF} / sqrt(Re): edgewise drag (eq. 2.4)."""
    return constants.c_d_0_ft + constants.c_d_0_sf / xp.sqrt(re)


def normal_drag(re, *, constants=PAPER, xp=np):
    """C_D^{pi/2}(Re) = C_D^{pi/2,HR} + C_D^{pi/2,LR} / Re: plate in normal flow (eq. 2.4)."""
    return constants.c_d_pi2_hr + constants.c_d_pi2_lr / xp.asarray(re, dtype=float)


# Private forms take an angle already folded onto (-pi/2, pi/2]; the public ones fold first.
def _attached_lift(a, c, xp):
    return c.c_l_i * xp.sin(a)


def _separated_lift(a, c, xp):
    return c.c_l_pi4 * xp.sin(2.0 * a)


def _blend_folded(a, c, xp):
    abs_a = xp.abs(a)
    return _blend_from_angles(abs_a, HALF_PI - abs_a, c, xp)


def attached_lift(alpha, *, constants=PAPER, xp=np):
    """C_L^A = C_L^I sin(alpha), attached flow (eq. 2.4); odd in alpha."""
    return _attached_lift(fold_attack_angle(alpha, xp), constants, xp)


def attached_drag(alpha, re, *, constants=PAPER, xp=np):
    """C_D^A = C_D^0(Re) + C_D^I sin^2(alpha), attached flow (eq. 2.4); even in alpha."""
    return (skin_friction_drag(re, constants=constants, xp=xp)
            + constants.c_d_i * xp.sin(fold_attack_angle(alpha, xp)) ** 2)


def separated_lift(alpha, *, constants=PAPER, xp=np):
    """C_L^S = C_L^{pi/4} sin(2 alpha), separated flow (eq. 2.4); odd in alpha."""
    return _separated_lift(fold_attack_angle(alpha, xp), constants, xp)


def separated_drag(alpha, re, *, constants=PAPER, xp=np):
    """C_D^S = C_D^{pi/2}(Re) sin^2(alpha), separated flow (eq. 2.4); even in alpha."""
    return normal_drag(re, constants=constants, xp=xp) * xp.sin(fold_attack_angle(alpha, xp)) ** 2


def lift_coefficient(alpha, re, *, constants=PAPER, xp=np):
    """C_L(alpha, Re) of eq. 2.4 [-]; alpha [rad] any direction (lift does not depend on Re)."""
    del re  # the paper's lift does not depend on Re; kept for a uniform signature
    a = fold_attack_angle(alpha, xp)
    f = _blend_folded(a, constants, xp)
    return f * _attached_lift(a, constants, xp) + (1.0 - f) * _separated_lift(a, constants, xp)


def drag_coefficient(alpha, re, *, constants=PAPER, xp=np):
    """C_D(alpha, Re) of eq. 2.4 [-]; alpha [rad] any direction, Re > 0."""
    f = stall_blend(alpha, constants=constants, xp=xp)
    return (f * attached_drag(alpha, re, constants=constants, xp=xp)
            + (1.0 - f) * separated_drag(alpha, re, constants=constants, xp=xp))
