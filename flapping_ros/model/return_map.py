"""Terminal flight states as fixed points of the half-stroke return map.

The forcing of eq. 2.3 enters only through |v_y| (lift is odd and drag even in alpha), and
|v_y'| = 2 pi A |cos 2 pi t'| has period 1/2. So v_x'(t' + 1/2) = P(v_x'(t')) with one map P
(taken at phase t' = 0, stroke start), and every terminal state is a fixed point of P:
v_x' = 0 (stationary, by symmetry) and the flight branches v* > 0 (their mirror images -v* too).
P is increasing (trajectories of a scalar ODE cannot cross); a fixed point is stable when its
multiplier P'(v*) < 1. From a stable branch: U' = 2 (x'(1/2) - x'(0)) on the periodic orbit,
St = 2A/U' and Re_U = Re_f U'/A.

The map is evaluated for whole batches of (speed, M, A, Re_f) at once with fixed-step RK4
(:func:`half_stroke_map`), which is what makes parameter maps fast. :func:`flight_branches`
also finds the pairs of branches just above a fold, :func:`terminal_state` answers for any
v0 > 0 (the linear Floquet growth carries a tiny v0 to where the map is resolved), and both
refuse inputs outside :data:`MASS_RATIO_LIMITS` / :data:`RE_F_LIMITS` in one line.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.dynamics import ScalarMath, horizontal_acceleration
from flapping_ros.model.inputs import check_inputs
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, rk4
from flapping_ros.model.stability import stationary_log_multiplier, stationary_multiplier
from flapping_ros.util.errors import FlappingInputError, require_finite

#: Minimum RK4 steps per half stroke; docs/model.md gives the measured error against solve_ivp.
DEFAULT_STEPS = 200
#: Largest RK4 step times the local rate bound (see :func:`steps_needed`).
STEP_RATE_PRODUCT = 0.25
#: Speeds searched for fixed points, relative to A: St from 2/1e-4 down to 2/20 = 0.1.
SPEED_RANGE = (1e-4, 20.0)


def rate_bound(speed, mass, amplitude, re_f, *, constants=PAPER):
    """Estimate of max |d(dv_x'/dt')/dv_x'| for 0 < v_x' <= speed over a stroke [1/period].

    Central differences of eq. 2.3 at v_x' = speed and speed/2, at phases 0, 1/8 and 1/4 (the
    rate grows with |v|), and the linear low-Re drag C_D^{pi/2,LR} A / (2 M Re_f); vectorised.
    """
    speed = np.asarray(speed, dtype=float)
    rates = [constants.c_d_pi2_lr * amplitude / (2.0 * mass * re_f) + 0.0 * speed]
    for v in (speed, 0.5 * speed):
        h = 1e-4 * np.maximum(v, 1e-6)
        for t in (0.0, 0.125, 0.25):
            up = horizontal_acceleration(t, v + h, mass, amplitude, re_f, constants=constants)
            down = horizontal_acceleration(t, v - h, mass, amplitude, re_f, constants=constants)
            rates.append(np.abs(up - down) / (2.0 * h))
    return np.max(np.stack(np.broadcast_arrays(*rates)), axis=0)


def stretched_rate_bound(speed, mass, amplitude, re_f, *, constants=PAPER):
    """Rate bound times the largest time stretch 1 + w, over speeds up to ``speed``."""
    return np.max(np.stack([rate_bound(v, mass, amplitude, re_f, constants=constants)
                            * (1.0 + time_warp(v, amplitude))
                            for v in (speed, 0.25 * speed, 0.0625 * speed)]), axis=0)


def steps_needed(speed, mass, amplitude, re_f, *, constants=PAPER, minimum=DEFAULT_STEPS):
    """Even number of RK4 steps per half stroke, (stretched) step x rate <= STEP_RATE_PRODUCT."""
    bound = np.max(stretched_rate_bound(np.max(np.abs(speed)), mass, amplitude, re_f,
                                        constants=constants))
    # A narrow stall (delta_S below BLEND_WIDTH) is a steep step in the forces: the steps must
    # resolve it (measured: St off by 5e-4 at delta_S = 1e-3 with 200 steps, 6e-8 at 1e-2).
    blend_steps = minimum * BLEND_WIDTH / constants.delta_s
    if blend_steps > MAX_STEPS:
        raise FlappingInputError(
            f'delta_s = {constants.delta_s:g} rad is too narrow a stall for the half-stroke map '
            f'(it would need {blend_steps:.3g} RK4 steps per half stroke, limit {MAX_STEPS}); use '
            f'delta_s >= {minimum * BLEND_WIDTH / MAX_STEPS:g} rad')
    minimum = max(minimum, int(math.ceil(blend_steps)))
    steps = int(_steps_for_bound(bound, minimum))
    if steps > MAX_STEPS:
        raise FlappingInputError(
            f'the half-stroke map would need {steps} RK4 steps per half stroke here (stiff: '
            f'rate bound {bound:.3g} per period), more than {MAX_STEPS}; use A/M and Re_f '
            f'closer to the paper\'s range')
    return steps


#: Most RK4 steps per half stroke a single solve may take (far beyond the solver's input limits).
MAX_STEPS = 100000
#: Stall widths delta_S [rad] below this get proportionally more steps (paper: 0.087).
BLEND_WIDTH = 0.01


def _steps_for_bound(bound, minimum=DEFAULT_STEPS):
    steps = np.maximum(minimum, np.ceil(0.5 * bound / STEP_RATE_PRODUCT))
    return (2 * np.ceil(steps / 2)).astype(int)


#: Largest time stretch: the step at a stroke reversal is (1 - w) times the mean step.
MAX_WARP = 1.0


def time_warp(v0, amplitude):
    """Stretch w in [0, 1] of t'(s) = s + w sin(4 pi s) / (4 pi), fine at stroke reversal.

    At a stroke reversal (t' = 1/4) a slow plate's attack angle swings through 180 deg in a time
    ~ v_x' / (4 pi^2 A), so slow plates get small steps there (w -> 1) and fast ones
    uniform steps (w -> 0). s = 1/4 maps to t' = 1/4, where the drag has a kink (the stall
    blend acts on |alpha|), so an even step count always lands on it. For a plate near rest
    dt'/ds -> 0 there: the instant v_y' = 0 itself, where the flow is edgewise and the low-Re
    normal drag is absent, gets no weight (with w = 0.9 it got 0.1 of a step, which made P/v
    off by 3e-5 near rest at Re_f = 24.5; see integrate.reversal_step for the same effect).
    """
    return MAX_WARP / (1.0 + (np.asarray(v0, dtype=float) / (2.0 * np.pi * amplitude)) ** 2)


def half_stroke_map(v0, mass, amplitude, re_f, *, constants=PAPER, n_steps=None, warp=None):
    """P(v0) = v_x'(1/2) from v_x'(0) = v0, and the mean speed 2 (x'(1/2) - x'(0)).

    All arguments broadcast (numpy arrays of any shape). Fixed-step RK4 with ``n_steps`` steps
    (default: :func:`steps_needed` for the fastest plate in the batch) in the stretched time
    of :func:`time_warp` (``warp`` overrides the stretch, e.g. to difference two nearby runs
    on the same time grid).
    """
    v0, mass, amplitude, re_f = np.broadcast_arrays(
        np.asarray(v0, dtype=float), np.asarray(mass, dtype=float),
        np.asarray(amplitude, dtype=float), np.asarray(re_f, dtype=float))
    if n_steps is None:
        n_steps = steps_needed(v0, mass, amplitude, re_f, constants=constants)
    if n_steps % 2:
        raise ValueError(f'n_steps must be even (to land on the stroke reversal), got {n_steps}')
    warp = time_warp(v0, amplitude) if warp is None else np.broadcast_to(warp, v0.shape)
    omega = 4.0 * np.pi
    if v0.size == 1:  # one plate: the same scheme on floats (ScalarMath), ~5x faster
        v, x = _half_stroke_map_scalar(float(v0.flat[0]), float(mass.flat[0]),
                                       float(amplitude.flat[0]), float(re_f.flat[0]), constants,
                                       n_steps, float(warp.flat[0]))
        return np.full(v0.shape, v), np.full(v0.shape, x)

    def jacobian(s):
        return 1.0 + warp * np.cos(omega * s)

    def accel(s, v):
        t = s + warp * np.sin(omega * s) / omega
        return (horizontal_acceleration(t, v, mass, amplitude, re_f, constants=constants)
                * jacobian(s))

    x, v = rk4(accel, 0.0, np.zeros_like(v0), v0, 0.5 / n_steps, n_steps, jacobian)
    return v, 2.0 * x


def _half_stroke_map_scalar(v0, mass, amplitude, re_f, c, n_steps, warp):
    """:func:`half_stroke_map` for one plate on plain floats: returns (P(v0), 2 x'(1/2))."""
    omega = 4.0 * math.pi
    sin, cos = math.sin, math.cos

    def jacobian(s):
        return 1.0 + warp * cos(omega * s)

    def accel(s, v):
        t = s + warp * sin(omega * s) / omega
        return (horizontal_acceleration(t, v, mass, amplitude, re_f, constants=c, xp=ScalarMath)
                * jacobian(s))

    x, v = rk4(accel, 0.0, 0.0, v0, 0.5 / n_steps, n_steps, jacobian)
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


def _refine_roots(lo, hi, g_lo, g_hi, mass, amplitude, re_f, c, n_steps, iterations=30,
                  rtol=1e-12):
    """Solve P(v) = v inside brackets [lo, hi] (g = P - v of opposite signs at the ends).

    Safeguarded Newton, vectorised over brackets: each iteration evaluates P at v and
    v (1 + 1e-7) on the same time grid (so their difference is the derivative), keeps the
    bracket, and bisects when a Newton step would leave it. Returns (v*, P'(v*), U'(v*)).
    """
    lo, hi, g_lo, g_hi = (np.array(x, dtype=float) for x in (lo, hi, g_lo, g_hi))
    v = lo - g_lo * (hi - lo) / (g_hi - g_lo)  # regula falsi start
    v = np.where((v > lo) & (v < hi), v, 0.5 * (lo + hi))
    for _ in range(iterations):
        h = 1e-7 * v
        p, mean = half_stroke_map(np.stack([v, v + h]), mass, amplitude, re_f, constants=c,
                                  n_steps=n_steps, warp=time_warp(v, amplitude))
        g = p[0] - v
        slope = (p[1] - p[0]) / h
        done = np.abs(g) <= rtol * v
        if np.all(done):
            break
        keep_lo = np.sign(g) == np.sign(g_lo)
        lo, g_lo = np.where(keep_lo, v, lo), np.where(keep_lo, g, g_lo)
        hi = np.where(keep_lo, hi, v)
        with np.errstate(divide='ignore', invalid='ignore'):
            newton = v - g / (slope - 1.0)
        inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
        v = np.where(done, v, np.where(inside, newton, 0.5 * (lo + hi)))
    return v, slope, mean[0]


#: Input limits of the solvers (the paper: A/M in [0.01, 100], Re_f in [10, 1e5]). Beyond A/M =
#: 1e3 the plate relaxes within M/A << 1 period and the fixed-step map needs > 5000 steps per
#: half stroke (steps grow like A/M); solve then takes minutes. Below A/M = 1e-7 the change of
#: speed per half stroke (~0.2 A/M relative) nears the map's rounding. Re_f is limited only
#: loosely (the model has finite limits); below RE_F_FLOOR the stationary state is so stable
#: that no flight can exist (checked at RE_F_FLOOR, see :func:`flight_branches`).
MASS_RATIO_LIMITS = (1e-7, 1e3)
RE_F_LIMITS = (1e-6, 1e12)
RE_F_FLOOR = 10.0
#: Below this speed (times A) the state is carried by the linear growth (see terminal_state).
LINEAR_SPEED = 1e-6


def check_solver_inputs(mass, amplitude, re_f):
    """Validate (M, A, Re_f) for the solvers: finite, > 0, A/M and Re_f inside the limits.

    Raises FlappingInputError with one line naming the limit (the CLI exits 2 on it).
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    ratio = amplitude / mass
    low, high = MASS_RATIO_LIMITS
    if not low <= ratio <= high:
        why = ('the plate relaxes within M/A periods and the half-stroke map needs '
               f'> {int(5 * high)} RK4 steps per half stroke' if ratio > high else
               'the change of speed per half stroke (~0.2 A/M) nears rounding')
        raise FlappingInputError(
            f'A/M = {ratio:g} is outside the solver\'s range [{low:g}, {high:g}] (the paper '
            f'covers [0.01, 100]): beyond it {why}')
    low, high = RE_F_LIMITS
    if not low <= re_f <= high:
        raise FlappingInputError(
            f're_f = {re_f:g} is outside the solver\'s range [{low:g}, {high:g}]')
    return mass, amplitude, re_f


def _fold_pairs(speeds, ratio, evaluate):
    """Brackets of fixed-point pairs hidden between grid points (just above a fold).

    By the structure of the branches (:mod:`flapping_ros.studies.bifurcation`: each speed is a fixed
    point at exactly one Re_f = R(v), a fold is a local minimum (or maximum) of R), at fixed
    Re_f two fixed points close to a fold exist exactly where r(v) = P(v)/v has a local
    maximum above 1 (resp. minimum below 1) between them. So every interior local maximum of
    r on the grid that is still below 1 (minimum above 1) is refined by Brent's method on
    ln v; if the refined extremum crosses 1, its two sides are brackets.
    Returns a list of (lo, hi, g_lo, g_hi) with g = P(v) - v.
    """
    from scipy.optimize import minimize_scalar

    out = []
    for i in range(1, speeds.size - 1):
        is_max = ratio[i] >= ratio[i - 1] and ratio[i] >= ratio[i + 1] and ratio[i] < 1.0
        is_min = ratio[i] <= ratio[i - 1] and ratio[i] <= ratio[i + 1] and ratio[i] > 1.0
        if not (is_max or is_min):
            continue
        sign = -1.0 if is_max else 1.0

        def objective(logv):
            v = math.exp(logv)
            return sign * float(evaluate(v)) / v

        result = minimize_scalar(objective, bounds=(math.log(speeds[i - 1]),
                                                    math.log(speeds[i + 1])),
                                 method='bounded', options={'xatol': 1e-10})
        extreme = sign * result.fun
        if (is_max and extreme > 1.0) or (is_min and extreme < 1.0):
            v = math.exp(result.x)
            g_mid = (extreme - 1.0) * v
            lo, hi = speeds[i - 1], speeds[i + 1]
            out.append((lo, v, (ratio[i - 1] - 1.0) * lo, g_mid))
            out.append((v, hi, g_mid, (ratio[i + 1] - 1.0) * hi))
    return out


def flight_branches(mass: float, amplitude: float, re_f: float, *,
                    constants: AeroConstants = PAPER, n_grid: int = 48,
                    n_steps: int | None = None, speed_range: tuple[float, float] = SPEED_RANGE,
                    progress: Callable[[str], None] | None = None) -> list[FlightBranch]:
    """Every flight branch v* > 0 (stable and unstable), slowest first.

    Searches P(v) - v for sign changes on ``n_grid`` log-spaced speeds in
    ``speed_range`` times A, with the sign at v -> 0+ taken from the exact stationary
    multiplier, adds the pairs of fixed points just above a fold that fall between two grid
    points (:func:`_fold_pairs`), then refines each root to ~1e-12.
    Below Re_f = RE_F_FLOOR (stiff: the linear drag grows like 1/Re_f) the search is first
    made at RE_F_FLOOR: P rises strictly with Re_f at every speed (bifurcation module), so if
    P(v) < v for all v there, the same holds at every lower Re_f and there are no branches.

    Parameters
    ----------
    mass, amplitude, re_f : float
        M = (m + m11)/(rho l^2), A = a/l, Re_f = rho a f l/mu [-], each finite and > 0.
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).
    n_grid : int, optional
        Speeds on the search grid.
    n_steps : int, optional
        RK4 steps per half stroke (default: :func:`steps_needed`).
    speed_range : (float, float), optional
        Searched speeds relative to A.
    progress : callable, optional
        Called with one line of text at each stage (None: silent).

    Returns
    -------
    list of FlightBranch
        Each with ``speed_at_stroke_start`` and ``mean_speed`` U' [chords per period],
        ``strouhal`` St = 2A/U' [-], ``re_u`` = Re_f U'/A [-], ``multiplier`` P'(v*) [-] and
        ``stable`` (multiplier < 1). Empty if no flight state exists.

    Examples
    --------
    >>> from flapping_ros import flight_branches
    >>> [(round(b.strouhal, 2), b.stable) for b in flight_branches(1.0, 1.0, 1.0e4)]
    [(0.19, True)]
    >>> flight_branches(1.0, 1.0, 5.0)
    []
    """
    mass, amplitude, re_f = check_solver_inputs(mass, amplitude, re_f)
    report = progress or (lambda text: None)
    if re_f < RE_F_FLOOR:
        report(f'checking for flight at Re_f = {RE_F_FLOOR:g} first (P rises with Re_f)')
        if not flight_branches(mass, amplitude, RE_F_FLOOR, constants=constants, n_grid=n_grid,
                               n_steps=n_steps, speed_range=speed_range, progress=progress):
            return []
    speeds = amplitude * np.geomspace(speed_range[0], speed_range[1], n_grid)
    if n_steps is None:
        n_steps = steps_needed(speeds[-1], mass, amplitude, re_f, constants=constants)
    report(f'Re_f = {re_f:g}: half-stroke map on {n_grid} speeds ({n_steps} RK4 steps each)')
    p, _ = half_stroke_map(speeds, mass, amplitude, re_f, constants=constants, n_steps=n_steps)
    g = p - speeds
    lam0 = stationary_multiplier(mass, amplitude, re_f, constants=constants)
    grid = np.concatenate([[0.0], speeds])
    g_grid = np.concatenate([[lam0 - 1.0], g])
    change = np.nonzero(np.sign(g_grid[:-1]) * np.sign(g_grid[1:]) < 0)[0]
    lo, hi = grid[change], grid[change + 1]
    g_lo, g_hi = g_grid[change], g_grid[change + 1]
    # A bracket starting at 0 only tells the sign near 0: move its lower end off the origin.
    at_zero = lo == 0.0
    if np.any(at_zero):
        lo = lo.copy()
        lo[at_zero] = hi[at_zero] * 1e-6
        g_lo = g_lo.copy()
        p_lo, _ = half_stroke_map(lo[at_zero], mass, amplitude, re_f, constants=constants,
                                  n_steps=n_steps)
        g_lo[at_zero] = p_lo - lo[at_zero]
    report('looking for fixed-point pairs between grid speeds (folds)')
    pairs = _fold_pairs(speeds, p / speeds,
                        lambda v: half_stroke_map(v, mass, amplitude, re_f, constants=constants,
                                                  n_steps=n_steps)[0])
    if pairs:
        extra = np.array(pairs, dtype=float)
        lo, hi = np.concatenate([lo, extra[:, 0]]), np.concatenate([hi, extra[:, 1]])
        g_lo, g_hi = np.concatenate([g_lo, extra[:, 2]]), np.concatenate([g_hi, extra[:, 3]])
    if lo.size == 0:
        return []
    report(f'refining {lo.size} fixed point(s)')
    roots, slopes, means = _refine_roots(lo, hi, g_lo, g_hi, mass, amplitude, re_f, constants,
                                         n_steps, iterations=80)
    order = [int(i) for i in np.argsort(roots)]
    # one root per fixed point (brackets from the grid and from a fold pair can share a root)
    order = [i for k, i in enumerate(order)
             if k == 0 or roots[i] - roots[order[k - 1]] > 1e-9 * roots[i]]
    return [FlightBranch(float(roots[i]), float(means[i]), 2.0 * amplitude / float(means[i]),
                         re_f * float(means[i]) / amplitude, float(slopes[i]),
                         bool(slopes[i] < 1.0))
            for i in order]


@dataclasses.dataclass(frozen=True)
class TerminalState:
    """Where a plate started at v_x'(0) = v0 ends up."""

    stationary_stable: bool        # multiplier of v_x' = 0 below 1
    stationary_multiplier: float
    branch: 'FlightBranch | None'  # None: it ends stationary (or undetermined, see below)
    all_branches: tuple
    #: v0 below LINEAR_SPEED A: half strokes of linear growth/decay (Floquet) from v0 to
    #: LINEAR_SPEED A, where the map takes over (None: v0 was in the map's range).
    linear_half_strokes: 'float | None' = None
    #: Why no state can be given (None: the answer above holds).
    undetermined: 'str | None' = None

    @property
    def strouhal(self):
        if self.undetermined is not None:
            return math.nan
        return math.inf if self.branch is None else self.branch.strouhal

    @property
    def mean_speed(self):
        if self.undetermined is not None:
            return math.nan
        return 0.0 if self.branch is None else self.branch.mean_speed


