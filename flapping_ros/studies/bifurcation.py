"""Bifurcation diagram of the flight states against Re_f, from the half-stroke return map.

A flight state is a fixed point of the half-stroke map P (see :mod:`flapping_ros.model.return_map`):
G(v, Re_f) = P(v; Re_f) - v = 0 with v = v_x'(0) > 0. Two facts make the whole diagram cheap:

1. For v_x' > 0 the only Re_f-dependent terms of eq. 2.3 are drags (C_D^{0,SF}/sqrt(Re) and
   C_D^{pi/2,LR}/Re), which fall as Re_f rises, and lift does not depend on Re. So dv_x'/dt'
   and, by comparison of solutions, P rise strictly with Re_f at fixed v. Each speed v is a
   fixed point for exactly one Re_f = R(v) (or none): all flight branches together are the
   graph of one function R(v), found by a root solve in log Re_f for many v at once.
2. Differentiating G(v, R(v)) = 0: G_v = -G_R R'(v) with G_R > 0, so a branch point is stable
   (multiplier P'(v) < 1) exactly where R(v) increases. A local minimum of R(v) is a fold
   (saddle-node, multiplier 1); the lowest fold is the lower edge of the hysteresis window:
   below it no flight state exists. As v -> 0+, R(v) -> Re_f*, where the Floquet multiplier
   of the stationary state crosses 1; the bifurcation there is subcritical when the branch
   leaves towards Re_f < Re_f* (an unstable branch: hysteresis), supercritical otherwise.

Similarity (exact): with u = v'/A, eq. 2.3 becomes du/dt' = (A/M) g(u, t', Re_f) (every term
of |v| C v scales as A^2, the Re-dependent ones included, as Re = Re_f |u|). So St, the fold
Re_f and A tau'/M depend on A/M and Re_f only; :func:`fold_map` uses this (and the tests
check it by direct computation).

The map is evaluated either by the core's vectorised fixed-step RK4
(:func:`flapping_ros.model.return_map.half_stroke_map`) or, where A/M is large and RK4 would need
tens of thousands of steps per half stroke, by scipy's LSODA (stiff-capable, rtol 1e-11)
on the core's :func:`flapping_ros.model.dynamics.horizontal_acceleration`, point by point.
"""
import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from flapping_ros.model.bracketing import solve_bracketed
from flapping_ros.model.constants import PAPER
from flapping_ros.model.dynamics import ScalarMath, horizontal_acceleration
from flapping_ros.model.inputs import check_inputs
from flapping_ros.model.return_map import half_stroke_map, steps_needed
from flapping_ros.model.stability import floquet_critical_re_f, stationary_log_multiplier
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.progress import Progress, map_tasks

#: Re_f searched for R(v).
RE_F_SEARCH = (1.0, 1.0e8)
#: Speeds sampled, in units of A (St from 2/1e-3 down to 2/40 = 0.05).
SPEED_SEARCH = (1.0e-3, 40.0)
#: Speeds searched for folds, in units of A.
FOLD_SEARCH = (1.0e-2, 20.0)
#: Estimated seconds per RK4 evaluation and per point, and per LSODA half stroke (this machine).
_RK4_STEP_COST = (2.5e-5, 1.2e-7)
_LSODA_COST = 4.0e-3


