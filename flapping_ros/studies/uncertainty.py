"""Monte Carlo propagation of the constants' uncertainty to every prediction (issue 10).

A :class:`ConstantsDistribution` (a fit's covariance, or ranges / normal distributions from a
YAML file) is sampled with ``numpy.random.default_rng(seed)`` in the calling process. Each
sample is run through the model's fast solvers (read-only use):

* St(Re_f) and Re_U(Re_f) of the terminal state from v_x'(0) = 0.01
  (:func:`flapping_ros.model.return_map.terminal_states_batch`) on a grid of Re_f;
* tau'(Re_f) of the stationary state (:func:`flapping_ros.model.stability.tau_prime`, Floquet);
* Re_f* (:func:`flapping_ros.model.stability.critical_re_f`, exact);
* the lowest fold Re_f (as :func:`flapping_ros.studies.bifurcation.find_fold`, computed for a
  whole chunk of samples at once by :func:`flapping_ros.studies.batched_fold.lowest_folds`;
  nan if there is none).

Bands are the 2.5, 16, 50, 84 and 97.5 % sample quantiles (median, 68 % and 95 % central
intervals), taken as order statistics (numpy ``method='inverted_cdf'``) so that St = inf of
a stationary sample is ranked, never interpolated. Samples go out in fixed chunks of
:data:`CHUNK` and come back in order: the numbers do not depend on the worker count.
"""
import dataclasses
import json
import math

import numpy as np

from flapping_ros.model.constants import (
    CONSTANT_SPECS,
    AeroConstants,
    check_constant,
    load_yaml_mapping,
)
from flapping_ros.studies.engine import chunked
from flapping_ros.util.errors import FlappingInputError, require_finite

QUANTILES = (0.025, 0.16, 0.5, 0.84, 0.975)
QUANTILE_NAMES = ('q02_5', 'q16', 'q50', 'q84', 'q97_5')
OUTPUTS = ('strouhal', 're_u', 'tau_prime', 're_f_star', 'fold_re_f')
#: Samples per task sent to a worker (fixed, so results do not depend on the worker count).
CHUNK = 8
#: Redraw rounds for samples outside the constants' valid ranges before giving up.
MAX_REDRAWS = 50


@dataclasses.dataclass(frozen=True)
class ConstantsDistribution:
    """A distribution over some constants; the others stay at ``base``.

    ``kind`` 'normal': multivariate normal with ``mean`` and ``covariance`` over ``names``.
    ``kind`` 'independent': ``specs[name]`` is ('normal', mean, std) or ('uniform', lo, hi).
    """

    names: tuple
    base: AeroConstants
    kind: str
    mean: 'np.ndarray | None' = None
    covariance: 'np.ndarray | None' = None
    specs: 'dict | None' = None
    source: str = ''

    def _draw(self, n, rng):
        if self.kind == 'normal':
            return rng.multivariate_normal(self.mean, self.covariance, size=n,
                                           method='eigh')
        columns = []
        for name in self.names:
            kind, a, b = self.specs[name]
            columns.append(rng.normal(a, b, n) if kind == 'normal' else rng.uniform(a, b, n))
        return np.stack(columns, axis=1) if columns else np.zeros((n, 0))

    def sample(self, n, seed=0):
        """``(n, len(names))`` samples inside every constant's valid range, and the redraw count.

        Samples outside a valid range (e.g. a negative drag constant from a wide normal) are
        redrawn from the same generator; the count of redrawn samples is returned.
        """
        n = int(n)
        if n < 1:
            raise FlappingInputError(f'--samples must be >= 1, got {n}')
        rng = np.random.default_rng(seed)
        out = self._draw(n, rng)
        redrawn = 0
        for _ in range(MAX_REDRAWS):
            bad = ~self.valid(out)
            if not bad.any():
                return out, redrawn
            redrawn += int(bad.sum())
            out[bad] = self._draw(int(bad.sum()), rng)
        raise FlappingInputError(
            f'{self.source or "distribution"}: most samples fall outside the constants\' valid '
            'ranges (see flapping_ros.model.constants); narrow the distribution')

    def valid(self, samples):
        ok = np.ones(samples.shape[0], dtype=bool)
        for j, name in enumerate(self.names):
            _, low, high, inclusive, _ = CONSTANT_SPECS[name]
            x = samples[:, j]
            ok &= np.isfinite(x) & ((x >= low) if inclusive else (x > low)) & (x <= high)
        return ok