def terminal_state(mass: float, amplitude: float, re_f: float, *,
                   constants: AeroConstants = PAPER, v0: float = PAPER_INITIAL_SPEED,
                   n_steps: int | None = None,
                   progress: Callable[[str], None] | None = None) -> TerminalState:
    """The state reached from v_x'(0) = v0 > 0 (paper: 0.01), without long integration.

    P is increasing, so the orbit from v0 moves monotonically (stroke to stroke) to the nearest
    fixed point in the direction of P(v0) - v0: the next branch above v0 if the plate speeds
    up, else the next one below it (or the stationary state).

    Tiny v0 (below v_lin = LINEAR_SPEED A): there P(v) = lambda_0 v (1 + O(v/A)), with
    lambda_0 the exact Floquet multiplier of v = 0 (stability.py): the nonlinear terms are
    O(v_x^2/v_y^2) outside the stroke reversal and act over a time O(v_x/A) at it. If
    P(v_lin)/v_lin - 1 has the sign of lambda_0 - 1 and differs from lambda_0 by less than
    half of |ln lambda_0| (checked), P(v)/v - 1 keeps that sign on all of (0, v_lin]: there is
    no fixed point there, and the orbit from v0 grows (lambda_0 > 1) or decays (< 1)
    geometrically, ~ln(v_lin/v0)/ln(lambda_0) half strokes, through it. The same holds when
    the correction has the sign of ln lambda_0 (it adds to the linear rate; for the paper's
    constants above Re_f*, the subcritical side), whatever its size. So a growing orbit
    reaches what the orbit from v_lin reaches, and a decaying one the stationary state.
    If the check fails (Re_f within ~1e-6 relative of Re_f*, where a branch can pass below
    v_lin), the state is reported as undetermined rather than guessed.

    Parameters
    ----------
    mass, amplitude, re_f : float
        M = (m + m11)/(rho l^2), A = a/l, Re_f = rho a f l/mu [-], each finite and > 0.
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).
    v0 : float, optional
        Initial speed v_x'(0) [chords per period], > 0.
    n_steps : int, optional
        RK4 steps per half stroke (default: :func:`steps_needed`).
    progress : callable, optional
        Called with one line of text at each stage (None: silent).

    Returns
    -------
    TerminalState
        ``branch`` (the FlightBranch reached, None if stationary), ``strouhal`` St [-] (inf
        stationary, nan undetermined), ``mean_speed`` U' [chords per period],
        ``stationary_stable``, ``stationary_multiplier`` lambda_0 [-], ``all_branches``.

    Examples
    --------
    >>> from flapping_ros import terminal_state
    >>> state = terminal_state(1.0, 1.0, 1.0e4)
    >>> state.stationary_stable, state.branch.stable, round(state.strouhal, 2)
    (False, True, 0.19)
    >>> terminal_state(1.0, 1.0, 5.0).strouhal
    inf
    """
    v0 = require_finite('initial speed v0', v0, above=0.0)
    mass, amplitude, re_f = check_solver_inputs(mass, amplitude, re_f)
    branches = flight_branches(mass, amplitude, re_f, constants=constants, n_steps=n_steps,
                               progress=progress)
    log_lam0 = float(stationary_log_multiplier(mass, amplitude, re_f, constants=constants))
    lam0 = stationary_multiplier(mass, amplitude, re_f, constants=constants)
    if not branches and log_lam0 < 0.0:
        # No flight state and v = 0 attracts: P(v) < v everywhere (P(v) > v would need a
        # fixed point above v, as P(v) < v for fast plates), so every orbit decays.
        return TerminalState(True, lam0, None, (), None)
    v_lin = LINEAR_SPEED * amplitude
    linear = None
    start = v0
    if v0 < v_lin:
        p_lin, _ = half_stroke_map(v_lin, mass, amplitude, re_f, constants=constants,
                                   n_steps=n_steps)
        log_ratio = math.log(float(p_lin) / v_lin) if p_lin > 0 else -math.inf
        same_side = log_lam0 != 0.0 and log_ratio * log_lam0 > 0.0
        # the nonlinear correction is small, or it pushes the same way as the linear rate
        small = abs(log_ratio - log_lam0) <= 0.5 * abs(log_lam0)
        along = (log_ratio - log_lam0) * log_lam0 > 0.0
        if not (same_side and (small or along)):
            return TerminalState(lam0 < 1.0, lam0, None, tuple(branches), None,
                                 f'v0 = {v0:g} is below {v_lin:g} (= {LINEAR_SPEED:g} A) and '
                                 f'Re_f is too close to Re_f* for the linear growth '
                                 f'(multiplier {lam0:.12g}) to decide the state')
        linear = math.log(v_lin / v0) / abs(log_lam0)
        if log_lam0 < 0.0:
            return TerminalState(lam0 < 1.0, lam0, None, tuple(branches), linear)
        start = v_lin
    p0, _ = half_stroke_map(start, mass, amplitude, re_f, constants=constants, n_steps=n_steps)
    speeds = [b.speed_at_stroke_start for b in branches]
    reached = None
    if p0 > start:
        above = [b for b, s in zip(branches, speeds) if s > start]
        reached = above[0] if above else None
    else:
        below = [b for b, s in zip(branches, speeds) if s <= start]
        reached = below[-1] if below else None
    if reached is not None and not reached.stable:
        reached = None  # only reachable exactly; numerically it would leave
    return TerminalState(lam0 < 1.0, lam0, reached, tuple(branches), linear)


