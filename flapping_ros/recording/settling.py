"""Whether and where a recorded segment settled: its terminal state (no ROS import).

Settled when the last half-stroke averages agree and a geometric extrapolation of their
approach leaves less than SETTLE_TOLERANCE to go; then St = 2A/|U'| and Re_U = Re_f |U'|/A
(paper section 3), or stationary when U' has decayed to nothing. Not settled: no St (the last
value as last_strouhal).
"""
import dataclasses
import math

import numpy as np

#: A flight state is settled when less than this relative change in U' is left.
SETTLE_TOLERANCE = 1e-3
#: Relative change per half stroke below which a flight state counts as settled whatever the
#: trend (sampling and interpolation noise is of this order; even a slow approach with
#: multiplier 0.99 per half stroke would leave less than SETTLE_TOLERANCE to go).
NOISE_FLOOR = 1e-5
#: Half strokes compared to decide whether the state settled.
SETTLE_WINDOW = 8
#: Stationary: |U'| below this fraction of the mean heave speed 4A and not growing (the plate
#: flaps in place; a decaying speed this small only keeps decaying, exponentially).
STATIONARY_FRACTION = 1e-4
#: The last SETTLE_WINDOW measured half strokes must lie within this many of the segment's last.
END_WINDOW = 2 * 8


@dataclasses.dataclass
class Terminal:
    """The state at the end of a segment.

    ``strouhal`` and ``re_u`` are given only for a settled state; a segment that did not settle
    keeps its last value as ``last_strouhal`` / ``last_re_u`` with ``change_per_stroke``.
    """

    state: str                 # 'flight', 'stationary', 'not settled' or 'undersampled'
    settled: bool
    mean_speed: float | None   # U' over the last stroke (|.|), settled only
    strouhal: float | None     # 2A/U' (inf when stationary), settled only
    re_u: float | None         # Re_f U'/A, settled only
    note: str = ''
    last_mean_speed: float | None = None   # the last |U'| measured, whatever the state
    last_strouhal: float | None = None
    last_re_u: float | None = None
    change_per_stroke: float | None = None  # relative change of U' per stroke at the end


def _unsettled(note, current=None, amplitude=None, re_f=None, rate=None):
    if current is None or not current > 0:
        return Terminal('not settled', False, None, None, None, note, current, None, None, rate)
    return Terminal('not settled', False, None, None, None, note, current,
                    2.0 * amplitude / current, re_f * current / amplitude, rate)


def terminal_state_of(mean_speed, amplitude, re_f, strokes):
    """Whether and where the segment settled, from its last half-stroke averages.

    Flight is settled when the last SETTLE_WINDOW averages agree to NOISE_FLOOR; or, if they
    still move in one direction, when a geometric extrapolation of their approach (ratio of
    successive changes from a log-linear fit) leaves less than SETTLE_TOLERANCE to go; or, if
    they scatter without a trend (sampling noise), when they agree to 2 SETTLE_TOLERANCE.
    The averages judged must be the segment's last: all SETTLE_WINDOW of them among its last
    END_WINDOW half strokes (holes in the samples leave half strokes unmeasured).
    """
    finite = np.isfinite(mean_speed)
    speed = np.abs(mean_speed[finite])
    if len(speed) < SETTLE_WINDOW:
        gaps = int((~finite).sum())
        why = f' ({gaps} others have a boundary in a hole of the samples)' if gaps else ''
        return _unsettled(f'not settled: only {len(speed)} complete half strokes recorded'
                          f'{why}; {SETTLE_WINDOW} needed to judge')
    tail = np.isfinite(mean_speed[-END_WINDOW:])
    if tail.sum() < SETTLE_WINDOW:
        return _unsettled(
            f'not judged: {int((~tail).sum())} of the last {len(tail)} half strokes have a '
            f'boundary in a hole of the samples; fewer than {SETTLE_WINDOW} measured at the end')
    last = speed[-SETTLE_WINDOW:]
    current = float(last[-2:].mean())
    steps = np.diff(last)
    rate = 2.0 * abs(float(np.mean(steps[-2:]))) / current if current > 0 else None
    if current < STATIONARY_FRACTION * 4.0 * amplitude:
        if last[-1] <= last[0]:
            return Terminal('stationary', True, 0.0, math.inf, 0.0,
                            f"stationary: |U'| = {current:.2g}, decaying", current,
                            math.inf, 0.0, rate)
        return _unsettled(f"not settled: |U'| = {current:.2g}, still growing from rest "
                          '(taking off)', current, amplitude, re_f, rate)
    spread = float((last.max() - last.min()) / current)
    monotone = bool(np.all(steps > 0) or np.all(steps < 0))
    if spread < NOISE_FLOOR:
        settled = True
    elif monotone:
        ratio = math.exp(np.polyfit(np.arange(len(steps)), np.log(np.abs(steps)), 1)[0])
        remaining = abs(steps[-1]) * ratio / (1.0 - ratio) if ratio < 1.0 else math.inf
        settled = spread < 10 * SETTLE_TOLERANCE and remaining / current < SETTLE_TOLERANCE
    else:
        settled = spread < 2 * SETTLE_TOLERANCE
    if settled:
        st, re_u = 2.0 * amplitude / current, re_f * current / amplitude
        return Terminal('flight', True, current, st, re_u, 'settled', current, st, re_u, rate)
    return _unsettled(f"not settled: U' still changing by {100 * rate:.2g}% per stroke at the "
                      f'end (after {strokes:.0f} recorded strokes); no St (last value in '
                      'last_strouhal)', current, amplitude, re_f, rate)