def distribution_from_fit(path):
    """Multivariate normal from a ``calibrate --json`` file: mean = the fitted constants,
    covariance from ``covariance`` (or ``standard_errors`` and ``correlation``)."""
    try:
        with open(path, encoding='utf-8') as stream:
            doc = json.load(stream)
    except FileNotFoundError:
        raise FlappingInputError(f'{path}: no such file; check the path') from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise FlappingInputError(f'{path}: not a calibrate --json file ({error})') from None
    if not isinstance(doc, dict) or not {'constants', 'free', 'standard_errors',
                                         'correlation'} <= set(doc):
        raise FlappingInputError(
            f'{path}: expected the JSON of flapping-ros calibrate --json (keys constants, free, '
            'standard_errors, correlation)')
    fitted = AeroConstants.from_mapping(doc['constants'], source=str(path))
    names = tuple(doc['free'])
    for name in names:
        check_constant(name, getattr(fitted, name))
    try:
        if 'covariance' in doc:
            cov = np.array(doc['covariance'], dtype=float).reshape(len(names), len(names))
        else:
            se = np.array([doc['standard_errors'][n] for n in names], dtype=float)
            corr = np.array(doc['correlation'], dtype=float).reshape(len(names), len(names))
            cov = corr * np.outer(se, se)
    except (KeyError, TypeError, ValueError) as error:
        raise FlappingInputError(f'{path}: covariance does not match "free" ({error})') from None
    if not np.all(np.isfinite(cov)):
        raise FlappingInputError(f'{path}: the covariance has non-finite entries')
    mean = np.array([getattr(fitted, n) for n in names])
    return ConstantsDistribution(names, fitted, 'normal', mean=mean, covariance=cov,
                                 source=str(path))


def distribution_from_yaml(path, base):
    """Independent distributions from YAML, e.g.::

        c_l_i: {normal: [5.0, 0.5]}        # mean, standard deviation
        c_d_pi2_hr: {uniform: [1.7, 1.9]}  # lower, upper

    A top-level key ``distributions`` may hold the mapping. Unlisted constants stay at ``base``.
    """
    data = load_yaml_mapping(path)
    if set(data) == {'distributions'}:
        data = data['distributions']
    if not isinstance(data, dict) or not data:
        raise FlappingInputError(f'{path}: expected a mapping of constant names to '
                                 '{normal: [mean, std]} or {uniform: [low, high]}')
    specs = {}
    for name, spec in data.items():
        if name not in CONSTANT_SPECS:
            raise FlappingInputError(
                f'{path}: unknown constant {name!r}; known: {", ".join(CONSTANT_SPECS)}')
        if not (isinstance(spec, dict) and len(spec) == 1
                and next(iter(spec)) in ('normal', 'uniform')):
            raise FlappingInputError(
                f'{path}: {name}: expected {{normal: [mean, std]}} or {{uniform: [low, high]}}, '
                f'got {spec!r}')
        kind, values = next(iter(spec.items()))
        try:
            a, b = (float(v) for v in values)
        except (TypeError, ValueError):
            raise FlappingInputError(f'{path}: {name}: {kind} needs two numbers, got '
                                     f'{values!r}') from None
        for value in (a, b):
            require_finite(f'{path}: {name}: {kind} values', value)
        if kind == 'normal' and b < 0:
            raise FlappingInputError(f'{path}: {name}: standard deviation {b:g} must be >= 0')
        if kind == 'uniform' and b < a:
            raise FlappingInputError(f'{path}: {name}: uniform low {a:g} > high {b:g}')
        check_constant(name, a)
        if kind == 'uniform':
            check_constant(name, b)
        specs[name] = (kind, a, b)
    return ConstantsDistribution(tuple(specs), base, 'independent', specs=specs,
                                 source=str(path))


