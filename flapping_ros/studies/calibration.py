"""Weighted nonlinear least squares for a chosen subset of the nine constants (issue 10).

The model is fitted with :func:`scipy.optimize.least_squares` (trust-region reflective, within
each constant's valid range of :mod:`flapping_ros.model.constants`); the other constants stay at
their given (prior) values.

Uncertainty, from the Jacobian J of the weighted residuals at the estimate (central
differences), cov = s^2 (J^T J)^-1:

* with measurement sigmas (``sigma_*`` columns) the residuals are (data - model) / sigma and
  s^2 = 1: the sigmas are taken as absolute;
* without sigmas the residuals are data - model and s^2 = sum r^2 / (n - p), the residual
  variance (every point weighted alike). :attr:`CalibrationResult.covariance_scale` says which.

Identifiability: in relative coordinates (each constant divided by its prior value) the
singular values s_k of J / s measure how well each direction in constant space is fixed by
the data. A direction is not identifiable when s_k < 1e-6 s_max (rank-deficient Jacobian, to
the accuracy of a finite-difference Jacobian) or when its relative standard error 1 / s_k
exceeds :data:`FLAT_RELATIVE_SE` (no curvature worth the name, e.g. a low-Re drag constant
from high-Re data). Then one line names the combination, the constant with the largest
weight in it is fixed at its prior value, and the fit is repeated with the others.

Bootstrap (``bootstrap=N``): N refits on data rows resampled with replacement from a seeded
generator; standard errors and correlations from the spread of the N estimates.
"""
import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

from flapping_ros.model.coefficients import drag_coefficient, lift_coefficient
from flapping_ros.model.constants import CONSTANT_SPECS, PAPER, AeroConstants
from flapping_ros.util.errors import FlappingInputError

#: A direction whose relative standard error exceeds this (100 %) is not identifiable.
FLAT_RELATIVE_SE = 1.0
#: Singular values below this times the largest: rank-deficient Jacobian.
RANK_TOLERANCE = 1e-6
#: Model St used where the model has no flight state (St = inf), to keep residuals finite.
STATIONARY_ST_PENALTY = 1.0e3


def parse_free(text):
    """Names of the free constants from ``'c_l_i,c_d_i'``; unknown or repeated names refused."""
    names = [name.strip() for name in str(text).split(',') if name.strip()]
    if not names:
        raise FlappingInputError('--free needs at least one constant name, e.g. --free c_l_i')
    unknown = [name for name in names if name not in CONSTANT_SPECS]
    if unknown:
        raise FlappingInputError(
            f'--free: unknown constant(s) {", ".join(unknown)}; known: {", ".join(CONSTANT_SPECS)}')
    if len(set(names)) != len(names):
        raise FlappingInputError(f'--free: a constant is named twice in {text!r}')
    return tuple(names)


def _bounds(names):
    low, high = [], []
    for name in names:
        _, lo, hi, inclusive, _ = CONSTANT_SPECS[name]
        low.append(lo if inclusive else np.nextafter(lo, math.inf) + 1e-12 * max(hi - lo, 1))
        high.append(hi)
    return np.array(low), np.array(high)


class _DataProblem:
    """What both problems share: the data rows and whether they carry uncertainties."""

    @property
    def n_rows(self):
        return len(self.data)

    @property
    def has_sigmas(self):
        return self.data.has_sigmas


class CoefficientProblem(_DataProblem):
    """Residuals of eq. 2.4 against measured C_L and C_D (stacked: all C_L, then all C_D)."""

    quantities = ('c_l', 'c_d')

    def __init__(self, data):
        self.data = data

    def model(self, c, rows=None):
        """(C_L, C_D) of eq. 2.4 at the data's (alpha, Re) for constants ``c``."""
        d = self.data
        rows = slice(None) if rows is None else rows
        return (lift_coefficient(d.alpha[rows], d.re[rows], constants=c),
                drag_coefficient(d.alpha[rows], d.re[rows], constants=c))

    def residuals(self, c, rows=None):
        """(weighted, raw) residual vectors, data - model; weighted = raw / sigma if given."""
        d = self.data
        sel = slice(None) if rows is None else rows
        c_l, c_d = self.model(c, rows)
        raw = np.concatenate([d.c_l[sel] - c_l, d.c_d[sel] - c_d])
        if not d.has_sigmas:
            return raw, raw
        sigma = np.concatenate([d.sigma_c_l[sel], d.sigma_c_d[sel]])
        return raw / sigma, raw


