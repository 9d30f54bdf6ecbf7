"""Stability of the stationary state v_x' = 0 (paper section 5).

Exact: the half-stroke Floquet multiplier of the linearised eq. 2.3,
    lambda_0 = exp( integral_0^{1/2} k(t') dt' ),   tau' = 1 / (2 ln lambda_0),
with k(t') from :func:`flapping_ros.model.dynamics.stationary_growth_rate`. Because the low-Re
drag term becomes linear, |v| C_D^{pi/2,LR}/Re = C_D^{pi/2,LR} A/Re_f, and mean |v_y'| over a
stroke is exactly 4A, the integral has the closed form

    1/tau' = (2A/M) [ 2 C_L^{pi/4} - f~'(pi/2) C_L^I - C_D^{pi/2,HR} - C_D^{pi/2,LR}/(4 Re_f) ].

Eq. 5.3 of the paper is this without the term f~'(pi/2) C_L^I: the slope of the stall blend at
alpha = 90 deg, ~1e-12 for the paper's alpha_S = 15 deg, delta_S = 5 deg, so there eq. 5.3 (and
eq. 5.2, Re_f* = C_D^{pi/2,LR} / (4 (2 C_L^{pi/4} - C_D^{pi/2,HR})) = 25) is exact for the
linearised dynamics, not only in the "steady v_y = 4af" approximation it was derived with.
It becomes an approximation when the stall is broad enough to reach 90 deg (large
delta_S or alpha_S), and tau' always describes only the early, linear growth or decay.
"""
from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from flapping_ros.model.coefficients import stall_blend_slope_at_normal
from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.dynamics import stationary_growth_rate
from flapping_ros.model.inputs import check_inputs

# Gauss-Legendre nodes for each quarter stroke (|v_y| has a kink at t' = 1/4).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(64)


def stationary_log_multiplier(mass, amplitude, re_f, *, constants=PAPER):
    """ln lambda_0 = integral over a half stroke of the linearised rate k(t'), by quadrature.

    Vectorised over mass, amplitude, re_f. Independent of the closed form below.
    """
    total = 0.0
    for start in (0.0, 0.25):
        t = start + 0.125 * (_NODES + 1.0)
        shape = np.broadcast(np.asarray(mass), np.asarray(amplitude), np.asarray(re_f)).shape
        tt = t.reshape((-1,) + (1,) * len(shape))
        k = stationary_growth_rate(tt, np.asarray(mass, dtype=float),
                                   np.asarray(amplitude, dtype=float),
                                   np.asarray(re_f, dtype=float), constants=constants)
        total = total + 0.125 * np.tensordot(_WEIGHTS, k, axes=(0, 0))
    return total


#: Largest ln(lambda_0) whose exponential is a finite float.
_LOG_FLOAT_MAX = math.log(np.finfo(float).max)


def stationary_multiplier(mass, amplitude, re_f, *, constants=PAPER):
    """Half-stroke Floquet multiplier lambda_0 of v_x' = 0 (< 1: stationary state stable).

    ``inf`` (without an overflow warning) when ln lambda_0 > 709.78, i.e. the multiplier
    exceeds the largest float; :func:`stationary_log_multiplier` gives its logarithm.
    """
    log_mult = float(stationary_log_multiplier(*check_inputs(mass, amplitude, re_f),
                                               constants=constants))
    return math.inf if log_mult > _LOG_FLOAT_MAX else math.exp(log_mult)


def tau_prime(mass: npt.ArrayLike, amplitude: npt.ArrayLike, re_f: npt.ArrayLike, *,
              constants: AeroConstants = PAPER) -> float | np.ndarray:
    """Exact growth (> 0) or decay (< 0) time of the stationary state tau' [periods].

    From the half-stroke Floquet multiplier lambda_0 of v_x' = 0: tau' = 1 / (2 ln lambda_0)
    (section 5; equals eq. 5.3 when the stall blend has no slope at 90 deg).

    Parameters
    ----------
    mass, amplitude, re_f : float or array_like
        M = (m + m11)/(rho l^2), A = a/l, Re_f = rho a f l/mu [-]; numpy broadcasting.
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).

    Returns
    -------
    float or numpy.ndarray
        tau' [periods] (a float for scalar inputs): > 0 the stationary state is unstable
        (speeds grow like exp(t'/tau')), < 0 it is stable; inf exactly at Re_f*.

    Examples
    --------
    >>> from flapping_ros import tau_prime
    >>> round(tau_prime(1.0, 1.0, 1.0e5), 4)     # eq. 5.3: 1 / (2 (0.2 - 20/4e5))
    2.5006
    >>> round(tau_prime(1.0, 1.0, 10.0), 4)      # below Re_f* = 25: decay
    -1.6667
    >>> tau_prime(1.0, [0.5, 1.0], 1.0e5).shape
    (2,)
    """
    log_mult = np.asarray(stationary_log_multiplier(mass, amplitude, re_f, constants=constants),
                          dtype=float)
    with np.errstate(divide='ignore'):
        result = np.where(log_mult == 0.0, np.inf, 0.5 / np.where(log_mult == 0, 1, log_mult))
    return result if result.ndim else float(result)


def exact_lift_slope_term(*, constants=PAPER):
    """-C_L'(pi/2) = 2 C_L^{pi/4} - f~'(pi/2) C_L^I: the exact destabilising lift slope."""
    return (2.0 * constants.c_l_pi4
            - stall_blend_slope_at_normal(constants=constants) * constants.c_l_i)