def evaluate_sample(c, mass, amplitude, re_f, fold=True, flight=True):
    """Every output for constants ``c``: dict of St, Re_U, tau' (arrays over ``re_f``),
    Re_f* and the fold's Re_f (floats). ``flight=False`` leaves St and Re_U as nan and
    ``fold=False`` the fold (for studies of the stationary state only)."""
    from flapping_ros.model.return_map import terminal_states_batch
    from flapping_ros.model.stability import critical_re_f, tau_prime
    from flapping_ros.studies.bifurcation import find_fold

    re_f = np.asarray(re_f, dtype=float)
    out = {'strouhal': np.full(re_f.shape, math.nan), 're_u': np.full(re_f.shape, math.nan)}
    if flight:
        batch = terminal_states_batch(mass, amplitude, re_f, constants=c)
        out['strouhal'] = np.asarray(batch.strouhal, dtype=float)
        out['re_u'] = np.asarray(batch.re_u, dtype=float)
    out |= {'tau_prime': np.asarray(tau_prime(mass, amplitude, re_f, constants=c), dtype=float),
           're_f_star': float(critical_re_f(constants=c)), 'fold_re_f': math.nan}
    if fold:
        found = find_fold(mass, amplitude, constants=c)
        out['fold_re_f'] = math.nan if found is None else float(found.re_f)
    return out


def _evaluate_chunk(rows, names, base, mass, amplitude, re_f, fold, flight):
    """Every output for the rows of one chunk; the folds of all rows at once (vectorised over
    the samples: :func:`flapping_ros.studies.batched_fold.lowest_folds`, which agrees with
    ``find_fold`` to ~1e-9)."""
    from flapping_ros.studies.batched_fold import lowest_folds
    from flapping_ros.studies.constants_batch import ConstantsBatch

    batch = ConstantsBatch.from_rows(names, rows, base)
    results = [evaluate_sample(c, mass, amplitude, re_f, False, flight) for c in batch.samples]
    if fold and len(batch):
        for result, value in zip(results, lowest_folds(mass, amplitude, batch).re_f):
            result['fold_re_f'] = float(value)
    return results


def quantiles(values, axis=0):
    """The band quantiles :data:`QUANTILES` as order statistics (inf-safe)."""
    return np.quantile(values, QUANTILES, axis=axis, method='inverted_cdf')


