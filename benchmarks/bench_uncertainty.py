"""Monte Carlo uncertainty and Sobol indices on the Dask engine: wall time and speed-up.

1. ``uncertainty``: S samples (default 1000) of (C_L^I, C_D^{pi/2,HR}, C_L^{pi/4}) from a
   normal distribution x 24 log-spaced Re_f in [10, 1e5] at M = A = 1 (St, Re_U, tau', Re_f*),
   with 1 worker (in this process, the baseline) and with 2 local Dask workers; the speed-up
   is the ratio of the two in the same process, and the time per model evaluation is the
   1-worker wall time per (sample, Re_f). The fold is left out (``--fold`` adds it); its cost
   per evaluation is measured on a few samples.
2. Sobol indices with N = 512 (N (D + 2) runs for the nine constants +-5 %) at M = A = 1,
   Re_f = 1e5 (St*, tau'*, Re_f*; the fold is left out unless ``--fold``), on 2 workers.
   The results are checked to be identical to the 1-worker run where both are made.

    python benchmarks/bench_uncertainty.py [--samples 1000] [--sobol-n 512] [--fold]
"""
import argparse
import time

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.studies.engine import Engine
from flapping_ros.studies.global_sensitivity import ConstantsModel, default_ranges, sobol_indices
from flapping_ros.studies.uncertainty import ConstantsDistribution, propagate

DIST = ConstantsDistribution(
    ('c_l_i', 'c_d_pi2_hr', 'c_l_pi4'), PAPER, 'normal', mean=np.array([5.0, 1.8, 1.0]),
    covariance=np.diag([0.25, 0.0025, 0.0004]), source='benchmark')
RE_F = np.geomspace(10.0, 1.0e5, 24)


def timed(func):
    start = time.perf_counter()
    value = func()
    return value, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=1000)
    parser.add_argument('--sobol-n', type=int, default=512)
    parser.add_argument('--fold', action='store_true', help='include the fold')
    args = parser.parse_args()

    print(f'uncertainty: {args.samples} samples x {RE_F.size} Re_f, fold '
          f'{"on" if args.fold else "off"}', flush=True)
    walls, results = {}, {}
    for workers in (1, 2):
        with Engine(workers=workers) as engine:
            results[workers], walls[workers] = timed(lambda: propagate(
                DIST, 1.0, 1.0, RE_F, args.samples, seed=0, fold=args.fold, engine=engine))
        print(f'  {workers} worker(s): {walls[workers]:8.1f} s', flush=True)
    same = all(np.array_equal(getattr(results[1], k), getattr(results[2], k), equal_nan=True)
               for k in ('strouhal', 're_u', 'tau_prime', 're_f_star', 'fold_re_f'))
    per_eval = walls[1] / (args.samples * RE_F.size)
    print(f'  speed-up 2 vs 1 workers: {walls[1] / walls[2]:.2f}x; identical numbers: {same}')
    print(f'  time per model evaluation (1 worker): {1e3 * walls[1] / args.samples:.1f} ms per '
          f'sample, {1e3 * per_eval:.2f} ms per (sample, Re_f)')
    if not args.fold:
        few = 5
        _, fold_wall = timed(lambda: propagate(DIST, 1.0, 1.0, RE_F[:1], few, seed=0, fold=True,
                                               flight=False))
        print(f'  fold alone: {fold_wall / few:.2f} s per sample (measured on {few} samples)')

    ranges = default_ranges(PAPER)
    outputs = ('st_star', 'tau_star', 're_f_star') + (('fold_re_f',) if args.fold else ())
    model = ConstantsModel(tuple(ranges), PAPER, 1.0, 1.0, 1.0e5, outputs)
    runs = args.sobol_n * (len(ranges) + 2)
    print(f'Sobol: N = {args.sobol_n}, D = {len(ranges)} ({runs} runs), outputs '
          f'{", ".join(outputs)}, M = A = 1, Re_f = 1e5', flush=True)
    with Engine(workers=2) as engine:
        sob, wall = timed(lambda: sobol_indices(model, ranges, args.sobol_n, seed=0,
                                                engine=engine))
    print(f'  2 workers: {wall:8.1f} s ({1e3 * wall / runs:.1f} ms per run)')
    for q, idx in sob.indices.items():
        top = sorted(zip(idx['ST'], ranges), reverse=True)[:3]
        print(f'  {q}: largest ST ' + ', '.join(f'{n} {v:.3f}' for v, n in top))
    for note in sob.notes():
        print('  ' + note)


if __name__ == '__main__':
    main()
