"""Sobol indices with N = 512 at one (M, A, Re_f): wall time, and the vectorised model's gain.

1. Baseline, in this process, on the first ``--subset`` rows of the Sobol sample: the model
   one row at a time (``ConstantsModel(batched=False)``: ``terminal_states_batch`` and
   ``bifurcation.find_fold`` per sample) against the vectorised model
   (``batched=True``: all rows at once), per output; the ratio of the two wall times and the
   largest relative difference of their values.
2. The full study, ``sobol_indices`` with N (D + 2) runs for the nine constants +-5 % around
   the paper's (St*, tau'*, Re_f*, the fold) at M = A = 1, Re_f = 1e5, in this process
   (1 worker) and on a local Dask cluster with 2 workers; whether both give identical indices.

    python benchmarks/bench_sobol.py [--n 512] [--subset 16] [--workers 1,2] [--no-fold]
"""
import argparse
import time

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.studies.engine import Engine
from flapping_ros.studies.global_sensitivity import (
    MODEL_OUTPUTS,
    ConstantsModel,
    default_ranges,
    sobol_indices,
)


def timed(func):
    """(value, wall time [s]); the CPU time of this process is kept in ``timed.cpu`` [s]."""
    start, cpu = time.perf_counter(), time.process_time()
    value = func()
    timed.cpu = time.process_time() - cpu
    return value, time.perf_counter() - start


def sample_rows(ranges, n, seed=0):
    from SALib.sample import sobol as sobol_sample

    problem = {'num_vars': len(ranges), 'names': list(ranges),
               'bounds': [list(ranges[k]) for k in ranges]}
    return sobol_sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--n', type=int, default=512)
    parser.add_argument('--subset', type=int, default=16)
    parser.add_argument('--workers', default='1,2')
    parser.add_argument('--no-fold', action='store_true')
    args = parser.parse_args()
    ranges = default_ranges(PAPER)
    names = tuple(ranges)
    outputs = tuple(q for q in MODEL_OUTPUTS if not (args.no_fold and q == 'fold_re_f'))
    rows = sample_rows(ranges, args.n)[:args.subset]

    print(f'baseline on {len(rows)} rows of the Sobol sample (M = A = 1, Re_f = 1e5), in '
          'this process', flush=True)
    for q in outputs:
        slow, t_slow = timed(lambda: ConstantsModel(names, PAPER, outputs=(q,),
                                                    batched=False)(rows)[q])
        cpu_slow = timed.cpu
        fast, t_fast = timed(lambda: ConstantsModel(names, PAPER, outputs=(q,))(rows)[q])
        cpu_fast = timed.cpu
        with np.errstate(invalid='ignore'):
            diff = np.nanmax(np.abs(fast / slow - 1.0)) if np.any(np.isfinite(slow)) else 0.0
        print(f'  {q:<10} one by one {t_slow:8.2f} s ({1e3 * t_slow / len(rows):8.1f} ms/row)'
              f'  vectorised {t_fast:7.2f} s ({1e3 * t_fast / len(rows):7.1f} ms/row)'
              f'  ratio {t_slow / t_fast:6.1f}x (CPU {cpu_slow / max(cpu_fast, 1e-9):6.1f}x)'
              f'  max |rel diff| {diff:.2e}', flush=True)

    runs = args.n * (len(ranges) + 2)
    print(f'Sobol N = {args.n}, D = {len(ranges)} ({runs} runs), outputs {", ".join(outputs)}',
          flush=True)
    results = {}
    for workers in (int(w) for w in args.workers.split(',')):
        model = ConstantsModel(names, PAPER, 1.0, 1.0, 1.0e5, outputs)
        with Engine(workers=workers) as engine:
            results[workers], wall = timed(lambda: sobol_indices(model, ranges, args.n, seed=0,
                                                                 engine=engine))
        cpu = f', CPU of this process {timed.cpu:.1f} s' if workers == 1 else ''
        print(f'  {workers} worker(s): {wall:8.1f} s ({1e3 * wall / runs:.1f} ms per run{cpu})',
              flush=True)
    first = next(iter(results.values()))
    same = all(r.non_finite == first.non_finite and r.indices.keys() == first.indices.keys()
               and all(np.array_equal(r.indices[q][k], first.indices[q][k], equal_nan=True)
                       for q in first.indices for k in first.indices[q])
               for r in results.values())
    print(f'  identical indices for every worker count: {same}')
    for q, idx in first.indices.items():
        top = sorted(zip(idx['ST'], names), reverse=True)[:3]
        print(f'  {q}: largest ST ' + ', '.join(f'{n} {v:.3f}' for v, n in top))
    for note in first.notes():
        print('  ' + note)


if __name__ == '__main__':
    main()
