"""Terminal flight states as fixed points of the half-stroke return map.

The forcing of eq. 2.3 enters only through |v_y| (lift is odd and drag even in alpha), and
|v_y'| = 2 pi A |cos 2 pi t'| has period 1/2. So v_x'(t' + 1/2) = P(v_x'(t')) with one map P
(taken at phase t' = 0, stroke start), and every terminal state is a fixed point of P:
v_x' = 0 (stationary, by symmetry) and the flight branches v* > 0 (their mirror images -v* too).
P is increasing (trajectories of a scalar ODE cannot cross); a fixed point is stable when its
multiplier P'(v*) < 1. From a stable branch: U' = 2 (x'(1/2) - x'(0)) on the periodic orbit,
St = 2A/U' and Re_U = Re_f U'/A.

The map is evaluated for whole batches of (speed, M, A, Re_f) at once with fixed-step RK4
(:func:`half_stroke_map`), which is what makes parameter maps fast.
"""
import dataclasses
import math

import numpy as np

from .constants import PAPER
from .dynamics import horizontal_acceleration
from .errors import FlappingInputError
from .integrate import PAPER_INITIAL_SPEED, rk4
from .rig import check_inputs
from .stability import stationary_multiplier

#: Minimum RK4 steps per half stroke; the README gives the measured error against solve_ivp.
DEFAULT_STEPS = 200
#: Largest RK4 step times the local rate bound (see :func:`steps_needed`).
STEP_RATE_PRODUCT = 0.25
#: Speeds searched for fixed points, relative to A: St from 2/1e-4 down to 2/40 = 0.05.
SPEED_RANGE = (1e-4, 40.0)


def rate_bound(speed, mass, amplitude, re_f, c=PAPER):
    """Upper bound of |d(dv_x'/dt')/dv_x'| for |v_x'| <= speed [1/period] (RK4 step control)."""
    v = np.hypot(speed, 2.0 * np.pi * amplitude)
    coefficient_sum = c.c_d_0_ft + c.c_d_i + c.c_d_pi2_hr + c.c_l_i + 2.0 * c.c_l_pi4
    return (2.0 * v * coefficient_sum + c.c_d_0_sf * np.sqrt(v * amplitude / re_f)
            + c.c_d_pi2_lr * amplitude / re_f) / (2.0 * mass)


def steps_needed(speed, mass, amplitude, re_f, c=PAPER, minimum=DEFAULT_STEPS):
    """RK4 steps per half stroke so that step x rate bound <= STEP_RATE_PRODUCT (at least minimum)."""
    bound = float(np.max(rate_bound(np.abs(speed), mass, amplitude, re_f, c)))
    return max(int(minimum), int(math.ceil(0.5 * bound / STEP_RATE_PRODUCT)))


def half_stroke_map(v0, mass, amplitude, re_f, c=PAPER, n_steps=None):
    """P(v0) = v_x'(1/2) from v_x'(0) = v0, and the mean speed 2 (x'(1/2) - x'(0)).

    All arguments broadcast (numpy arrays of any shape). Fixed-step RK4 with ``n_steps`` steps
    (default: :func:`steps_needed` for the fastest plate in the batch).
    """
    v0, mass, amplitude, re_f = np.broadcast_arrays(
        np.asarray(v0, dtype=float), np.asarray(mass, dtype=float),
        np.asarray(amplitude, dtype=float), np.asarray(re_f, dtype=float))
    if n_steps is None:
        n_steps = steps_needed(v0, mass, amplitude, re_f, c)

    def accel(t, v):
        return horizontal_acceleration(t, v, mass, amplitude, re_f, c)

    x, v = rk4(accel, 0.0, np.zeros_like(v0), v0, 0.5 / n_steps, n_steps)
    return v, 2.0 * x


@dataclasses.dataclass(frozen=True)
class FlightBranch:
    """One fixed point v* > 0 of the half-stroke map (dimensionless)."""

    speed_at_stroke_start: float   # v_x'(0) on the periodic orbit
    mean_speed: float              # U' (stroke average)
    strouhal: float                # St = 2A / U'
    re_u: float                    # Re_U = Re_f U' / A
    multiplier: float              # P'(v*); < 1 stable
    stable: bool

    def as_dict(self):
        return dataclasses.asdict(self)