class FlightProblem(_DataProblem):
    """Residuals of the terminal-state solver's U' or St against free-flight measurements.

    The model is :func:`flapping_ros.model.return_map.terminal_states_batch` (from v_x'(0) = 0.01).
    Its RK4 step count is fixed per row (from the prior constants, times 1.5 above the
    200-step floor, rounded up to 200 2^k) so that the model is a smooth function of the
    constants for the Jacobian.
    Where the model ends stationary, U' = 0 and St is taken as :data:`STATIONARY_ST_PENALTY`.
    """

    quantities = ('value',)

    def __init__(self, data, prior=PAPER):
        from flapping_ros.model.return_map import SPEED_RANGE, steps_needed

        self.data = data
        steps = np.array([steps_needed(SPEED_RANGE[1] * a, m, a, r, constants=prior) for m, a, r in
                          zip(data.mass, data.amplitude, data.re_f)], dtype=float)
        # 1.5x margin where stiffness (not the 200-step floor) sets the count
        steps = np.where(steps > 200, 1.5 * steps, 200.0)
        level = np.ceil(np.log2(steps / 200.0)).astype(int)
        self.steps = 200 * 2 ** level

    def model(self, c, rows=None):
        """The model's U' or St (whichever the data give) at each row."""
        from flapping_ros.model.return_map import terminal_states_batch

        d = self.data
        rows = np.arange(len(d)) if rows is None else np.asarray(rows)
        out = np.empty(rows.size)
        for steps in np.unique(self.steps[rows]):
            pick = np.nonzero(self.steps[rows] == steps)[0]
            r = rows[pick]
            batch = terminal_states_batch(d.mass[r], d.amplitude[r], d.re_f[r], constants=c,
                                          n_steps=int(steps))
            if d.target == 'u_prime':
                value = np.where(np.isfinite(batch.mean_speed), batch.mean_speed, 0.0)
            else:
                value = np.where(np.isfinite(batch.strouhal), batch.strouhal,
                                 STATIONARY_ST_PENALTY)
            out[pick] = value
        return (out,)

    def residuals(self, c, rows=None):
        d = self.data
        sel = slice(None) if rows is None else rows
        (model,) = self.model(c, rows)
        raw = d.value[sel] - model
        if not d.has_sigmas:
            return raw, raw
        return raw / d.sigma[sel], raw


@dataclasses.dataclass
class CalibrationResult:
    """Estimates and their uncertainty; ``free`` lists the constants actually fitted."""

    constants: AeroConstants           # fitted constants (others at the prior)
    prior: AeroConstants
    requested: tuple                   # constants asked to be free
    free: tuple                        # fitted (identifiable) constants
    standard_errors: dict              # name -> SE, from the Jacobian
    correlation: np.ndarray            # (len(free), len(free))
    covariance: np.ndarray
    covariance_scale: str              # 'measurement sigmas' or 'residual variance'
    residual_rms: float                # RMS of data - model (data units, all quantities)
    residual_rms_by_quantity: dict
    raw_residuals: np.ndarray
    n_rows: int
    n_residuals: int
    notes: list                        # identifiability lines, in order
    unidentifiable: tuple              # constants fixed at their prior
    success: bool
    message: str
    bootstrap: 'dict | None' = None

    def as_json(self):
        """The ``--json`` document (strict JSON once passed through ``json_ready``)."""
        doc = {
            'constants': self.constants.as_dict(),
            'standard_errors': {k: float(v) for k, v in self.standard_errors.items()},
            'correlation': self.correlation.tolist(),
            'free': list(self.free),
            'residual_rms': float(self.residual_rms),
            'residual_rms_by_quantity': self.residual_rms_by_quantity,
            'covariance': self.covariance.tolist(),
            'covariance_scale': self.covariance_scale,
            'requested_free': list(self.requested),
            'unidentifiable': list(self.unidentifiable),
            'notes': list(self.notes),
            'prior': self.prior.as_dict(),
            'n_rows': self.n_rows,
            'n_residuals': self.n_residuals,
            'success': self.success,
        }
        if self.bootstrap is not None:
            doc['bootstrap'] = self.bootstrap
        return doc