class HalfStrokeMap:
    """P(v; Re_f) = v_x'(1/2) from v_x'(0) = v, and the mean speed 2 x'(1/2), for one (M, A).

    ``method``: 'rk4' (core, vectorised fixed step), 'lsoda' (adaptive, stiff-capable, per
    point) or 'auto' (whichever is estimated cheaper for the batch). Counts evaluations.
    """

    def __init__(self, mass, amplitude, *, constants=PAPER, method='auto'):
        self.mass, self.amplitude, _ = check_inputs(mass, amplitude, 1.0)
        if method not in ('auto', 'rk4', 'lsoda'):
            raise FlappingInputError(f"map method must be auto, rk4 or lsoda, got {method!r}")
        self.c = constants
        self.method = method
        self.evaluations = 0

    def rk4_steps(self, speed_max, re_f_min):
        """RK4 steps per half stroke the core would use for these speeds and Re_f."""
        return steps_needed(speed_max, self.mass, self.amplitude, re_f_min, constants=self.c)

    def choose(self, speeds, re_f):
        """'rk4' or 'lsoda' for this batch."""
        if self.method != 'auto':
            return self.method
        n = np.size(speeds)
        steps = self.rk4_steps(np.max(np.abs(speeds)), np.min(re_f))
        rk4_cost = 4 * steps * (_RK4_STEP_COST[0] + _RK4_STEP_COST[1] * n)
        return 'rk4' if rk4_cost <= _LSODA_COST * n else 'lsoda'

    def __call__(self, speeds, re_f):
        """(P, mean speed) for broadcast arrays ``speeds`` [l f] and ``re_f``."""
        speeds, re_f = np.broadcast_arrays(np.asarray(speeds, dtype=float),
                                           np.asarray(re_f, dtype=float))
        self.evaluations += speeds.size
        if self.choose(speeds, re_f) == 'rk4':
            n_steps = self.rk4_steps(np.max(np.abs(speeds)), np.min(re_f))
            return half_stroke_map(speeds, self.mass, self.amplitude, re_f, constants=self.c,
                                   n_steps=n_steps)
        p = np.empty(speeds.shape)
        mean = np.empty(speeds.shape)
        for i in np.ndindex(speeds.shape):
            p[i], mean[i] = self._lsoda(float(speeds[i]), float(re_f[i]))
        return p, mean

    def _lsoda(self, v0, re_f):
        m, a, c = self.mass, self.amplitude, self.c

        def rhs(t, y):
            return (y[1], horizontal_acceleration(t, y[1], m, a, re_f, constants=c, xp=ScalarMath))

        scale = max(abs(v0), 1e-3 * a)
        result = solve_ivp(rhs, (0.0, 0.5), [0.0, v0], method='LSODA', rtol=1e-11,
                           atol=1e-13 * scale)
        if not result.success:
            raise RuntimeError(f'solve_ivp failed: {result.message}')
        return result.y[1, -1], 2.0 * result.y[0, -1]


def branch_re_f(speeds, hsm, re_f_bounds=RE_F_SEARCH, guess=None):
    """R(v): the Re_f at which speed v [l f] is a fixed point of P, for an array of speeds.

    inf where P(v) < v even at ``re_f_bounds[1]`` (no flight state at this speed), nan where
    P(v) > v already at ``re_f_bounds[0]``. ``guess`` = (lo, hi) arrays of Re_f tried as a
    tighter bracket first (points where it does not bracket fall back to the bounds).
    """
    v = np.atleast_1d(np.asarray(speeds, dtype=float)).ravel()
    out = np.full(v.size, np.nan)
    todo = np.arange(v.size)
    log_bounds = (math.log(re_f_bounds[0]), math.log(re_f_bounds[1]))

    def g(x, idx):
        p, _ = hsm(v[todo_now][idx], np.exp(x))
        return p - v[todo_now][idx]

    brackets = []
    if guess is not None:
        lo_g, hi_g = (np.clip(np.log(np.atleast_1d(np.asarray(b, dtype=float)).ravel()
                                     * np.ones(v.size)), *log_bounds) for b in guess)
        brackets.append((lo_g, hi_g))
    brackets.append((np.full(v.size, log_bounds[0]), np.full(v.size, log_bounds[1])))
    for attempt, (lo_all, hi_all) in enumerate(brackets):
        if todo.size == 0:
            break
        todo_now = todo
        idx = np.arange(todo.size)
        lo, hi = lo_all[todo], hi_all[todo]
        f_lo, f_hi = g(lo, idx), g(hi, idx)
        ok = (f_lo <= 0) & (f_hi >= 0)
        if attempt == len(brackets) - 1:
            out[todo[f_hi < 0]] = np.inf
            out[todo[f_lo > 0]] = np.nan
        if np.any(ok):
            sel = np.nonzero(ok)[0]
            todo_now = todo[sel]
            roots = solve_bracketed(g, lo[sel], hi[sel], f_lo[sel], f_hi[sel], xtol=1e-13)
            out[todo[sel]] = np.exp(roots)
        todo = todo[~ok]
    return out


