"""Terminal-state solver (half-stroke return map) against brute-force time integration.

Grid: M in {0.1, 1, 10} x A in {0.1, 1, 10} x Re_f in {30, 1e3, 1e5} (27 cases), all from the
paper's v_x'(0) = 0.01. Baseline, in the same process: what a user would otherwise do,
``solve_ivp`` (LSODA, rtol 1e-10 as in the paper) stroke after stroke until the stroke-averaged
speed has converged to 1e-8 (integrate.run_until_settled, geometric extrapolation). Accuracy of
both is measured against a third, independent value: the fixed point of the half-stroke map
evaluated by ``solve_ivp`` (DOP853, rtol 1e-12) and solved with brentq.

    python benchmarks/bench_terminal_state.py [--quick]
"""
import argparse
import itertools
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from flapping_ros.model.dynamics import equations_of_motion
from flapping_ros.model.integrate import run_until_settled
from flapping_ros.model.return_map import terminal_states_batch


def ivp_fixed_point_strouhal(mass, amplitude, re_f, near):
    """St from the fixed point of P by solve_ivp, rtol 1e-12 (bracket near ``near``)."""
    def half(v):
        sol = solve_ivp(equations_of_motion, (0.0, 0.5), [0.0, v], method='DOP853', rtol=1e-12,
                        atol=1e-14, args=(mass, amplitude, re_f))
        return sol.y[1, -1], 2 * sol.y[0, -1]

    v = brentq(lambda s: half(s)[0] - s, near * 0.98, near * 1.02, xtol=1e-14, rtol=1e-13)
    return 2 * amplitude / half(v)[1]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='only M, A in {0.1, 1} and Re_f in {1e3, 1e5} (fast check)')
    args = parser.parse_args(argv)
    masses, amplitudes, res = [0.1, 1.0, 10.0], [0.1, 1.0, 10.0], [30.0, 1e3, 1e5]
    if args.quick:
        masses, amplitudes, res = [0.1, 1.0], [1.0, 10.0], [1e3, 1e5]
    cases = list(itertools.product(masses, amplitudes, res))
    m, a, r = (np.array(x) for x in zip(*cases))

    start = time.perf_counter()
    fast = terminal_states_batch(m, a, r)
    t_fast = time.perf_counter() - start

    brute, t_brute = [], 0.0
    for i, case in enumerate(cases, 1):
        start = time.perf_counter()
        run = run_until_settled(*case, max_strokes=50000)
        t_brute += time.perf_counter() - start
        brute.append(run)
        print(f'\rbrute force {i}/{len(cases)}: M={case[0]:g} A={case[1]:g} Re_f={case[2]:g} '
              f'{run.strokes} strokes, {t_brute:.0f} s so far', end='', file=sys.stderr, flush=True)
    print(file=sys.stderr)

    print(f"{'M':>5} {'A':>5} {'Re_f':>7} {'St fast':>12} {'St brute':>12} {'St ivp-map':>12} "
          f"{'err fast':>9} {'err brute':>9} strokes")
    worst_diff = worst_fast = worst_brute = 0.0
    for i, (case, run) in enumerate(zip(cases, brute)):
        st_fast = float(fast.strouhal[i])
        if np.isfinite(st_fast) and np.isfinite(run.strouhal):
            ref = ivp_fixed_point_strouhal(*case, near=float(fast.mean_speed[i]) and
                                           _start_speed(case, fast, i))
            e_fast, e_brute = abs(st_fast / ref - 1), abs(run.strouhal / ref - 1)
            worst_fast, worst_brute = max(worst_fast, e_fast), max(worst_brute, e_brute)
            worst_diff = max(worst_diff, abs(st_fast / run.strouhal - 1))
        else:
            ref = e_fast = e_brute = float('nan')
            assert np.isinf(st_fast) == np.isinf(run.strouhal), case
        print(f'{case[0]:5g} {case[1]:5g} {case[2]:7g} {st_fast:12.8f} {run.strouhal:12.8f} '
              f'{ref:12.8f} {e_fast:9.1e} {e_brute:9.1e} {run.strokes}')
    print(f'\ncases: {len(cases)}; brute force {t_brute:.2f} s, return map {t_fast:.3f} s: '
          f'{t_brute / t_fast:.0f}x faster')
    print(f'largest relative St difference fast vs brute force: {worst_diff:.2e}')
    print(f'largest relative St error vs the solve_ivp fixed point: fast {worst_fast:.2e}, '
          f'brute force {worst_brute:.2e}')


def _start_speed(case, fast, i):
    """v_x'(0) on the fast solver's periodic orbit (to bracket the reference fixed point)."""
    from flapping_ros.model.return_map import flight_branches

    stable = [b for b in flight_branches(*case) if b.stable]
    return stable[-1].speed_at_stroke_start


if __name__ == '__main__':
    main()