@dataclasses.dataclass(frozen=True)
class TerminalBatch:
    """Terminal states of many plates, each array shaped like the broadcast inputs."""

    strouhal: np.ndarray               # St = 2A/U'; inf: ends stationary; nan: none found
    mean_speed: np.ndarray             # U' (0 if stationary, nan if none found)
    re_u: np.ndarray                   # Re_f U'/A
    multiplier: np.ndarray             # P'(v*) of the reached branch (nan if stationary)
    stationary_multiplier: np.ndarray  # lambda_0 of v_x' = 0


def _group_by_steps(steps):
    """Indices grouped by RK4 step count rounded up to 200 * 2^k (few groups, similar work)."""
    levels = np.ceil(np.log2(np.maximum(steps, DEFAULT_STEPS) / DEFAULT_STEPS)).astype(int)
    return {int(DEFAULT_STEPS * 2 ** level): np.nonzero(levels == level)[0]
            for level in np.unique(levels)}


def terminal_states_batch(mass, amplitude, re_f, *, constants=PAPER, v0=PAPER_INITIAL_SPEED,
                          n_grid=16, speed_range=SPEED_RANGE, n_steps=None):
    """Terminal state reached from v_x'(0) = v0 for every (M, A, Re_f), in vectorised batches.

    Same rule as :func:`terminal_state`: P is increasing, so the plate moves stroke by stroke
    from v0 to the nearest fixed point in the direction of P(v0) - v0. Only that fixed point is
    bracketed, on ``n_grid`` log-spaced speeds from v0 to ``speed_range[1]`` A, then refined.
    Cases are grouped by the RK4 step count they need (or all use ``n_steps``).
    Returns a :class:`TerminalBatch` of arrays shaped like the broadcast inputs.
    """
    mass, amplitude, re_f = (np.asarray(a, dtype=float) for a in (mass, amplitude, re_f))
    shape = np.broadcast(mass, amplitude, re_f).shape
    m, a, r = (np.broadcast_to(x, shape).ravel() for x in (mass, amplitude, re_f))
    for name, values in (('mass M', m), ('amplitude A', a), ('re_f', r)):
        if not np.all(np.isfinite(values) & (values > 0)):
            raise FlappingInputError(f'{name} must be finite and > 0 everywhere')
    top = a * speed_range[1]
    if not (math.isfinite(v0) and 0 < v0 < np.min(top)):
        raise FlappingInputError(
            f'initial speed v0 must be > 0 and below {speed_range[1]:g} A, got {v0!r}')
    lam0 = np.exp(stationary_log_multiplier(m, a, r, constants=constants))
    strouhal, mean_speed, multiplier = (np.full(m.size, np.nan) for _ in range(3))
    if n_steps is None:
        groups = _group_by_steps(_steps_for_bound(stretched_rate_bound(top, m, a, r,
                                                                       constants=constants)))
    else:
        groups = {int(n_steps): np.arange(m.size)}
    fraction = np.linspace(0.0, 1.0, n_grid)[None, :]
    for steps_here, idx in groups.items():
        mi, ai, ri = m[idx, None], a[idx, None], r[idx, None]
        speeds = v0 * (top[idx, None] / v0) ** fraction  # speeds[:, 0] == v0
        p, _ = half_stroke_map(speeds, mi, ai, ri, constants=constants, n_steps=steps_here)
        g = p - speeds
        up = g[:, 0] > 0
        crossing = g[:, 1:] <= 0
        has_root = up & crossing.any(axis=1)
        j = np.argmax(crossing, axis=1) + 1
        rows = np.arange(idx.size)
        lo = np.where(has_root, speeds[rows, j - 1], np.nan)
        hi = np.where(has_root, speeds[rows, j], np.nan)
        g_lo = np.where(has_root, g[rows, j - 1], np.nan)
        g_hi = np.where(has_root, g[rows, j], np.nan)
        stationary = ~up & (lam0[idx] < 1.0)
        # Slowing down although v = 0 is unstable: a stable branch lies in (0, v0).
        tiny = ~up & ~stationary
        if np.any(tiny):
            lo[tiny], hi[tiny] = 1e-6 * v0, v0
            p_tiny, _ = half_stroke_map(lo[tiny], mi[tiny, 0], ai[tiny, 0], ri[tiny, 0],
                                        constants=constants, n_steps=steps_here)
            g_lo[tiny], g_hi[tiny] = p_tiny - lo[tiny], g[tiny, 0]
        sel = np.nonzero(np.isfinite(lo))[0]
        if sel.size:
            _, slopes, means = _refine_roots(lo[sel], hi[sel], g_lo[sel], g_hi[sel], mi[sel, 0],
                                             ai[sel, 0], ri[sel, 0], constants, steps_here)
            target = idx[sel]
            multiplier[target] = slopes
            mean_speed[target] = means
            strouhal[target] = 2.0 * a[target] / means
        strouhal[idx[stationary]] = np.inf
        mean_speed[idx[stationary]] = 0.0
    re_u = r * mean_speed / a
    return TerminalBatch(*(x.reshape(shape) for x in (strouhal, mean_speed, re_u, multiplier,
                                                       lam0)))