def _with(c, names, values):
    return c.replace(**{n: float(v) for n, v in zip(names, values)})


def _solve(problem, start, names, rows=None, diff_step=None):
    low, high = _bounds(names)
    x0 = np.clip([getattr(start, n) for n in names], low, high)

    def f(x):
        return problem.residuals(_with(start, names, x), rows)[0]

    scale = np.where(np.abs(x0) > 0, np.abs(x0), 1.0)
    return least_squares(f, x0, bounds=(low, high), x_scale=scale, diff_step=diff_step,
                         method='trf', xtol=1e-12, ftol=1e-12, gtol=1e-12,
                         max_nfev=200 * (len(names) + 1))


def jacobian(problem, c, names, step):
    """Central-difference Jacobian d(weighted residuals)/d(constants) at ``c``."""
    low, high = _bounds(names)
    columns = []
    for j, name in enumerate(names):
        x = getattr(c, name)
        h = step * max(abs(x), 1e-3)
        up, down = min(x + h, high[j]), max(x - h, low[j])
        r_up = problem.residuals(c.replace(**{name: up}))[0]
        r_down = problem.residuals(c.replace(**{name: down}))[0]
        columns.append((r_up - r_down) / (up - down))
    return np.stack(columns, axis=1)


def flat_direction(jac, names, prior, s2):
    """The worst-determined direction if it is not identifiable, else None.

    Returns (vector over ``names`` in relative units, relative SE or inf, rank_deficient).
    """
    scale = np.array([abs(getattr(prior, n)) or 1.0 for n in names])
    scaled = jac * scale / math.sqrt(max(s2, 1e-300))
    sv, vt = np.linalg.svd(scaled, full_matrices=False)[1:]
    k = int(np.argmin(sv))
    rank_deficient = sv[k] <= RANK_TOLERANCE * max(sv.max(), 1e-300)
    rel_se = math.inf if sv[k] == 0 else 1.0 / sv[k]
    if rank_deficient or rel_se > FLAT_RELATIVE_SE:
        return vt[k], rel_se, bool(rank_deficient)
    return None


def describe_direction(vector, names, prior):
    """'0.71 dc_d_0_ft/c_d_0_ft - 0.70 dc_d_0_sf/c_d_0_sf' (components >= 0.01)."""
    vector = vector if vector[np.argmax(np.abs(vector))] > 0 else -vector
    parts = [(v, n) for v, n in zip(vector, names) if abs(v) >= 0.01]
    text = ''
    for i, (v, n) in enumerate(parts):
        sign = ('-' if v < 0 else '') if i == 0 else (' - ' if v < 0 else ' + ')
        text += f'{sign}{abs(v):.2f} d{n}/{n}'
    return text


def _residual_variance(weighted, p, has_sigmas):
    if has_sigmas:
        return 1.0
    dof = weighted.size - p
    return float(np.sum(weighted ** 2) / dof) if dof > 0 else math.nan


