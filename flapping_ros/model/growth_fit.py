"""tau' the paper's way: a straight line fitted to ln v_x'(t') of a brute-force run at early times.

Section 3: "we fit lines to the log-linear data of v_x'(t') ... and associate the inverse of the
slope with the decay/growth timescale tau'". The speed is sampled at every half stroke
(t' = 0, 1/2, 1, ...: the same phase of |v_y'|, so the within-stroke wobble drops out) while
it stays within a factor ``max_factor`` of v_x'(0) and t' <= ``t_max``. The exact counterpart is
the Floquet value :func:`flapping_ros.model.stability.tau_prime`.
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, reference_run
from flapping_ros.util.errors import FlappingInputError


@dataclasses.dataclass(frozen=True)
class GrowthFit:
    """A line fit ln|v| = a + t'/tau' over a window of samples (the paper's tau', section 3).

    One class for both fits: :func:`fit_growth` (v_x' of a brute-force run at half-stroke
    times) and :func:`flapping_ros.recording.tau_fit.fit_growth_time` (half-stroke averages U'_k
    of a recording). ``tau_prime`` is None when no fit was possible, and ``note`` says why.
    """

    tau_prime: float | None        # [periods]; inf for no growth or decay; None: no fit
    t_from: float | None = None    # first time used [periods]
    t_to: float | None = None      # last time used [periods]
    points: int = 0                # samples in the fit
    intercept: float | None = None  # a = fitted ln|v| at t' = 0
    rms_residual: float | None = None  # of ln|v| about the line
    note: str = ''


def fit_growth(t, v, max_factor=3.0, t_max=12.0, min_samples=4):
    """Fit ln|v| against t on half-stroke samples (t multiples of 1/2) inside the window."""
    t = np.asarray(t, dtype=float)
    v = np.abs(np.asarray(v, dtype=float))
    on_grid = np.abs(t * 2 - np.round(t * 2)) < 1e-9
    t, v = t[on_grid], v[on_grid]
    if t.size < min_samples or v[0] <= 0:
        raise FlappingInputError('growth fit needs at least 4 half-stroke samples of v_x\' > 0')
    ratio = np.abs(np.log(v / v[0]))
    inside = (t <= t_max) & (ratio <= math.log(max_factor))
    last = int(np.argmin(inside)) if not inside.all() else t.size
    last = max(last, min_samples)
    tt, ln = t[:last], np.log(v[:last])
    slope, intercept = np.polyfit(tt, ln, 1)
    residual = float(np.sqrt(np.mean((ln - (intercept + slope * tt)) ** 2)))
    tau = math.inf if slope == 0 else 1.0 / slope
    return GrowthFit(float(tau), float(tt[0]), float(tt[-1]), int(last), float(intercept),
                     residual)


def fitted_tau_prime(mass, amplitude, re_f, *, constants=PAPER, v0=PAPER_INITIAL_SPEED,
                     t_max=12.0, max_factor=3.0, **run_options):
    """Brute-force tau': :func:`~flapping_ros.model.integrate.reference_run`, :func:`fit_growth`."""
    t_eval = np.arange(0.0, t_max + 0.25, 0.5)
    run = reference_run(mass, amplitude, re_f, t_max, v0=v0, constants=constants, t_eval=t_eval,
                        **run_options)
    return fit_growth(run.t, run.y[1], max_factor=max_factor, t_max=t_max)
