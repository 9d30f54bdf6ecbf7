"""Vectorised root bracketing (Illinois regula falsi) for many independent scalar equations.

Used by the analyses that solve one equation per case where each evaluation is a half-stroke
map (the Re_f of a flight branch per speed, the speed of a branch per Re_f). Plain numpy, no
model knowledge. Kept over ``scipy.optimize.elementwise.find_root`` for those because
benchmarks/bench_bracketing.py measured 8.9 vs 11.6 map evaluations per branch Re_f, equal time,
error 1.1e-14 vs 2.6e-14; for Re_f* per (M, A) find_root won and stability.py uses it.
"""
import numpy as np


def solve_bracketed(func, lo, hi, f_lo=None, f_hi=None, xtol=1e-12, ftol=0.0, max_iter=200):
    """Roots of ``func(x, index) = 0`` with one root bracketed in each ``[lo[i], hi[i]]``.

    ``func(x, index)`` evaluates the equations ``index`` (integer array) at ``x`` (same shape)
    and returns their values; only unfinished equations are evaluated. ``f_lo``/``f_hi`` may be
    given if already known. The signs at the two ends must differ (zero counts as a root).
    Stops per equation when the bracket is narrower than ``xtol * max(1, |x|)`` or
    ``|f| <= ftol``. Returns the roots (float array); equations without a sign change give nan.
    """
    lo = np.array(lo, dtype=float, copy=True).ravel()
    hi = np.array(hi, dtype=float, copy=True).ravel()
    index = np.arange(lo.size)
    f_lo = func(lo, index) if f_lo is None else np.array(f_lo, dtype=float, copy=True).ravel()
    f_hi = func(hi, index) if f_hi is None else np.array(f_hi, dtype=float, copy=True).ravel()
    root = np.full(lo.size, np.nan)
    exact_lo, exact_hi = f_lo == 0.0, f_hi == 0.0
    root[exact_lo] = lo[exact_lo]
    root[exact_hi & ~exact_lo] = hi[exact_hi & ~exact_lo]
    active = (np.sign(f_lo) * np.sign(f_hi) < 0) & np.isfinite(f_lo) & np.isfinite(f_hi)
    side = np.zeros(lo.size, dtype=int)  # which end was kept last (+1 lo moved, -1 hi moved)
    for _ in range(max_iter):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        a, b, fa, fb = lo[idx], hi[idx], f_lo[idx], f_hi[idx]
        mid = b - fb * (b - a) / (fb - fa)
        outside = ~((mid > np.minimum(a, b)) & (mid < np.maximum(a, b)))
        mid = np.where(outside, 0.5 * (a + b), mid)
        fm = np.asarray(func(mid, idx), dtype=float)
        same_lo = np.sign(fm) == np.sign(fa)
        # Illinois: halve the value at the end that stays put twice in a row.
        fb = np.where(same_lo & (side[idx] == 1), 0.5 * fb, fb)
        fa = np.where(~same_lo & (side[idx] == -1), 0.5 * fa, fa)
        a = np.where(same_lo, mid, a)
        fa = np.where(same_lo, fm, fa)
        b = np.where(same_lo, b, mid)
        fb = np.where(same_lo, fb, fm)
        lo[idx], hi[idx], f_lo[idx], f_hi[idx] = a, b, fa, fb
        side[idx] = np.where(same_lo, 1, -1)
        done = ((np.abs(b - a) <= xtol * np.maximum(1.0, np.abs(mid))) | (np.abs(fm) <= ftol)
                | (fm == 0.0))
        best = np.where(np.abs(fa) <= np.abs(fb), a, b)
        root[idx] = np.where(fm == 0.0, mid, best)
        active[idx[done]] = False
    return root