@dataclasses.dataclass
class UncertaintyResult:
    """Samples of the constants, the outputs per sample, and their bands."""

    names: tuple
    samples: np.ndarray            # (n, len(names))
    re_f: np.ndarray               # (k,)
    mass: float
    amplitude: float
    strouhal: np.ndarray           # (n, k)
    re_u: np.ndarray
    tau_prime: np.ndarray
    re_f_star: np.ndarray          # (n,)
    fold_re_f: np.ndarray          # (n,), nan: no fold (or not computed)
    seed: int
    redrawn: int
    fold_computed: bool
    source: str = ''

    def bands(self, output):
        """(5, k) quantiles of St, Re_U or tau' over the samples, or (5,) of a scalar output."""
        values = getattr(self, output)
        if output == 'fold_re_f':
            values = values[np.isfinite(values)]
            if values.size == 0:
                return np.full(len(QUANTILES), math.nan)
        return quantiles(values)

    def as_json(self):
        doc = {'mass': self.mass, 'amplitude': self.amplitude, 're_f': self.re_f.tolist(),
               'samples': int(self.samples.shape[0]), 'seed': self.seed,
               'redrawn_outside_valid_range': self.redrawn, 'varied': list(self.names),
               'source': self.source, 'quantiles': list(QUANTILES), 'bands': {}}
        for output in ('strouhal', 're_u', 'tau_prime'):
            doc['bands'][output] = dict(zip(QUANTILE_NAMES, self.bands(output).tolist()))
        for output in ('re_f_star', 'fold_re_f'):
            if output == 'fold_re_f' and not self.fold_computed:
                continue
            doc['bands'][output] = dict(zip(QUANTILE_NAMES, self.bands(output).tolist()))
        doc['stationary_fraction'] = np.mean(np.isinf(self.strouhal), axis=0).tolist()
        if self.fold_computed:
            doc['no_fold_fraction'] = float(np.mean(~np.isfinite(self.fold_re_f)))
        return doc

    def bands_csv(self):
        """CSV text: one row per (output, Re_f) with the five quantiles."""
        lines = ['output,re_f,' + ','.join(QUANTILE_NAMES)]
        for output in ('strouhal', 're_u', 'tau_prime'):
            q = self.bands(output)
            for j, r in enumerate(self.re_f):
                lines.append(f'{output},{r:.10g},' + ','.join(f'{v:.10g}' for v in q[:, j]))
        for output in ('re_f_star', 'fold_re_f'):
            if output == 'fold_re_f' and not self.fold_computed:
                continue
            lines.append(f'{output},,' + ','.join(f'{v:.10g}' for v in self.bands(output)))
        return '\n'.join(lines) + '\n'

    def samples_csv(self):
        """CSV text: one row per sample with the varied constants, Re_f* and the fold."""
        lines = [','.join(self.names + ('re_f_star', 'fold_re_f'))]
        for row, star, fold in zip(self.samples, self.re_f_star, self.fold_re_f):
            lines.append(','.join(f'{v:.12g}' for v in list(row) + [star, fold]))
        return '\n'.join(lines) + '\n'


def propagate(distribution, mass, amplitude, re_f, samples=1000, seed=0, fold=True,
              engine=None, flight=True, chunk=CHUNK):
    """Monte Carlo bands of St, Re_U, tau' over ``re_f`` and distributions of Re_f* and the fold.

    Parameters
    ----------
    distribution : ConstantsDistribution
    mass, amplitude : float
        Dimensionless mass M and amplitude A.
    re_f : array_like
        Flapping Reynolds numbers of the bands.
    samples : int
        Number of Monte Carlo samples.
    seed : int
        Seed of ``numpy.random.default_rng``; the samples are drawn here, not on workers.
    fold : bool
        Also find each sample's fold (vectorised over each chunk's samples).
    engine : Engine or None
        Where the samples are evaluated (default: in this process, no progress bar).
    flight : bool
        Compute St and Re_U (False: nan; tau', Re_f* only, ~100x cheaper).
    chunk : int
        Samples per task (fixed; the results do not depend on it or on the workers).

    Returns
    -------
    UncertaintyResult
    """
    from flapping_ros.model.inputs import check_inputs

    mass, amplitude, _ = check_inputs(mass, amplitude, 1.0)
    re_f = np.atleast_1d(np.asarray(re_f, dtype=float))
    if re_f.ndim != 1 or not np.all(np.isfinite(re_f) & (re_f > 0)):
        raise FlappingInputError('re_f must be a list of finite numbers > 0')
    values, redrawn = distribution.sample(samples, seed)
    tasks = [(rows, distribution.names, distribution.base, mass, amplitude, re_f, fold,
              flight) for rows in chunked(values, chunk)]
    if engine is None:
        parts = [_evaluate_chunk(*task) for task in tasks]
    else:
        parts = engine.map(_evaluate_chunk, tasks, label='uncertainty')
    flat = [r for part in parts for r in part]
    stack = {k: np.array([r[k] for r in flat]) for k in OUTPUTS}
    return UncertaintyResult(distribution.names, values, re_f, mass, amplitude,
                             stack['strouhal'], stack['re_u'], stack['tau_prime'],
                             stack['re_f_star'], stack['fold_re_f'], int(seed), redrawn, fold,
                             distribution.source)
