"""Is a recording sampled finely enough for the half-stroke method? (no ROS import)

The half-stroke average U'_k = 2 (x'(b_{k+1}) - x'(b_k)) needs x' at the half-stroke
boundaries b_k, which fall between samples; half_strokes interpolates x' there by cubic
Hermite interpolation of the samples (x', v_x'). Only the sample interval that contains a
boundary matters: x' is an absolute position, so holes inside a half stroke cost nothing.

Minimum samples per stroke (derivation)
---------------------------------------
On an interval of length h the cubic Hermite interpolant of x' errs by at most
``h**4 / 384 * max|x''''|`` (the classic bound). U'_k takes the difference of two interpolated
positions and divides by the half-stroke duration 1/2, so

    |dU'_k| <= 4 h**4 / 384 max|x''''| = h**4 max|v_x'''| / 96.

The forcing depends on |v_y| only, so v_x' oscillates with the half-stroke period: to leading
order v_x' = U' (1 + beta cos(4 pi t' + psi)), beta = B/|U'| the relative surge amplitude, and
max|v_x'''| = (4 pi)**3 beta |U'|. The relative error of U'_k is therefore at most

    E(h) = (4 pi)**3 beta h**4 / 96,

and E(h) <= eps gives h <= (96 eps / ((4 pi)**3 beta))**(1/4); with n = 1/h samples per stroke

    n_min = ceil(((4 pi)**3 beta / (96 eps))**(1/4)),   and at least NYQUIST_MINIMUM = 5,

because at 4 samples per stroke or fewer the second harmonic (2 cycles per stroke) is at or
beyond the Nyquist limit and the samples no longer see the surge oscillation at all.

beta comes from the model for the segment's own M, A, Re_f and constants (one stroke of
solve_ivp at tight tolerance): of the flight branches for St, of the linear mode of departure
from rest (v_x' -> 0, where the relative oscillation is largest) for tau'. The tolerances:
eps = STROUHAL_TOLERANCE = 2e-3 on U' (twice the settle tolerance: a settled state's scatter
stays below what settling calls noise, and St is good to well within 1 %), and
eps = TAU_TOLERANCE = 1e-2 on each U'_k in the tau' fit (a slope over many half strokes; tau'
within 2 %). Examples (paper constants): M = A = 1, Re_f = 1e4: beta = 0.036 in flight -> 5
samples per stroke for St, beta = 0.20 near rest -> 5 for tau'; M = 0.1: beta = 0.34 -> 8 for St.
The bound is conservative (measured errors are about 4 times smaller).

Gaps are compared with a relative tolerance (GAP_TOLERANCE): stamps on a regular grid of
period h, converted to t' in floating point, must never count as longer than h.
"""
import dataclasses
import functools
import math

import numpy as np

#: At or below 4 samples per stroke the surge oscillation (2 cycles per stroke) aliases.
NYQUIST_MINIMUM = 5
#: Largest relative error of a half-stroke average U'_k allowed where St is measured.
STROUHAL_TOLERANCE = 2e-3
#: Largest relative error of a half-stroke average allowed in the tau' fit.
TAU_TOLERANCE = 1e-2
#: Two sample intervals (or an interval and a limit) differ only beyond this relative amount.
GAP_TOLERANCE = 1e-6


def minimum_samples_per_stroke(beta, tolerance):
    """The fewest samples per stroke that keep U'_k within ``tolerance`` (module docstring).

    Parameters
    ----------
    beta : float
        Relative surge amplitude B/|U'| of v_x' (dimensionless).
    tolerance : float
        Allowed relative error of one half-stroke average U'_k.

    Returns
    -------
    int
        ``max(NYQUIST_MINIMUM, ceil(((4 pi)^3 beta / (96 tolerance))^(1/4)))``.
    """
    if not (math.isfinite(beta) and beta > 0):
        return NYQUIST_MINIMUM
    needed = ((4.0 * math.pi) ** 3 * beta / (96.0 * tolerance)) ** 0.25
    return max(NYQUIST_MINIMUM, math.ceil(needed * (1.0 - GAP_TOLERANCE)))


