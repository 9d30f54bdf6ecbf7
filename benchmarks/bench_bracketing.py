"""Vectorised root bracketing: our Illinois regula falsi against scipy's elementwise find_root.

Both solve the project's two real batches of bracketed scalar equations, in the same process,
on the same brackets and the same function (so only the root finder differs):

1. Re_f* per (M, A): ln lambda_0(M, A, e^x) = 0 in x = ln Re_f (stability.floquet_critical_re_f),
   on an n x n grid of (M, A); accuracy against the exact closed form critical_re_f().
2. Re_f of a flight branch per speed: P(v; e^x) = v (bifurcation.branch_re_f) for speeds on
   one branch of (M, A) = (1, 1), the half-stroke map by vectorised RK4 with one fixed step
   count; accuracy against a scalar brentq (xtol 1e-15, rtol 1e-15) on the same map.

``find_root`` is scipy.optimize.elementwise.find_root (Chandrupatla), with tolerances as
close as it allows to ours (bracket width <= 1e-14 (1e-13) x max(1, |x|) in ln Re_f).

    python benchmarks/bench_bracketing.py [--grid 32] [--speeds 48] [--repeat 3]
"""
import argparse
import math
import time

import numpy as np
from scipy.optimize import brentq
from scipy.optimize.elementwise import find_root

from flapping_ros.model.bracketing import solve_bracketed
from flapping_ros.model.return_map import half_stroke_map
from flapping_ros.model.stability import (
    CRITICAL_SEARCH,
    critical_re_f,
    stationary_log_multiplier,
)
from flapping_ros.studies.bifurcation import HalfStrokeMap


def timed(func, repeat):
    """(best wall time [s], last result) over ``repeat`` calls."""
    best, result = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - start)
    return best, result


def critical_case(n, repeat):
    mass, amplitude = (g.ravel() for g in np.meshgrid(np.geomspace(0.1, 10, n),
                                                      np.geomspace(0.1, 10, n)))
    lo = np.full(mass.size, math.log(CRITICAL_SEARCH[0]))
    hi = np.full(mass.size, math.log(CRITICAL_SEARCH[1]))
    calls = {'ours': 0, 'scipy': 0}

    def ours():
        def f(x, idx):
            calls['ours'] += x.size
            return stationary_log_multiplier(mass[idx], amplitude[idx], np.exp(x))
        return solve_bracketed(f, lo, hi, xtol=1e-14)

    def scipy_root():
        def f(x, m, a):
            calls['scipy'] += x.size
            return stationary_log_multiplier(m, a, np.exp(x))
        res = find_root(f, (lo, hi), args=(mass, amplitude),
                        tolerances={'xatol': 1e-14, 'xrtol': 1e-14})
        assert np.all(res.success), 'find_root did not converge everywhere'
        return res.x

    t_ours, r_ours = timed(ours, repeat)
    evals_ours, calls['ours'] = calls['ours'] / repeat, 0
    t_scipy, r_scipy = timed(scipy_root, repeat)
    evals_scipy = calls['scipy'] / repeat
    exact = critical_re_f()
    err_ours = np.max(np.abs(np.exp(r_ours) / exact - 1))
    err_scipy = np.max(np.abs(np.exp(r_scipy) / exact - 1))
    return (f'Re_f* per (M, A), {mass.size} equations', t_ours, t_scipy,
            evals_ours / mass.size, evals_scipy / mass.size,
            f'{err_ours:.1e}', f'{err_scipy:.1e}')


def branch_case(n_speeds, repeat, n_reference=6):
    speeds = np.geomspace(0.5, 8.0, n_speeds)
    lo = np.full(n_speeds, math.log(20.0))
    hi = np.full(n_speeds, math.log(1.0e6))
    counts = {'ours': 0, 'scipy': 0}
    # One RK4 step count for every call (the one HalfStrokeMap picks for the whole batch), so
    # that P is the same function of (v, Re_f) whatever subset a root finder evaluates.
    n_steps = HalfStrokeMap(1.0, 1.0, method='rk4').rk4_steps(speeds.max(), 20.0)

    def g(x, v):
        return half_stroke_map(v, 1.0, 1.0, np.exp(x), n_steps=n_steps)[0] - v

    f_lo, f_hi = g(lo, speeds), g(hi, speeds)
    keep = (f_lo < 0) & (f_hi > 0)   # speeds with a branch Re_f in the bracket
    speeds, lo, hi, f_lo, f_hi = speeds[keep], lo[keep], hi[keep], f_lo[keep], f_hi[keep]

    def ours():
        def f(x, idx):
            counts['ours'] += x.size
            return g(x, speeds[idx])
        return solve_bracketed(f, lo, hi, f_lo, f_hi, xtol=1e-13)

    def scipy_root():
        def f(x, v):
            counts['scipy'] += x.size
            return g(x, v)
        res = find_root(f, (lo, hi), args=(speeds,),
                        tolerances={'xatol': 1e-13, 'xrtol': 1e-13})
        assert np.all(res.success), 'find_root did not converge everywhere'
        return res.x

    t_ours, r_ours = timed(ours, repeat)
    evals_ours = counts['ours'] / repeat
    t_scipy, r_scipy = timed(scipy_root, repeat)
    evals_scipy = counts['scipy'] / repeat
    pick = np.linspace(0, speeds.size - 1, n_reference).astype(int)
    reference = np.array([brentq(lambda x, v=v: float(g(np.array([x]), np.array([v]))[0]),
                                 lo[i], hi[i], xtol=1e-15, rtol=1e-15)
                          for i, v in zip(pick, speeds[pick])])
    err_ours = np.max(np.abs(np.exp(r_ours[pick] - reference) - 1))
    err_scipy = np.max(np.abs(np.exp(r_scipy[pick] - reference) - 1))
    return (f'branch Re_f per speed, {speeds.size} equations', t_ours, t_scipy,
            evals_ours / speeds.size, evals_scipy / speeds.size,
            f'{err_ours:.1e}', f'{err_scipy:.1e}')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--grid', type=int, default=32, help='(M, A) points per axis')
    parser.add_argument('--speeds', type=int, default=48, help='speeds on the branch')
    parser.add_argument('--repeat', type=int, default=3, help='best of this many runs')
    args = parser.parse_args(argv)
    rows = [critical_case(args.grid, args.repeat), branch_case(args.speeds, args.repeat)]
    print(f"{'case':<42} {'ours s':>8} {'scipy s':>8} {'scipy/ours':>10} "
          f"{'evals/eq ours':>13} {'scipy':>6} {'rel err ours':>12} {'scipy':>8}")
    for name, t_ours, t_scipy, e_ours, e_scipy, err_ours, err_scipy in rows:
        print(f'{name:<42} {t_ours:8.3f} {t_scipy:8.3f} {t_scipy / t_ours:10.2f} '
              f'{e_ours:13.1f} {e_scipy:6.1f} {err_ours:>12} {err_scipy:>8}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