def branch_properties(speeds, re_f, hsm):
    """Mean speed, multiplier P'(v) (central difference) at fixed points (v, Re_f)."""
    v = np.asarray(speeds, dtype=float)
    h = 1e-6 * np.maximum(v, 1e-3 * hsm.amplitude)
    probe = np.stack([v - h, v, v + h], axis=-1)
    p, mean = hsm(probe, np.asarray(re_f, dtype=float)[..., None])
    return mean[..., 1], (p[..., 2] - p[..., 0]) / (2 * h)


@dataclasses.dataclass(frozen=True)
class Fold:
    """A saddle-node of the flight branches: R(v) has a local minimum here (multiplier 1)."""

    re_f: float
    speed_at_stroke_start: float
    mean_speed: float
    strouhal: float
    re_u: float
    multiplier: float

    def as_dict(self):
        return dataclasses.asdict(self)


def _refine_fold(hsm, v_lo, v_hi, r_lo, r_hi, r_mid, xatol=1e-7):
    """Minimise R(v) over [v_lo, v_hi] (Brent on log v); r_* are R at the ends and inside."""
    r_top = max(r_lo, r_hi)
    r_bottom = max(r_mid - 2.0 * (r_top - r_mid), 0.5 * r_mid)

    def r_of(logv):
        v = math.exp(logv)
        value = branch_re_f([v], hsm, guess=([r_bottom], [1.0001 * r_top]))[0]
        return value if math.isfinite(value) else 1e300

    result = minimize_scalar(r_of, bounds=(math.log(v_lo), math.log(v_hi)), method='bounded',
                             options={'xatol': xatol})
    v = math.exp(result.x)
    re_f = float(result.fun)
    mean, mult = branch_properties(np.array([v]), np.array([re_f]), hsm)
    a = hsm.amplitude
    return Fold(re_f, v, float(mean[0]), 2 * a / float(mean[0]), re_f * float(mean[0]) / a,
                float(mult[0]))


def find_folds(mass, amplitude, *, constants=PAPER, n_grid=25, method='auto', hsm=None,
               speed_search=FOLD_SEARCH):
    """Every fold of the flight branches (local minima of R(v)), lowest Re_f first.

    R(v) is sampled on ``n_grid`` log-spaced speeds in ``speed_search`` times A, each interior
    local minimum refined by Brent's method to |d log v| < 1e-7 (Re_f to ~1e-10).
    """
    hsm = HalfStrokeMap(mass, amplitude, constants=constants, method=method) if hsm is None else hsm
    speeds = hsm.amplitude * np.geomspace(*speed_search, n_grid)
    r = branch_re_f(speeds, hsm)
    folds = []
    for i in _local_minima(r):
        folds.append(_refine_fold(hsm, speeds[i - 1], speeds[i + 1], r[i - 1], r[i + 1], r[i]))
    return sorted(folds, key=lambda f: f.re_f)


def _local_minima(r):
    finite = np.isfinite(r)
    return [i for i in range(1, r.size - 1)
            if finite[i - 1] and finite[i] and finite[i + 1]
            and r[i] <= r[i - 1] and r[i] < r[i + 1]]


def find_fold(mass, amplitude, *, constants=PAPER, method='auto'):
    """The lowest fold (the lower edge of the hysteresis window), or None if there is none."""
    folds = find_folds(mass, amplitude, constants=constants, method=method)
    return folds[0] if folds else None


