"""Sobol indices (first order and total) of the model's outputs over ranges of the constants.

Extends the paper's local +-10 % scores (Fig. 5, :mod:`flapping_ros.studies.sensitivity`) to a
global
variance decomposition with SALib: Saltelli / Sobol' sampling (``SALib.sample.sobol``,
scrambled, seeded) of N (D + 2) points for D varied constants, and the Jansen / Saltelli
estimators of ``SALib.analyze.sobol`` (without second-order terms), with bootstrap 95 %
confidence intervals (seeded).

Outputs at one (M, A, Re_f): St* (terminal state from v_x'(0) = 0.01), tau'* (Floquet),
Re_f* (exact) and the lowest fold's Re_f. An output that is not finite for some samples
(e.g. St = inf where a sample has no flight state, or no fold) gets no indices, and the
result says for how many samples; narrow the ranges.
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.constants import CONSTANT_SPECS, PAPER, check_constant, load_yaml_mapping
from flapping_ros.studies.engine import chunked
from flapping_ros.util.errors import FlappingInputError

MODEL_OUTPUTS = ('st_star', 'tau_star', 're_f_star', 'fold_re_f')
#: Default half-width of the ranges, relative (+-5 %: +-10 % on all nine reaches
#: 2 C_L^{pi/4} <= C_D^{pi/2,HR}, where no flight state exists).
DEFAULT_RELATIVE_RANGE = 0.05
#: Model evaluations per task sent to a worker (fixed: results independent of worker count;
#: large enough for the vectorised model to run on long arrays).
CHUNK = 128


def default_ranges(c=PAPER, relative=DEFAULT_RELATIVE_RANGE, names=tuple(CONSTANT_SPECS)):
    """``{name: (p0 (1 - relative), p0 (1 + relative))}`` for the given constants."""
    return {n: (getattr(c, n) * (1 - relative), getattr(c, n) * (1 + relative)) for n in names}


def ranges_from_yaml(path):
    """Ranges ``name: [low, high]`` from YAML (top level or under ``ranges``)."""
    data = load_yaml_mapping(path)
    if set(data) == {'ranges'}:
        data = data['ranges']
    if not isinstance(data, dict) or not data:
        raise FlappingInputError(f'{path}: expected a mapping of constant names to [low, high]')
    ranges = {}
    for name, pair in data.items():
        if name not in CONSTANT_SPECS:
            raise FlappingInputError(
                f'{path}: unknown constant {name!r}; known: {", ".join(CONSTANT_SPECS)}')
        try:
            low, high = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise FlappingInputError(f'{path}: {name}: expected [low, high], got {pair!r}') \
                from None
        check_constant(name, low)
        check_constant(name, high)
        if not low < high:
            raise FlappingInputError(f'{path}: {name}: low {low:g} must be below high {high:g}')
        ranges[name] = (low, high)
    return ranges


@dataclasses.dataclass(frozen=True)
class ConstantsModel:
    """Picklable model for Sobol: rows of the varied constants -> outputs at one (M, A, Re_f).

    ``batched`` (default): St* and the fold for all rows at once, vectorised over the samples
    (:mod:`flapping_ros.studies.batched_terminal`, :mod:`flapping_ros.studies.batched_fold`);
    False: one row at a time through ``terminal_states_batch`` and ``find_fold`` (the
    baseline of ``benchmarks/bench_sobol.py``). Both agree to the solvers' tolerances (tests).
    """

    names: tuple
    base: object
    mass: float = 1.0
    amplitude: float = 1.0
    re_f: float = 1.0e5
    outputs: tuple = MODEL_OUTPUTS
    batched: bool = True

    def __call__(self, rows):
        from flapping_ros.model.stability import critical_re_f, tau_prime
        from flapping_ros.studies.constants_batch import ConstantsBatch

        batch = ConstantsBatch.from_rows(self.names, rows, self.base)
        out = {k: np.empty(len(batch)) for k in self.outputs}
        for i, c in enumerate(batch.samples):
            if 'tau_star' in out:
                out['tau_star'][i] = float(tau_prime(self.mass, self.amplitude, self.re_f,
                                                     constants=c))
            if 're_f_star' in out:
                out['re_f_star'][i] = float(critical_re_f(constants=c))
        if self.batched:
            self._batched(batch, out)
        else:
            self._one_by_one(batch, out)
        return out

    def _batched(self, batch, out):
        from flapping_ros.studies.batched_fold import lowest_folds
        from flapping_ros.studies.batched_terminal import terminal_strouhal

        if 'st_star' in out:
            out['st_star'][:] = terminal_strouhal(self.mass, self.amplitude, self.re_f, batch)
        if 'fold_re_f' in out:
            out['fold_re_f'][:] = lowest_folds(self.mass, self.amplitude, batch).re_f

    def _one_by_one(self, batch, out):
        from flapping_ros.model.return_map import terminal_states_batch
        from flapping_ros.studies.bifurcation import find_fold

        for i, c in enumerate(batch.samples):
            if 'st_star' in out:
                out['st_star'][i] = float(terminal_states_batch(self.mass, self.amplitude,
                                                                self.re_f, constants=c).strouhal)
            if 'fold_re_f' in out:
                fold = find_fold(self.mass, self.amplitude, constants=c)
                out['fold_re_f'][i] = math.nan if fold is None else fold.re_f


@dataclasses.dataclass
class SobolResult:
    names: tuple
    bounds: dict
    n: int
    seed: int
    evaluations: int
    indices: dict        # output -> {'S1', 'S1_conf', 'ST', 'ST_conf'} (lists over names)
    non_finite: dict     # output -> number of samples with a non-finite value
    outputs: tuple

    def notes(self):
        return [f'{q}: {k} of {self.evaluations} samples are not finite (no flight state or no '
                f'fold there); no Sobol indices for it; narrow the ranges'
                for q, k in self.non_finite.items() if k]

    def as_json(self):
        return {'names': list(self.names), 'bounds': {k: list(v) for k, v in self.bounds.items()},
                'n': self.n, 'seed': self.seed, 'evaluations': self.evaluations,
                'indices': self.indices, 'non_finite': self.non_finite, 'notes': self.notes()}

    def csv(self):
        lines = ['output,parameter,S1,S1_conf,ST,ST_conf']
        for q in self.outputs:
            idx = self.indices.get(q)
            if idx is None:
                continue
            for j, name in enumerate(self.names):
                lines.append(f'{q},{name},{idx["S1"][j]:.6g},{idx["S1_conf"][j]:.6g},'
                             f'{idx["ST"][j]:.6g},{idx["ST_conf"][j]:.6g}')
        return '\n'.join(lines) + '\n'


def sobol_indices(model, bounds, n=512, seed=0, engine=None, outputs=None, chunk=CHUNK):
    """First-order and total Sobol indices of ``model``'s outputs over the box ``bounds``.

    Parameters
    ----------
    model : callable
        ``model(rows) -> {output: array}`` for an ``(m, D)`` array of inputs (picklable for
        workers, e.g. :class:`ConstantsModel`).
    bounds : dict
        ``{name: (low, high)}``; the order gives the columns of ``rows``.
    n : int
        SALib base sample size N (a power of 2); N (D + 2) model evaluations.
    seed : int
        Seed (>= 0) of the scrambled Sobol' sequence; ``seed + 1`` seeds the confidence-interval
        bootstrap (SALib ignores a seed of 0).
    engine : Engine or None
        Where the model runs (default: in this process).
    outputs : sequence of str or None
        Outputs to analyse (default: every key the model returns).

    Returns
    -------
    SobolResult
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    n = int(n)
    if int(seed) < 0:
        raise FlappingInputError(f'the Sobol seed must be >= 0, got {seed}')
    if n < 2 or n & (n - 1):
        raise FlappingInputError(f'Sobol sample size N must be a power of 2 >= 2, got {n}')
    names = tuple(bounds)
    if not names:
        raise FlappingInputError('Sobol indices need at least one varied constant')
    problem = {'num_vars': len(names), 'names': list(names),
               'bounds': [list(map(float, bounds[k])) for k in names]}
    x = sobol_sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    tasks = [(rows,) for rows in chunked(x, chunk)]
    parts = [model(*t) for t in tasks] if engine is None else \
        engine.map(model, tasks, label='Sobol')
    keys = tuple(outputs) if outputs else tuple(parts[0])
    y = {k: np.concatenate([np.asarray(p[k], dtype=float) for p in parts]) for k in keys}
    indices, non_finite = {}, {}
    for k in keys:
        bad = int(np.sum(~np.isfinite(y[k])))
        non_finite[k] = bad
        if bad:
            continue
        # SALib seeds its bootstrap only for a truthy seed ("if seed:"): seed 0 (the default)
        # left the confidence intervals unseeded, different on every run. Shift by one.
        result = sobol_analyze.analyze(problem, y[k], calc_second_order=False, seed=seed + 1,
                                       print_to_console=False)
        indices[k] = {key: np.asarray(result[key], dtype=float).tolist()
                      for key in ('S1', 'S1_conf', 'ST', 'ST_conf')}
    return SobolResult(names, {k: tuple(map(float, bounds[k])) for k in names}, n, int(seed),
                       int(x.shape[0]), indices, non_finite, keys)
