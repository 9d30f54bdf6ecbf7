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
    """Line fit ln v_x' = a + t'/tau' over the early-time window."""

    tau_prime: float     # [periods]; inf for no growth or decay
    intercept: float     # a = fitted ln v_x'(0)
    t_end: float         # last time used [periods]
    samples: int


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
    slope, intercept = np.polyfit(t[:last], np.log(v[:last]), 1)
    tau = math.inf if slope == 0 else 1.0 / slope
    return GrowthFit(float(tau), float(intercept), float(t[last - 1]), int(last))


def fitted_tau_prime(mass, amplitude, re_f, *, constants=PAPER, v0=PAPER_INITIAL_SPEED,
                     t_max=12.0, max_factor=3.0, **run_options):
    """Brute-force tau': :func:`~flapping_ros.model.integrate.reference_run`, :func:`fit_growth`."""
    t_eval = np.arange(0.0, t_max + 0.25, 0.5)
    run = reference_run(mass, amplitude, re_f, t_max, v0=v0, constants=constants, t_eval=t_eval,
                        **run_options)
    return fit_growth(run.t, run.y[1], max_factor=max_factor, t_max=t_max)