def calibrate(problem, prior=PAPER, free=('c_l_i',), bootstrap=0, seed=0, jacobian_step=1e-5,
              diff_step=None, engine=None):
    """Fit the ``free`` constants to the problem's data; others stay at ``prior``.

    Parameters
    ----------
    problem : CoefficientProblem or FlightProblem
    prior : AeroConstants
        Start of the fit and the value of every constant that is not free.
    free : sequence of str
        Constants to fit (names as in :data:`flapping_ros.model.constants.CONSTANT_SPECS`).
    bootstrap : int
        Number of bootstrap refits (0: none).
    seed : int
        Seed of the bootstrap's resampling.
    jacobian_step : float
        Relative step of the central-difference Jacobian.
    diff_step : float or None
        ``least_squares``' relative finite-difference step (None: its default).
    engine : Engine or None
        Runs the bootstrap refits (default: in this process).

    Returns
    -------
    CalibrationResult
    """
    requested = tuple(free)
    for name in requested:
        if name not in CONSTANT_SPECS:
            raise FlappingInputError(
                f'unknown constant {name!r}; known: {", ".join(CONSTANT_SPECS)}')
    if problem.n_rows < len(requested):
        raise FlappingInputError(
            f'{problem.n_rows} data row(s) for {len(requested)} free constant(s): give at least '
            'as many rows as free constants, or free fewer constants')
    n_res = problem.n_rows * len(problem.quantities)
    if not problem.has_sigmas and n_res <= len(requested):
        raise FlappingInputError(
            f'{n_res} residual(s) for {len(requested)} free constant(s) and no sigmas: the '
            'residual variance needs more data than free constants')
    names = list(requested)
    notes, fixed = [], []
    while True:
        result = _solve(problem, prior, names, diff_step=diff_step)
        estimate = _with(prior, names, result.x)
        weighted, raw = problem.residuals(estimate)
        s2 = _residual_variance(weighted, len(names), problem.has_sigmas)
        jac = jacobian(problem, estimate, names, jacobian_step)
        flat = flat_direction(jac, names, prior, s2 if math.isfinite(s2) else 1.0)
        if flat is None:
            break
        vector, rel_se, deficient = flat
        worst = names[int(np.argmax(np.abs(vector)))]
        why = 'rank-deficient Jacobian' if deficient else \
            f'relative standard error {rel_se:.3g} along it'
        note = (f'not identifiable from these data: {describe_direction(vector, names, prior)} '
                f'({why}); fixing {worst} at its prior value {getattr(prior, worst):g}')
        notes.append(note)
        fixed.append(worst)
        names.remove(worst)
        if not names:
            estimate, jac, result = prior, np.zeros((raw.size, 0)), None
            weighted, raw = problem.residuals(prior)
            s2 = _residual_variance(weighted, 0, problem.has_sigmas)
            break
    cov = s2 * np.linalg.pinv(jac.T @ jac) if names else np.zeros((0, 0))
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(divide='ignore', invalid='ignore'):
        corr = cov / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    rows = problem.n_rows
    parts = np.split(raw, len(problem.quantities))
    by_q = {q: float(np.sqrt(np.mean(p ** 2))) for q, p in zip(problem.quantities, parts)}
    out = CalibrationResult(
        constants=estimate, prior=prior, requested=requested, free=tuple(names),
        standard_errors=dict(zip(names, se.tolist())), correlation=corr, covariance=cov,
        covariance_scale='measurement sigmas' if problem.has_sigmas else 'residual variance',
        residual_rms=float(np.sqrt(np.mean(raw ** 2))), residual_rms_by_quantity=by_q,
        raw_residuals=raw, n_rows=rows, n_residuals=int(raw.size), notes=notes,
        unidentifiable=tuple(fixed), success=bool(result is None or result.success),
        message='' if result is None else str(result.message))
    if bootstrap and names:
        out.bootstrap = bootstrap_fit(problem, estimate, names, int(bootstrap), seed,
                                      diff_step, engine)
    return out


def _bootstrap_one(problem, start, names, rows, diff_step):
    try:
        return _solve(problem, start, names, rows=rows, diff_step=diff_step).x
    except (FlappingInputError, ValueError, np.linalg.LinAlgError):
        return None