def _refine_roots(lo, hi, g_lo, mass, amplitude, re_f, c, n_steps, iterations=60, rtol=1e-12):
    """Vectorised bisection/regula-falsi (Illinois) for P(v) - v = 0 inside [lo, hi]."""
    lo, hi = lo.astype(float).copy(), hi.astype(float).copy()
    g_lo = g_lo.astype(float).copy()
    p_hi, _ = half_stroke_map(hi, mass, amplitude, re_f, c, n_steps)
    g_hi = p_hi - hi
    side = np.zeros(lo.shape, dtype=int)
    for _ in range(iterations):
        if np.all((hi - lo <= rtol * np.abs(hi)) | (np.minimum(np.abs(g_lo), np.abs(g_hi))
                                                     <= 1e-3 * rtol * np.abs(hi))):
            break
        denom = g_hi - g_lo
        mid = np.where(denom != 0.0, hi - g_hi * (hi - lo) / np.where(denom != 0, denom, 1.0),
                       0.5 * (lo + hi))
        bad = ~((mid > lo) & (mid < hi))
        mid = np.where(bad, 0.5 * (lo + hi), mid)
        p_mid, _ = half_stroke_map(mid, mass, amplitude, re_f, c, n_steps)
        g_mid = p_mid - mid
        same_as_lo = np.sign(g_mid) == np.sign(g_lo)
        # Illinois: halve the retained end's value when the same end is kept twice.
        g_hi = np.where(same_as_lo & (side == 1), 0.5 * g_hi, g_hi)
        g_lo = np.where(~same_as_lo & (side == -1), 0.5 * g_lo, g_lo)
        lo = np.where(same_as_lo, mid, lo)
        g_lo = np.where(same_as_lo, g_mid, g_lo)
        hi = np.where(same_as_lo, hi, mid)
        g_hi = np.where(same_as_lo, g_hi, g_mid)
        side = np.where(same_as_lo, 1, -1)
    return np.where(np.abs(g_lo) < np.abs(g_hi), lo, hi)


def _branch(v_star, mass, amplitude, re_f, c, n_steps):
    h = 1e-6 * max(v_star, 1e-3)
    p, mean = half_stroke_map(np.array([v_star - h, v_star, v_star + h]), mass, amplitude, re_f,
                              c, n_steps)
    multiplier = float((p[2] - p[0]) / (2 * h))
    mean_speed = float(mean[1])
    return FlightBranch(float(v_star), mean_speed, 2.0 * amplitude / mean_speed,
                        re_f * mean_speed / amplitude, multiplier, multiplier < 1.0)


def flight_branches(mass, amplitude, re_f, c=PAPER, n_grid=48, n_steps=None,
                    speed_range=SPEED_RANGE):
    """Every flight branch v* > 0 (stable and unstable), slowest first, as FlightBranch.

    Searches P(v) - v for sign changes on ``n_grid`` log-spaced speeds in
    ``speed_range`` times A, with the sign at v -> 0+ taken from the exact stationary
    multiplier, then refines each root to ~1e-13. Two branches closer together than the grid
    spacing (only just above a fold) can be missed; :mod:`bifurcation` follows branches.
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    speeds = amplitude * np.geomspace(speed_range[0], speed_range[1], n_grid)
    if n_steps is None:
        n_steps = steps_needed(speeds[-1], mass, amplitude, re_f, c)
    p, _ = half_stroke_map(speeds, mass, amplitude, re_f, c, n_steps)
    g = p - speeds
    lam0 = stationary_multiplier(mass, amplitude, re_f, c)
    speeds = np.concatenate([[0.0], speeds])
    g = np.concatenate([[lam0 - 1.0], g])
    change = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    if change.size == 0:
        return []
    lo, hi = speeds[change], speeds[change + 1]
    # A bracket starting at 0 only tells the sign near 0: move its lower end off the origin.
    at_zero = lo == 0.0
    if np.any(at_zero):
        lo = lo.copy()
        lo[at_zero] = hi[at_zero] * 1e-6
    g_lo_p, _ = half_stroke_map(lo, mass, amplitude, re_f, c, n_steps)
    roots = _refine_roots(lo, hi, g_lo_p - lo, mass, amplitude, re_f, c, n_steps)
    return [_branch(v, mass, amplitude, re_f, c, n_steps) for v in roots]


@dataclasses.dataclass(frozen=True)
class TerminalState:
    """Where a plate started at v_x'(0) = v0 ends up."""

    stationary_stable: bool        # multiplier of v_x' = 0 below 1
    stationary_multiplier: float
    branch: 'FlightBranch | None'  # None: it ends stationary
    all_branches: tuple

    @property
    def strouhal(self):
        return math.inf if self.branch is None else self.branch.strouhal

    @property
    def mean_speed(self):
        return 0.0 if self.branch is None else self.branch.mean_speed


def terminal_state(mass, amplitude, re_f, c=PAPER, v0=PAPER_INITIAL_SPEED,
                   n_steps=None):
    """The state reached from v_x'(0) = v0 > 0 (paper: 0.01), without long integration.

    P is increasing, so the orbit from v0 moves monotonically (stroke to stroke) to the nearest
    fixed point in the direction of P(v0) - v0: the next branch above v0 if the plate speeds
    up, else the next one below it (or the stationary state).
    """
    if not (math.isfinite(v0) and v0 > 0):
        raise FlappingInputError(f'initial speed v0 must be finite and > 0, got {v0!r}')
    branches = flight_branches(mass, amplitude, re_f, c, n_steps=n_steps)
    lam0 = stationary_multiplier(mass, amplitude, re_f, c)
    p0, _ = half_stroke_map(v0, mass, amplitude, re_f, c, n_steps)
    speeds = [b.speed_at_stroke_start for b in branches]
    reached = None
    if p0 > v0:
        above = [b for b, s in zip(branches, speeds) if s > v0]
        reached = above[0] if above else None
    else:
        below = [b for b, s in zip(branches, speeds) if s <= v0]
        reached = below[-1] if below else None
    if reached is not None and not reached.stable:
        reached = None  # only reachable exactly; numerically it would leave
    return TerminalState(lam0 < 1.0, lam0, reached, tuple(branches))