def critical_re_f(*, constants: AeroConstants = PAPER) -> float:
    """Exact critical Re_f* where tau' changes sign (independent of M and A).

    Closed form of the Floquet multiplier: C_D^{pi/2,LR} / (4 (-C_L'(pi/2) - C_D^{pi/2,HR})),
    eq. 5.2 with the exact lift slope (:func:`exact_lift_slope_term`).

    Parameters
    ----------
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).

    Returns
    -------
    float
        Re_f* [-]: the stationary plate is stable below it, unstable above; inf if it is
        never unstable.

    Examples
    --------
    >>> from flapping_ros import critical_re_f, PAPER_CONSTANTS
    >>> round(critical_re_f(), 6)                # eq. 5.2: 20 / (4 (2 - 1.8))
    25.0
    >>> round(critical_re_f(constants=PAPER_CONSTANTS.replace(c_d_pi2_lr=40.0)), 6)
    50.0
    """
    excess = exact_lift_slope_term(constants=constants) - constants.c_d_pi2_hr
    return constants.c_d_pi2_lr / (4.0 * excess) if excess > 0 else math.inf


def tau_prime_eq_5_3(mass, amplitude, re_f, *, constants=PAPER):
    """The paper's closed form eq. 5.3.

    1/tau' = 2A/M [2C_L^{pi/4} - C_D^{pi/2,HR} - C_D^{pi/2,LR}/(4Re_f)].
    """
    c = constants
    rate = 2.0 * np.asarray(amplitude, dtype=float) / mass * (
        2.0 * c.c_l_pi4 - c.c_d_pi2_hr - c.c_d_pi2_lr / (4.0 * np.asarray(re_f, dtype=float)))
    return _inverse(rate)


def _inverse(rate):
    """1/rate with 1/0 = inf (the critical point), scalars returned as floats."""
    rate = np.asarray(rate, dtype=float)
    with np.errstate(divide='ignore'):
        result = np.where(rate == 0.0, np.inf, 1.0 / np.where(rate == 0.0, 1.0, rate))
    return result if result.ndim else float(result)


def tau_prime_star_eq_5_3(mass, amplitude, *, constants=PAPER):
    """High-Re_f limit of eq. 5.3: tau'* = M / (2A (2 C_L^{pi/4} - C_D^{pi/2,HR})) (= 2.5 M/A)."""
    return _inverse(2.0 * np.asarray(amplitude, dtype=float) / mass
                    * (2.0 * constants.c_l_pi4 - constants.c_d_pi2_hr))


def critical_re_f_eq_5_2(*, constants=PAPER):
    """The paper's eq. 5.2: Re_f* = C_D^{pi/2,LR} / (4 (2 C_L^{pi/4} - C_D^{pi/2,HR})) (= 25)."""
    excess = 2.0 * constants.c_l_pi4 - constants.c_d_pi2_hr
    return constants.c_d_pi2_lr / (4.0 * excess) if excess > 0 else math.inf


#: Re_f searched for the sign change of tau'.
CRITICAL_SEARCH = (1.0e-3, 1.0e9)


def floquet_critical_re_f(mass: npt.ArrayLike, amplitude: npt.ArrayLike, *,
                          constants: AeroConstants = PAPER,
                          bounds: tuple[float, float] = CRITICAL_SEARCH) -> float | np.ndarray:
    """Re_f* [-] where the exact Floquet tau'(M, A, Re_f) changes sign, for each (M, A).

    Root of ln lambda_0(Re_f) (:func:`flapping_ros.model.stability.stationary_log_multiplier`,
    increasing in Re_f, by quadrature) solved in log Re_f to ~1e-14 by
    ``scipy.optimize.elementwise.find_root``; an independent check of
    eq. 5.2 and of :func:`flapping_ros.model.stability.critical_re_f`.

    Parameters
    ----------
    mass, amplitude : float or array_like
        M and A [-]; numpy broadcasting.
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).
    bounds : (float, float), optional
        Re_f searched.

    Returns
    -------
    float or numpy.ndarray
        Re_f* [-] shaped like the broadcast inputs: inf where the stationary state stays
        stable up to ``bounds[1]``, 0 where it is unstable already at ``bounds[0]``.

    Examples
    --------
    >>> from flapping_ros import floquet_critical_re_f
    >>> [round(float(r), 6) for r in floquet_critical_re_f([0.5, 2.0], 1.0)]
    [25.0, 25.0]
    """
    mass, amplitude = np.broadcast_arrays(np.asarray(mass, dtype=float),
                                          np.asarray(amplitude, dtype=float))
    shape = mass.shape
    m, a = mass.ravel(), amplitude.ravel()

    # scipy's Chandrupatla (find_root) rather than our Illinois (bracketing.solve_bracketed):
    # benchmarks/bench_bracketing.py measured 13 vs 36 multiplier evaluations per (M, A),
    # 0.25 vs 0.46 s for 1024 points, both within 4.4e-16 of critical_re_f().
    from scipy.optimize.elementwise import find_root

    def log_multiplier(x, m_, a_):
        return stationary_log_multiplier(m_, a_, np.exp(x), constants=constants)

    lo = np.full(m.size, math.log(bounds[0]))
    hi = np.full(m.size, math.log(bounds[1]))
    f_lo, f_hi = log_multiplier(lo, m, a), log_multiplier(hi, m, a)
    root = np.where(f_lo == 0.0, bounds[0], np.where(f_hi == 0.0, bounds[1], np.nan))
    inside = (f_lo < 0.0) & (f_hi > 0.0)   # ln lambda_0 increases with Re_f
    if np.any(inside):
        found = find_root(log_multiplier, (lo[inside], hi[inside]),
                          args=(m[inside], a[inside]),
                          tolerances={'xatol': 1e-14, 'xrtol': 1e-14})
        root[inside] = np.where(found.success, np.exp(found.x), np.nan)
    root = np.where(f_hi < 0, np.inf, np.where(f_lo > 0, 0.0, root))
    return root.reshape(shape) if shape else float(root[0])
