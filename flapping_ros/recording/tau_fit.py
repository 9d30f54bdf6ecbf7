"""tau' of a recorded segment: the paper's fit of the early exponential growth or decay.

A least-squares line through ln|U'_k| against t' over the first stretch of the segment in the
linear regime |U'| < LINEAR_FRACTION * 4A (section 3; 1/slope, > 0 growth = stationary state
unstable). In the linear regime the half-stroke averages grow exactly by the Floquet
multiplier, so this estimates the same tau' as stability.tau_prime. No ROS import.
"""
import math

import numpy as np

from flapping_ros.model.growth_fit import GrowthFit

#: Linear regime for the tau' fit: |U'| below this fraction of the mean heave speed 4A.
LINEAR_FRACTION = 0.02
#: Fewest half strokes in a tau' fit.
MIN_FIT_POINTS = 4


def fit_growth_time(midpoints, mean_speed, amplitude, floor=1e-12):
    """The paper's tau' fit over the first run of half strokes in the linear regime."""
    limit = LINEAR_FRACTION * 4.0 * amplitude
    speed = np.abs(mean_speed)
    usable = np.isfinite(speed) & (speed < limit) & (speed > floor)
    if not usable.any():
        if np.nanmin(speed, initial=np.inf) >= limit:
            return GrowthFit(None, note=f"no tau': |U'| never below {limit:.3g} (the linear "
                             "regime of departures from rest); the segment starts in flight")
        return GrowthFit(None, note="no tau': no usable half strokes")
    first = int(np.argmax(usable))
    last = first
    while last + 1 < len(usable) and usable[last + 1]:
        last += 1
    count = last - first + 1
    if count < MIN_FIT_POINTS:
        return GrowthFit(None, note=f"no tau': only {count} half strokes in the linear regime "
                         f"(|U'| < {limit:.3g}), {MIN_FIT_POINTS} needed")
    tt = midpoints[first:last + 1]
    ln = np.log(speed[first:last + 1])
    slope, intercept = np.polyfit(tt, ln, 1)
    residual = float(np.sqrt(np.mean((ln - (intercept + slope * tt)) ** 2)))
    tau = math.inf if slope == 0 else 1.0 / slope
    return GrowthFit(tau, float(tt[0]), float(tt[-1]), count, float(intercept), residual,
                     note='growth (stationary state unstable)' if slope > 0 else
                     'decay (stationary state stable)')

