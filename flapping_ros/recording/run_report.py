"""One line of facts per run of a rig: who, when, and the publish stamps missing (no ROS).

Two independent counts of stamps missing from the rig's publish grid (period 1/publish_rate_hz
of simulation time, from rig/parameters):

* the rig's own: ``missing_stamps`` in its diagnostics (total since the node started; older
  rigs do not publish it, and then nothing is said);
* the analysis's: gaps between consecutive recorded odom stamps longer than 1.5 periods
  (:func:`grid_count`). A pause stops simulation time and leaves no gap.

They are compared over the same stretch, from the first to the last recorded diagnostics
message of the run (a skipped stretch is counted by the diagnostics message published right
after it); if they differ, the run's ``missing_agree`` is False and analyze says so loudly.
"""
import dataclasses

import numpy as np


@dataclasses.dataclass
class RunResult:
    """Facts about one run (SI units, simulation time)."""

    rig: str
    run: int
    node: str | None
    label: str
    cause: str                      # 'first', 'restart', 'new publisher'
    first_wall_ns: int | None
    publisher_gid: str | None
    time_from_s: float
    time_to_s: float
    samples: int
    rig_missing_stamps: int | None        # last recorded diagnostics value (since node start)
    rig_missing_in_window: int | None     # its increase between first and last diagnostics
    analysis_missing_stamps: int | None   # counted on the grid over the whole run
    analysis_missing_in_window: int | None
    window_s: tuple | None                # (from, to) stamps of the compared stretch
    holes: list                           # (last stamp before, first after) [s]
    missing_agree: bool | None            # None when one of the counts is unknown
    notes: list
    grid_note: str = ''                   # why analyze could not count, if it could not

    def as_dict(self):
        return dataclasses.asdict(self)


def _int(text):
    try:
        return int(float(text))
    except (TypeError, ValueError):
        return None


def _period_at(trace, stamps):
    """Publish period [s] in force at each stamp (None where publish_rate_hz is unknown)."""
    changes = [(p.stamp, p.values.get('publish_rate_hz')) for p in trace.parameters]
    times = np.array([c[0] for c in changes])
    index = np.clip(np.searchsorted(times, stamps, side='right') - 1, 0, len(changes) - 1)
    rates = [changes[i][1] for i in index]
    return [1.0 / float(r) if r else None for r in rates]


def grid_count(trace):
    """(missing, holes, why not) on the run's publish grid, or (None, []) if the grid is unknown.

    A gap across a change of publish_rate_hz is judged with the longer of the two periods.
    Unknown: no publish_rate_hz recorded, or the stamps are not on its grid (older rigs).
    """
    t = trace.time
    if len(t) < 2 or not trace.parameters:
        return None, [], 'fewer than two samples'
    before = _period_at(trace, t[:-1])
    after = _period_at(trace, t[1:])
    if any(p is None for p in before) or any(p is None for p in after):
        return None, [], 'no publish_rate_hz in rig/parameters'
    period = np.maximum(np.array(before), np.array(after))
    gaps = np.diff(t) / period
    # Older rigs paced publish_rate_hz in wall time: then the stamps are not on that grid and
    # nothing can be counted (the median interval, robust to holes, tells).
    if not abs(float(np.median(gaps)) - 1.0) < 0.01:
        return None, [], (f'the stamps are {float(np.median(gaps)):.4g} publish periods apart, '
                          'not on the 1/publish_rate_hz grid of simulation time (an older rig)')
    missing, holes = 0, []
    for i in np.nonzero(gaps > 1.5)[0]:
        missing += int(round(gaps[i])) - 1
        holes.append((float(t[i]), float(t[i + 1])))
    return missing, holes, ''


def run_result(trace):
    """The RunResult of one RunTrace (one run)."""
    missing, holes, why = grid_count(trace)
    counts = [(s, _int(v.get('missing_stamps'))) for s, v in trace.diagnostics]
    counts = [(s, n) for s, n in counts if n is not None]
    rig_total = rig_window = ours_window = window = agree = None
    if counts:
        rig_total = counts[-1][1]
        window = (counts[0][0], counts[-1][0])
        rig_window = counts[-1][1] - counts[0][1]
        if missing is not None:
            ours_window = sum(_holes_missing(trace, h) for h in holes
                              if window[0] < h[1] <= window[1] + 1e-9)
            agree = ours_window == rig_window
    return RunResult(trace.namespace, trace.run, trace.node, trace.label, trace.cause,
                     trace.first_wall_ns, trace.publisher_gid, float(trace.time[0]),
                     float(trace.time[-1]), int(len(trace.time)), rig_total, rig_window,
                     missing, ours_window, window, holes, agree, list(trace.notes), why)


def _holes_missing(trace, hole):
    t0, t1 = hole
    before, after = _period_at(trace, np.array([t0, t1]))
    return int(round((t1 - t0) / max(before, after))) - 1


__all__ = ['RunResult', 'grid_count', 'run_result']