@dataclasses.dataclass
class BifurcationDiagram:
    """Flight branches of one (M, A) against Re_f, with the stationary state and the folds.

    Branch arrays are ordered by speed (along the curve); ``stable`` from the multiplier.
    """

    mass: float
    amplitude: float
    re_f_star: float               # Floquet sign change (stationary state loses stability)
    criticality: str               # 'subcritical', 'supercritical' or 'none'
    folds: tuple
    speed: np.ndarray              # v_x'(0) on the periodic orbit
    re_f: np.ndarray               # R(v)
    mean_speed: np.ndarray         # U'
    strouhal: np.ndarray
    re_u: np.ndarray
    multiplier: np.ndarray
    stable: np.ndarray
    stationary_re_f: np.ndarray    # Re_f grid for the stationary branch
    stationary_multiplier: np.ndarray

    @property
    def fold(self):
        """The lowest fold: below its Re_f no flight state exists."""
        return self.folds[0] if self.folds else None

    @property
    def hysteresis_window(self):
        """(fold Re_f, Re_f*) where flight and rest coexist (subcritical case), else None."""
        if self.criticality != 'subcritical' or self.fold is None:
            return None
        return (self.fold.re_f, self.re_f_star)

    def summary(self):
        window = self.hysteresis_window
        return {
            'mass': self.mass, 'amplitude': self.amplitude,
            're_f_star': self.re_f_star, 'criticality': self.criticality,
            'folds': [f.as_dict() for f in self.folds],
            'hysteresis_window': list(window) if window else None,
        }

    def write_csv(self, path):
        header = 'speed_at_stroke_start,re_f,mean_speed,strouhal,re_u,multiplier,stable'
        np.savetxt(path, np.column_stack([self.speed, self.re_f, self.mean_speed, self.strouhal,
                                          self.re_u, self.multiplier,
                                          self.stable.astype(int)]),
                   delimiter=',', header=header, comments='', fmt='%.12g')
        return path


def bifurcation_diagram(mass, amplitude, *, constants=PAPER, re_f_max=1.0e5, n_grid=97,
                        method='auto', max_dlog10=0.01, max_dlog_speed=0.03, max_passes=14,
                        re_f_stationary=(1.0, 1.0e5)):
    """The full diagram for one (M, A): both flight branches, folds, Re_f* and its type.

    R(v) is sampled on log-spaced speeds and refined (midpoints inserted) wherever consecutive
    points differ by more than ``max_dlog10`` in log10 Re_f or ``max_dlog_speed`` in ln v, up
    to ``re_f_max``.
    """
    hsm = HalfStrokeMap(mass, amplitude, constants=constants, method=method)
    a = hsm.amplitude
    speeds = a * np.geomspace(*SPEED_SEARCH, n_grid)
    r = branch_re_f(speeds, hsm)
    for _ in range(max_passes):
        with np.errstate(invalid='ignore', divide='ignore'):
            lr = np.log10(r)
            steps = np.abs(np.diff(lr))
        both = np.isfinite(lr[:-1]) & np.isfinite(lr[1:])
        coarse = both & ((np.where(both, steps, 0.0) > max_dlog10)
                         | (np.diff(np.log(speeds)) > max_dlog_speed)) & (
            np.minimum(r[:-1], r[1:]) < re_f_max)
        edge = (np.isfinite(lr[:-1]) != np.isfinite(lr[1:])) & (
            np.where(np.isfinite(r[:-1]), r[:-1], r[1:]) < re_f_max)
        gaps = np.nonzero(coarse | edge)[0]
        if gaps.size == 0:
            break
        new = np.sqrt(speeds[gaps] * speeds[gaps + 1])
        lo = np.fmin(r[gaps], r[gaps + 1])
        hi = np.fmax(r[gaps], r[gaps + 1])
        hi = np.where(np.isfinite(hi) & both[gaps], hi, RE_F_SEARCH[1])
        r_new = branch_re_f(new, hsm, guess=(0.5 * lo, 2.0 * hi))
        speeds = np.concatenate([speeds, new])
        r = np.concatenate([r, r_new])
        order = np.argsort(speeds)
        speeds, r = speeds[order], r[order]
    folds = tuple(sorted((_refine_fold(hsm, speeds[i - 1], speeds[i + 1], r[i - 1], r[i + 1],
                                       r[i])
                          for i in _local_minima(r)), key=lambda f: f.re_f))
    keep = np.isfinite(r) & (r <= re_f_max * 1.0001)
    speeds, r = speeds[keep], r[keep]
    if speeds.size:
        mean, mult = branch_properties(speeds, r, hsm)
    else:
        mean = mult = np.array([])
    re_f_star = float(floquet_critical_re_f(hsm.mass, a, constants=constants))
    criticality = 'none'
    # The branch leaving v = 0: look at it where R(v) - Re_f* is well resolved (v ~ 0.05 A).
    near = np.nonzero((speeds >= 0.05 * a) & (speeds <= 0.2 * a))[0]
    if math.isfinite(re_f_star) and re_f_star > 0 and near.size and speeds[0] < 0.01 * a:
        criticality = 'subcritical' if r[near[0]] < re_f_star else 'supercritical'
    st_r = np.geomspace(*re_f_stationary, 400)
    if math.isfinite(re_f_star) and re_f_stationary[0] < re_f_star < re_f_stationary[1]:
        st_r = np.unique(np.append(st_r, re_f_star))
    lam0 = np.exp(stationary_log_multiplier(hsm.mass, a, st_r, constants=constants))
    with np.errstate(divide='ignore'):
        strouhal = 2 * a / mean
    return BifurcationDiagram(hsm.mass, a, re_f_star, criticality, folds, speeds, r, mean,
                              strouhal, r * mean / a, mult, mult < 1.0, st_r, lam0)