def _bootstrap_chunk(problem, start, names, row_sets, diff_step):
    return [_bootstrap_one(problem, start, names, rows, diff_step) for rows in row_sets]


def bootstrap_fit(problem, start, names, n, seed=0, diff_step=None, engine=None,
                  chunk=8):
    """Standard errors and correlation of ``n`` refits on resampled rows (seeded).

    Rows are drawn with replacement by ``numpy.random.default_rng(seed)`` in this process, so
    the result does not depend on where the refits run.
    """
    if n < 2:
        raise FlappingInputError(f'--bootstrap needs at least 2 resamples, got {n}')
    rng = np.random.default_rng(seed)
    row_sets = [rng.integers(0, problem.n_rows, problem.n_rows) for _ in range(n)]
    chunks = [row_sets[i:i + chunk] for i in range(0, n, chunk)]
    tasks = [(problem, start, list(names), rs, diff_step) for rs in chunks]
    if engine is None:
        results = [_bootstrap_chunk(*t) for t in tasks]
    else:
        results = engine.map(_bootstrap_chunk, tasks, label='bootstrap')
    estimates = [x for part in results for x in part if x is not None]
    failed = n - len(estimates)
    if len(estimates) < 2:
        raise FlappingInputError(f'bootstrap: only {len(estimates)} of {n} refits succeeded')
    est = np.array(estimates)
    se = est.std(axis=0, ddof=1)
    corr = np.corrcoef(est, rowvar=False) if len(names) > 1 else np.ones((1, 1))
    return {'samples': n, 'seed': int(seed), 'failed': failed,
            'standard_errors': dict(zip(names, se.tolist())),
            'correlation': np.atleast_2d(corr).tolist(),
            'mean': dict(zip(names, est.mean(axis=0).tolist()))}


def constants_yaml_text(result, source=''):
    """The fitted constants as YAML for ``--constants`` (key ``aero_constants``)."""
    lines = ['# Aerodynamic constants fitted by flapping-ros calibrate' +
             (f' from {source}' if source else ''),
             f"# free: {', '.join(result.free) or 'none'}; others at the prior values",
             'aero_constants:']
    for name, value in result.constants.as_dict().items():
        comment = ''
        if name in result.standard_errors:
            comment = f'  # fitted, SE {result.standard_errors[name]:.3g}'
        lines.append(f'  {name}: {value!r}{comment}')
    return '\n'.join(lines) + '\n'


def format_report(result):
    """The human-readable table of a calibration."""
    lines = [f'fitted {len(result.free)} constant(s) to {result.n_rows} rows '
             f'({result.n_residuals} residuals); covariance from the Jacobian, scaled by the '
             f'{result.covariance_scale}']
    lines += result.notes
    lines.append(f'  {"constant":<12}{"prior":>12}{"estimate":>14}{"SE":>12}'
                 + (f'{"SE (boot)":>12}' if result.bootstrap else ''))
    for name in result.free:
        row = (f'  {name:<12}{getattr(result.prior, name):>12.6g}'
               f'{getattr(result.constants, name):>14.8g}{result.standard_errors[name]:>12.3g}')
        if result.bootstrap:
            row += f'{result.bootstrap["standard_errors"][name]:>12.3g}'
        lines.append(row)
    if len(result.free) > 1:
        lines.append('  correlation:')
        for name, row in zip(result.free, result.correlation):
            lines.append(f'    {name:<12}' + ''.join(f'{v:>8.3f}' for v in row))
    lines.append(f'residual RMS {result.residual_rms:.4g} ('
                 + ', '.join(f'{k} {v:.4g}' for k, v in result.residual_rms_by_quantity.items())
                 + ')')
    if result.bootstrap and result.bootstrap['failed']:
        lines.append(f'bootstrap: {result.bootstrap["failed"]} of '
                     f'{result.bootstrap["samples"]} refits failed and were left out')
    return '\n'.join(lines)
