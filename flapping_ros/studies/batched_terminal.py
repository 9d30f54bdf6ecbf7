"""Terminal states at one (M, A, Re_f) for many samples of the constants in one vectorised pass.

The same rule and the same numerics as
:func:`flapping_ros.model.return_map.terminal_states_batch` (which vectorises over (M, A, Re_f)
at one set of constants): P is increasing, so from v_x'(0) = v0 the plate moves to the nearest
fixed point of the half-stroke map in the direction of P(v0) - v0; that fixed point is
bracketed on ``n_grid`` log-spaced speeds from v0 to ``speed_range[1]`` A and refined by the
core's safeguarded Newton iteration. Here the sample axis is the batch axis: the constants
are a :class:`~flapping_ros.studies.constants_batch.ConstantsBatch` and every half-stroke map
call evaluates all samples at once. Each sample gets the RK4 step count
``terminal_states_batch`` would give it (grouped to 200 x 2^k steps), so both agree to the
Newton tolerance (the tests check it).
"""
import numpy as np

from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.return_map import (
    SPEED_RANGE,
    _group_by_steps,
    _refine_roots,
    _steps_for_bound,
    half_stroke_map,
    stretched_rate_bound,
)
from flapping_ros.model.stability import stationary_log_multiplier
from flapping_ros.studies.constants_batch import half_stroke_map_samples


def stationary_log_multipliers(mass, amplitude, re_f, batch):
    """ln lambda_0 of the stationary state for each sample (exact Floquet, per sample) [-]."""
    return np.array([float(stationary_log_multiplier(mass, amplitude, re_f, constants=c))
                     for c in batch.samples])


def terminal_strouhal(mass, amplitude, re_f, batch, v0=PAPER_INITIAL_SPEED, n_grid=16,
                      speed_range=SPEED_RANGE, log_multipliers=None):
    """St = 2A/U' of the terminal state from v_x'(0) = v0 for every sample of the constants.

    Parameters
    ----------
    mass, amplitude, re_f : float
        M, A, Re_f (dimensionless), the same for every sample.
    batch : ConstantsBatch
        ``n`` samples of the constants.
    v0 : float
        Initial speed v_x'(0) [chords per period] (paper: 0.01).
    log_multipliers : array or None
        ln lambda_0 per sample if already known (see :func:`stationary_log_multipliers`).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` St; inf where the plate ends stationary, nan where no state was found.
    """
    n = len(batch)
    log_lam0 = (stationary_log_multipliers(mass, amplitude, re_f, batch)
                if log_multipliers is None else np.asarray(log_multipliers, dtype=float))
    strouhal = np.full(n, np.nan)
    top = amplitude * speed_range[1]
    steps = _steps_for_bound(stretched_rate_bound(top, mass, amplitude, re_f, constants=batch))
    fraction = np.linspace(0.0, 1.0, n_grid)[:, None]
    speeds_all = v0 * (top / v0) ** fraction                     # (n_grid, 1)
    for steps_here, idx in _group_by_steps(np.broadcast_to(steps, (n,))).items():
        c = batch.take(idx)
        speeds = np.broadcast_to(speeds_all, (n_grid, idx.size))
        p, _ = half_stroke_map(speeds, mass, amplitude, re_f, constants=c, n_steps=steps_here)
        g = p - speeds
        up = g[0] > 0
        crossing = g[1:] <= 0
        has_root = up & crossing.any(axis=0)
        j = np.argmax(crossing, axis=0) + 1
        cols = np.arange(idx.size)
        lo = np.where(has_root, speeds[j - 1, cols], np.nan)
        hi = np.where(has_root, speeds[j, cols], np.nan)
        g_lo = np.where(has_root, g[j - 1, cols], np.nan)
        g_hi = np.where(has_root, g[j, cols], np.nan)
        stationary = ~up & (log_lam0[idx] < 0.0)
        # Slowing down although v = 0 is unstable: a stable branch lies in (0, v0).
        tiny = np.nonzero(~up & ~stationary)[0]
        if tiny.size:
            lo[tiny], hi[tiny] = 1e-6 * v0, v0
            p_tiny, _ = half_stroke_map_samples(lo[tiny], mass, amplitude, re_f, c.take(tiny),
                                                steps_here)
            g_lo[tiny], g_hi[tiny] = p_tiny - lo[tiny], g[0, tiny]
        sel = np.nonzero(np.isfinite(lo))[0]
        if sel.size:
            _, _, means = _refine_roots(lo[sel], hi[sel], g_lo[sel], g_hi[sel], mass, amplitude,
                                        re_f, c.take(sel), steps_here)
            strouhal[idx[sel]] = 2.0 * amplitude / means
        strouhal[idx[stationary]] = np.inf
    return strouhal
