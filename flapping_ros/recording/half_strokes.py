"""Half-stroke averages U'_k of a recorded segment (dimensionless; no ROS import).

The heave phase theta = 2 pi t' + phi comes from the data (z and v_z), so half strokes are
found wherever the clock started; the half-stroke average U'_k = 2 (x'(b_{k+1}) - x'(b_k))
uses x' at the boundaries from cubic Hermite interpolation of (x', v'). Half strokes, because
the forcing depends on |v_y| only: the stroke-averaged motion has period 1/2 (return_map).
A half stroke whose boundary falls in a longer sample interval than ``max_gap`` is left out
(NaN), not bridged.
"""
import dataclasses
import math

import numpy as np

from flapping_ros.recording.sampling import GAP_TOLERANCE

#: Default largest sample interval [periods] at a half-stroke boundary (5 samples per stroke,
#: sampling.NYQUIST_MINIMUM); each segment uses 1 / the minimum its physics needs (sampling).
MAX_GAP = 0.2


@dataclasses.dataclass
class HalfStrokes:
    """Half-stroke averages of one segment (dimensionless)."""

    boundaries: np.ndarray   # t' of the half-stroke boundaries (theta = k pi)
    mean_speed: np.ndarray   # U'_k between boundaries k and k+1 (NaN across data gaps)
    speed_at_start: np.ndarray  # v_x' at each boundary
    phase_offset: float      # phi [rad]

    @property
    def midpoints(self):
        return 0.5 * (self.boundaries[1:] + self.boundaries[:-1])

    @property
    def unmeasured(self):
        """Half strokes left out because a boundary fell in too long a sample interval."""
        return int((~np.isfinite(self.mean_speed)).sum())


def heave_phase_offset(t, y, vy):
    """phi of y' = A sin(2 pi t' + phi) from samples of y' and v_y' (circular mean) [rad]."""
    theta = np.arctan2(2.0 * np.pi * y, vy)
    residual = np.exp(1j * (theta - 2.0 * np.pi * t))
    if not len(t) or abs(residual.mean()) < 0.5:
        return 0.0
    return float(np.angle(residual.mean()))


def hermite(t, x, v, at, max_gap=MAX_GAP):
    """x(at) by cubic Hermite interpolation of samples (t, x, dx/dt = v); NaN outside/gaps.

    An interval longer than ``max_gap`` (with the relative tolerance sampling.GAP_TOLERANCE,
    so a regular grid converted to t' in floating point never trips it) gives NaN.
    Own code, not scipy's CubicHermiteSpline: the same x (within 1.1e-13), 2.7x (300 samples)
    to 760x (600k) faster: it touches only the queried intervals (benchmarks/bench_hermite.py).
    """
    at = np.asarray(at, dtype=float)
    i = np.clip(np.searchsorted(t, at, side='right') - 1, 0, max(len(t) - 2, 0))
    if len(t) < 2:
        return np.full(at.shape, np.nan), np.full(at.shape, np.nan)
    h = t[i + 1] - t[i]
    s = (at - t[i]) / h
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    value = h00 * x[i] + h10 * h * v[i] + h01 * x[i + 1] + h11 * h * v[i + 1]
    speed = (1 - s) * v[i] + s * v[i + 1]
    bad = ((at < t[0]) | (at > t[-1]) | (h > max_gap * (1.0 + GAP_TOLERANCE)) | (s < 0)
           | (s > 1))
    value[bad] = np.nan
    speed[bad] = np.nan
    return value, speed


def half_stroke_averages(t, x, v, y, vy, t_from=None, max_gap=MAX_GAP):
    """Half strokes fully inside the samples (and after ``t_from``), all dimensionless."""
    phi = heave_phase_offset(t, y, vy)
    if len(t) < 2:
        return HalfStrokes(np.array([]), np.array([]), np.array([]), phi)
    lower = t[0] if t_from is None else max(t[0], t_from)
    k0 = math.ceil((2.0 * lower + phi / np.pi) - 1e-9)
    k1 = math.floor((2.0 * t[-1] + phi / np.pi) + 1e-9)
    if k1 <= k0:
        return HalfStrokes(np.array([]), np.array([]), np.array([]), phi)
    k = np.arange(k0, k1 + 1)
    boundaries = (k * np.pi - phi) / (2.0 * np.pi)
    position, speed = hermite(t, x, v, boundaries, max_gap)
    mean = np.diff(position) / np.diff(boundaries)
    return HalfStrokes(boundaries, mean, speed, phi)

