"""Fig. 4 parameter maps: the return-map / Floquet way against brute-force integration.

Fast (what ``flapping-ros paper`` does): St maps from the batched half-stroke return map
(``return_map.terminal_states_batch``) on every core, tau' from the exact Floquet multiplier,
Re_f*(M, A) from its sign change. Baseline, in the same process, on a random sample of the same
map points: ``integrate.run_until_settled`` (solve_ivp LSODA, rtol 1e-10, stroke after stroke
until the stroke average has converged to 1e-8) for St, a line fitted to ln v_x' of a
``reference_run`` for tau' (the paper's method), and a root search over such runs for Re_f*.
The brute-force time is extrapolated to the whole map on the same number of cores.

    python benchmarks/bench_parameter_maps.py [--grid 64] [--sample 16] [--workers 2]
"""
import argparse
import math
import sys
import time

import numpy as np
from scipy.optimize import brentq

from flapping_ros.model.integrate import reference_run, run_until_settled
from flapping_ros.studies.parameter_maps import compute_parameter_maps
from flapping_ros.util.progress import default_workers


def fitted_growth_rate(mass, amplitude, re_f, v0, t_end):
    """Slope of ln v_x' (half-stroke samples) of a reference run: 1/tau'."""
    t_end = 0.5 * math.ceil(2.0 * t_end)
    t = np.arange(0.0, t_end + 0.25, 0.5)
    run = reference_run(mass, amplitude, re_f, t_end, v0=v0, t_eval=t, rtol=1e-11,
                        atol=1e-6 * v0)
    speed = np.abs(run.y[1])
    keep = np.abs(np.log(speed / speed[0])) <= math.log(3.0)   # early times (linear regime)
    keep[:4] = True
    last = int(np.argmin(keep)) if not keep.all() else keep.size
    return np.polyfit(run.t[:max(last, 4)], np.log(speed[:max(last, 4)]), 1)[0]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--grid', type=int, default=64, help='points per axis per panel')
    parser.add_argument('--sample', type=int, default=16, help='map points done by brute force')
    parser.add_argument('--critical-sample', type=int, default=4,
                        help='(M, A) points whose Re_f* is found by brute force')
    parser.add_argument('--workers', type=int, default=None, help='processes (default: all)')
    parser.add_argument('--seed', type=int, default=5)
    args = parser.parse_args(argv)
    workers = args.workers or default_workers()
    n = args.grid

    start = time.perf_counter()
    maps = compute_parameter_maps(amplitudes=np.geomspace(0.1, 10, n),
                                  re_f=np.geomspace(10, 1e5, n),
                                  map_masses=np.geomspace(0.1, 10, n),
                                  map_amplitudes=np.geomspace(0.1, 10, n), workers=workers,
                                  progress=True)
    t_fast = time.perf_counter() - start
    cells = maps.strouhal.size
    print(f'fast: Fig. 4 maps, {maps.masses.size} x {n} x {n} = {cells} St/tau\' points and '
          f'{n} x {n} (M, A) points, {t_fast:.1f} s wall on {workers} cores '
          f'(St maps {maps.seconds:.1f} s)')

    rng = np.random.default_rng(args.seed)
    picks = [(i % maps.masses.size, int(rng.integers(n)), int(rng.integers(n)))
             for i in range(args.sample)]
    rows, t_brute = [], 0.0
    for count, (i, j, k) in enumerate(picks, 1):
        m, a, r = maps.masses[i], maps.amplitudes[j], maps.re_f[k]
        t0 = time.perf_counter()
        run = run_until_settled(m, a, r, max_strokes=20000)
        window = min(12.0, 3 * abs(maps.tau_prime[i, j, k]))
        slope_paper = fitted_growth_rate(m, a, r, 0.01, window)
        t_brute += time.perf_counter() - t0
        slope_small = fitted_growth_rate(m, a, r, 1e-5 * a, window)
        rows.append((m, a, r, maps.strouhal[i, j, k], run, 1 / slope_paper, 1 / slope_small,
                     maps.tau_prime[i, j, k]))
        print(f'\rbrute force {count}/{len(picks)} (M={m:g}, A={a:.3g}, Re_f={r:.4g}: '
              f'{run.strokes} strokes), {t_brute:.0f} s so far', end='', file=sys.stderr,
              flush=True)
    print(file=sys.stderr)

    print(f"\n{'M':>5} {'A':>7} {'Re_f':>9} {'St map':>11} {'St brute':>11} {'rel diff':>9} "
          f"{'strokes':>7} {'tau map':>10} {'tau fit .01':>11} {'tau fit 1e-5':>12}")
    worst_st, mismatches, unsettled, worst_tau_paper, worst_tau_small = 0.0, 0, 0, 0.0, 0.0
    for m, a, r, st_map, run, tau_paper, tau_small, tau_map in rows:
        if not run.settled:
            unsettled += 1
        if np.isinf(st_map) != np.isinf(run.strouhal):
            mismatches += 1
            diff = math.nan
        elif np.isfinite(st_map):
            diff = abs(st_map / run.strouhal - 1)
            if run.settled:
                worst_st = max(worst_st, diff)
        else:
            diff = 0.0
        worst_tau_paper = max(worst_tau_paper, abs(tau_paper / tau_map - 1))
        worst_tau_small = max(worst_tau_small, abs(tau_small / tau_map - 1))
        print(f'{m:5g} {a:7.3g} {r:9.4g} {st_map:11.7f} {run.strouhal:11.7f} {diff:9.1e} '
              f'{run.strokes:7d}{"" if run.settled else "!"} {tau_map:10.4f} {tau_paper:11.4f} '
              f'{tau_small:12.4f}')

    crit = []
    for i in range(args.critical_sample):
        m = float(maps.map_masses[rng.integers(n)])
        a = float(maps.map_amplitudes[rng.integers(n)])
        t_end = min(40.0, 6.0 * m / a)
        t0 = time.perf_counter()
        root = math.exp(brentq(lambda x: fitted_growth_rate(m, a, math.exp(x), 1e-5 * a, t_end),
                               math.log(15.0), math.log(60.0), xtol=1e-6))
        t_crit = time.perf_counter() - t0
        mi = int(np.argmin(np.abs(maps.map_masses - m)))
        ai = int(np.argmin(np.abs(maps.map_amplitudes - a)))
        crit.append((m, a, maps.re_f_star[mi, ai], root, t_crit))

    per_point_brute = t_brute / len(rows)
    extrapolated = per_point_brute * cells / workers
    print(f'\nbrute force: {per_point_brute:.2f} s per map point (St + tau\'), '
          f'{unsettled} of {len(rows)} not settled within 20000 strokes (marked !)')
    print(f'extrapolated to the {cells}-point St/tau\' maps on {workers} cores: '
          f'{extrapolated:.0f} s = {extrapolated / 3600:.1f} h; fast: {t_fast:.1f} s '
          f'-> speed ratio {extrapolated / t_fast:.0f}x')
    print(f'largest relative St difference (settled points): {worst_st:.2e}; '
          f'stationary/flight disagreements: {mismatches}')
    print(f"largest relative tau' difference, exact Floquet vs line fit from v_x'(0) = 0.01 "
          f"(the paper's way): {worst_tau_paper:.2e}; vs fit from v_x'(0) = 1e-5 A: "
          f'{worst_tau_small:.2e}')
    for m, a, star_map, star_brute, t_crit in crit:
        print(f'Re_f*(M={m:.3g}, A={a:.3g}): map {star_map:.6f}, brute force {star_brute:.6f} '
              f'({t_crit:.1f} s)')
    print(f"largest Re_f* difference: {max(abs(c[2] - c[3]) for c in crit):.2e}" if crit else '')
    print(f'Fig. 4 at {n} x {n}: {t_fast:.1f} s ' +
          ('(under a minute)' if t_fast < 60 else '(OVER a minute)'))


if __name__ == '__main__':
    main()
