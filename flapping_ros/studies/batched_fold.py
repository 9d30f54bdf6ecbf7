"""The lowest fold of the flight branches for many samples of the constants at once.

Same definition as :func:`flapping_ros.studies.bifurcation.find_fold` (see that module): each
speed v is a fixed point of the half-stroke map P for exactly one Re_f = R(v); a fold is an
interior local minimum of R(v) on ``n_grid`` log-spaced speeds in ``speed_search`` A, refined;
the lowest one is returned. What differs is how it is computed:

1. R(v) on the grid for every (speed, sample) pair in one bracketed root solve in ln Re_f
   (:func:`flapping_ros.model.bracketing.solve_bracketed`, all pairs vectorised; the
   constants are a :class:`~flapping_ros.studies.constants_batch.ConstantsBatch`).
2. Each local minimum is refined by Newton's method on the exact fold conditions in
   (u, x) = (ln v, ln Re_f): q = P(v; Re_f)/v - 1 = 0 (a fixed point) and dq/du = 0
   (P'(v) = 1, the multiplier of a saddle-node; with q = 0 the same as dR/dv = 0). The
   derivatives are central differences on one time grid (the map's stretch of the centre
   speed), so they carry no discretisation noise; the step is kept inside the grid cell
   either side of the minimum. Re_f at the fold is insensitive to an error in v there (R has
   a minimum), so it is as accurate as the map itself.

The map is the core's fixed-step RK4 (:func:`flapping_ros.model.return_map.half_stroke_map`)
with, for each sample, at least ``min_steps`` steps and the count
:func:`~flapping_ros.model.return_map.steps_needed` gives for the fastest speed at the lowest
Re_f searched. A sample whose Newton iteration does not converge inside its cell is solved by
:func:`~flapping_ros.studies.bifurcation.find_fold` instead (counted in the result).
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.bracketing import solve_bracketed
from flapping_ros.model.return_map import steps_needed, time_warp
from flapping_ros.studies.bifurcation import FOLD_SEARCH, RE_F_SEARCH, find_fold
from flapping_ros.studies.constants_batch import half_stroke_map_samples

#: Fewest RK4 steps per half stroke (the measured agreement with find_fold is in docs).
MIN_STEPS = 200
#: Newton iterations before a sample falls back to find_fold.
MAX_NEWTON = 30
#: Central-difference steps in ln v and ln Re_f.
_DU, _DX = 1.0e-4, 1.0e-6
#: Newton stops when both steps are below these (ln Re_f, ln v).
_TOL_X, _TOL_U = 1.0e-13, 1.0e-9


@dataclasses.dataclass(frozen=True)
class BatchFolds:
    """Lowest fold per sample (nan: no fold) and how many samples needed find_fold."""

    re_f: np.ndarray                   # (n,) Re_f of the lowest fold
    speed_at_stroke_start: np.ndarray  # (n,) v_x'(0) on the fold orbit [l f]
    fallbacks: int


def _q(u, x, mass, amplitude, c, steps, warp):
    """q = P(e^u; e^x) e^{-u} - 1 for broadcast arrays, on the time grid of ``warp``."""
    v = np.exp(u)
    p, _ = half_stroke_map_samples(v, mass, amplitude, np.exp(x), c, steps, warp=warp)
    return p / v - 1.0


def _grid_re_f(speeds, mass, amplitude, batch, steps, xtol):
    """R(v) for every (speed, sample): ``(n_grid, n)``; inf: no fixed point below the top Re_f.

    As :func:`~flapping_ros.studies.bifurcation.branch_re_f`: a root in ln Re_f inside
    :data:`~flapping_ros.studies.bifurcation.RE_F_SEARCH`; nan where P(v) > v already at its
    lower end.
    """
    n_grid, n = speeds.size, len(batch)
    v = np.repeat(speeds, n)
    cs = batch.take(np.tile(np.arange(n), n_grid))

    def g(x, idx, cs=cs, v=v):
        p, _ = half_stroke_map_samples(v[idx], mass, amplitude, np.exp(x), cs.take(idx), steps)
        return p - v[idx]

    every = np.arange(v.size)
    lo = np.full(v.size, math.log(RE_F_SEARCH[0]))
    hi = np.full(v.size, math.log(RE_F_SEARCH[1]))
    f_lo, f_hi = g(lo, every), g(hi, every)
    out = np.full(v.size, np.nan)
    out[f_hi < 0] = np.inf
    ok = np.nonzero((f_lo <= 0) & (f_hi >= 0))[0]
    if ok.size:
        out[ok] = np.exp(solve_bracketed(_partial_residual(g, ok), lo[ok], hi[ok], f_lo[ok],
                                         f_hi[ok], xtol=xtol))
    return out.reshape(n_grid, n)


def _partial_residual(g, rows):
    """``g`` restricted to the equations ``rows`` (renumbered 0 .. len(rows) - 1)."""
    return lambda x, idx: g(x, rows[idx])


def _local_minima(r):
    """(grid index, sample) of every interior local minimum of R with finite neighbours."""
    fin = np.isfinite(r)
    mid = (fin[:-2] & fin[1:-1] & fin[2:])
    with np.errstate(invalid='ignore'):
        mid &= (r[1:-1] <= r[:-2]) & (r[1:-1] < r[2:])
    i, k = np.nonzero(mid)
    return i + 1, k


def _newton(u, x, u_lo, u_hi, mass, amplitude, c, steps):
    """Newton on (q, dq/du) = 0 for arrays of starts; returns (u, x, converged)."""
    ok = np.zeros(u.size, dtype=bool)
    active = np.ones(u.size, dtype=bool)
    du_grid = np.array([-_DU, 0.0, _DU, -_DU, 0.0, _DU])[:, None]
    dx_grid = np.array([0.0, 0.0, 0.0, _DX, _DX, _DX])[:, None]
    for _ in range(MAX_NEWTON):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        uu, xx = u[idx], x[idx]
        warp = np.broadcast_to(time_warp(np.exp(uu), amplitude), (6, idx.size))
        q = _q(uu + du_grid, xx + dx_grid, mass, amplitude, c.take(idx), steps, warp)
        q0 = q[1]
        qu = (q[2] - q[0]) / (2 * _DU)
        quu = (q[2] - 2 * q[1] + q[0]) / _DU ** 2
        qx = (q[4] - q[1]) / _DX
        qux = ((q[5] - q[3]) - (q[2] - q[0])) / (2 * _DU * _DX)
        with np.errstate(divide='ignore', invalid='ignore'):
            det = qu * qux - qx * quu
            step_u = (qx * qu - q0 * qux) / det
            step_x = (quu * q0 - qu * qu) / det
        new_u, new_x = uu + step_u, xx + step_x
        bad = ~(np.isfinite(new_u) & np.isfinite(new_x)
                & (new_u >= u_lo[idx]) & (new_u <= u_hi[idx]))
        u[idx], x[idx] = np.where(bad, uu, new_u), np.where(bad, xx, new_x)
        done = ~bad & (np.abs(step_x) < _TOL_X) & (np.abs(step_u) < _TOL_U)
        ok[idx[done]] = True
        active[idx[done | bad]] = False
    return u, x, ok


def lowest_folds(mass, amplitude, batch, n_grid=25, speed_search=FOLD_SEARCH,
                 min_steps=MIN_STEPS, grid_xtol=1e-10):
    """The lowest fold's Re_f for every sample of the constants at one (M, A).

    Parameters
    ----------
    mass, amplitude : float
        M and A (dimensionless).
    batch : ConstantsBatch
        ``n`` samples of the constants.
    n_grid, speed_search
        The speed grid (as :func:`~flapping_ros.studies.bifurcation.find_folds`).
    min_steps : int
        Fewest RK4 steps per half stroke (even).
    grid_xtol : float
        Tolerance in ln Re_f of R on the grid (only used to find the minima and start Newton).

    Returns
    -------
    BatchFolds
    """
    n = len(batch)
    re_f, speed = np.full(n, np.nan), np.full(n, np.nan)
    fallbacks = 0
    speeds = amplitude * np.geomspace(*speed_search, n_grid)
    steps = np.array([steps_needed(speeds[-1], mass, amplitude, RE_F_SEARCH[0], constants=c,
                                   minimum=min_steps) for c in batch.samples])
    for steps_here in np.unique(steps):
        group = np.nonzero(steps == steps_here)[0]
        sub = batch.take(group)
        r = _grid_re_f(speeds, mass, amplitude, sub, int(steps_here), grid_xtol)
        i, k = _local_minima(r)
        if i.size == 0:
            continue
        lu, lr = np.log(speeds), np.log(r)
        # vertex of the parabola through the three grid points (ln R against ln v)
        y0, y1, y2 = lr[i - 1, k], lr[i, k], lr[i + 1, k]
        h = lu[1] - lu[0]
        curvature = y0 - 2 * y1 + y2
        with np.errstate(divide='ignore', invalid='ignore'):
            shift = np.where(curvature > 0, 0.5 * h * (y0 - y2) / curvature, 0.0)
        u0 = lu[i] + np.clip(shift, -h, h)
        x0 = y1 - 0.125 * (y2 - y0) ** 2 / np.where(curvature > 0, curvature, np.inf)
        u, x, ok = _newton(u0, x0, lu[i - 1], lu[i + 1], mass, amplitude, sub.take(k),
                           int(steps_here))
        for sample in np.unique(k):
            mine = k == sample
            target = group[sample]
            if not np.all(ok[mine]):
                fallbacks += 1
                fold = find_fold(mass, amplitude, constants=batch.samples[target])
                if fold is not None:
                    re_f[target], speed[target] = fold.re_f, fold.speed_at_stroke_start
                continue
            best = np.argmin(np.where(mine, x, np.inf))
            re_f[target], speed[target] = math.exp(x[best]), math.exp(u[best])
    return BatchFolds(re_f, speed, fallbacks)