def _fold_of_ratio(ratio, c, method):
    fold = find_fold(1.0, ratio, constants=c, method=method)
    return (math.nan, math.nan) if fold is None else (fold.re_f, fold.strouhal)


@dataclasses.dataclass
class FoldMap:
    """The lowest fold's Re_f (and St there) over (M, A); nan where there is no fold."""

    masses: np.ndarray
    amplitudes: np.ndarray
    re_f: np.ndarray        # (len(masses), len(amplitudes))
    strouhal: np.ndarray

    def write_csv(self, path):
        mm, aa = np.meshgrid(self.masses, self.amplitudes, indexing='ij')
        np.savetxt(path, np.column_stack([mm.ravel(), aa.ravel(), self.re_f.ravel(),
                                          self.strouhal.ravel()]),
                   delimiter=',', header='mass,amplitude,fold_re_f,fold_strouhal',
                   comments='', fmt='%.12g')
        return path


def fold_map(masses, amplitudes, *, constants=PAPER, workers=1, progress=False, method='auto'):
    """Fold Re_f over the grid masses x amplitudes, on ``workers`` processes (default 1: this
    process; None: every core), with a progress bar on stderr if ``progress``.

    By the exact similarity (module docstring) the fold depends on A/M only, so it is
    computed once per distinct A/M of the grid (as M = 1, A = A/M) and filled in.
    """
    masses = np.atleast_1d(np.asarray(masses, dtype=float))
    amplitudes = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    ratios = amplitudes[None, :] / masses[:, None]
    keys = np.round(np.log(ratios), 10)
    unique, inverse = np.unique(keys, return_inverse=True)
    tasks = [(float(math.exp(k)), constants, method) for k in unique]
    tasks = tasks[::-1]  # largest A/M (stiffest) first
    bar = Progress(len(tasks), 'fold map', enabled=progress)
    try:
        results = map_tasks(_fold_of_ratio, tasks, workers=workers, progress=bar)[::-1]
    finally:
        bar.close()
    re_f = np.array([res[0] for res in results])[inverse].reshape(ratios.shape)
    strouhal = np.array([res[1] for res in results])[inverse].reshape(ratios.shape)
    return FoldMap(masses, amplitudes, re_f, strouhal)