def _oscillation_ratio(mass, amplitude, re_f, constants, v0, strokes):
    """beta = half the peak-to-peak of v_x' over the last stroke, over |mean v_x'|."""
    from flapping_ros.model.integrate import reference_run

    run = reference_run(mass, amplitude, re_f, float(strokes), v0=v0, constants=constants,
                        dense_output=True)
    t = np.linspace(strokes - 1.0, float(strokes), 801)
    v = run.sol(t)[1]
    mean = abs(float(np.mean(v)))
    return float((v.max() - v.min()) / 2.0 / mean) if mean > 0 else math.inf


@functools.lru_cache(maxsize=256)
def surge_ratios(mass, amplitude, re_f, constants, branch_speeds):
    """(beta near rest, largest beta of the flight branches) for one parameter set.

    Parameters
    ----------
    mass, amplitude, re_f : float
        M, A, Re_f (paper section 2.2).
    constants : AeroConstants
        The nine aerodynamic constants.
    branch_speeds : tuple of float
        v_x' at a stroke start of each flight branch (return_map.flight_branches).
    """
    linear = _oscillation_ratio(mass, amplitude, re_f, constants, 1e-9, 1)
    flight = [_oscillation_ratio(mass, amplitude, re_f, constants, speed, 1)
              for speed in branch_speeds if speed > 0]
    return linear, max(flight) if flight else linear


@dataclasses.dataclass(frozen=True)
class SamplingVerdict:
    """Samples per stroke of a segment against what the half-stroke method needs."""

    samples_per_stroke: float   # nominal (publish grid, or the median gap)
    needed_strouhal: int        # minimum for St (and the terminal state)
    needed_tau: int             # minimum for the tau' fit

    @property
    def enough_for_strouhal(self):
        return self.samples_per_stroke * (1.0 + GAP_TOLERANCE) >= self.needed_strouhal

    @property
    def enough_for_tau(self):
        return self.samples_per_stroke * (1.0 + GAP_TOLERANCE) >= self.needed_tau

    def note(self, needed):
        """The one-line statement of undersampling."""
        return (f'undersampled: {self.samples_per_stroke:.3g} samples per stroke, '
                f'need {needed}')


def judge_sampling(samples_per_stroke, beta_linear, beta_flight, can_fly=True):
    """A SamplingVerdict from the nominal samples per stroke and the surge ratios.

    ``can_fly`` False (the model has no stable flight branch for these parameters): the only
    terminal state is stationary, and telling it needs no more than the tau' fit does (a decay
    of |U'| to nothing, not a value of U'), so the St minimum is the tau' one.
    """
    needed_tau = minimum_samples_per_stroke(beta_linear, TAU_TOLERANCE)
    needed_st = (minimum_samples_per_stroke(beta_flight, STROUHAL_TOLERANCE) if can_fly
                 else needed_tau)
    return SamplingVerdict(float(samples_per_stroke), needed_st, needed_tau)


def nominal_samples_per_stroke(t_prime):
    """Samples per stroke as recorded: 1 / the median interval between samples in t'.

    The median, so that holes (skipped stamps) do not lower it; the recorded data, not
    publish_rate_hz, because older rigs took that rate in wall time, not simulation time.
    """
    gaps = np.diff(np.asarray(t_prime, dtype=float))
    gaps = gaps[gaps > 0]
    return 1.0 / float(np.median(gaps)) if len(gaps) else 0.0


__all__ = ['GAP_TOLERANCE', 'NYQUIST_MINIMUM', 'STROUHAL_TOLERANCE', 'SamplingVerdict',
           'TAU_TOLERANCE', 'judge_sampling', 'minimum_samples_per_stroke',
           'nominal_samples_per_stroke', 'surge_ratios']
