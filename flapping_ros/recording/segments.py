"""Segments of constant physics within one run of a recorded rig (no ROS import).

The rig's ``rig/parameters`` events (the complete parameter set, stamped with the simulation
time it took effect; events at one stamp are one combination) split a run into segments of
constant physics, each from its first recorded sample.
"""
import dataclasses

import numpy as np

from flapping_ros.model.constants import CONSTANT_SPECS
from flapping_ros.recording.traces import ParameterSet
from flapping_ros.util.errors import FlappingInputError

#: Parameters whose change starts a new segment (everything that changes the physics or the
#: conversion to dimensionless form; not real_time_factor or publishing rates).
PHYSICS_PARAMETERS = ('re_f', 'amplitude', 'mass', 'chord', 'span', 'frequency', 'density',
                      'dt') + tuple(CONSTANT_SPECS)
REQUIRED_PARAMETERS = ('re_f', 'amplitude', 'mass', 'chord', 'frequency')


@dataclasses.dataclass
class Segment:
    """A stretch of the recording with constant physics (sample index range [start, stop))."""

    index: int
    parameters: ParameterSet
    t_start: float        # [s] simulation time: the later of the change and the first sample
    t_end: float          # [s]
    start: int
    stop: int
    cause: str = 'start'  # what began it: 'start', 'parameters' (a change) or 'reset'
    took_effect: float | None = None   # [s] when the parameters took effect (event stamp)
    start_recorded: bool = True        # the recording holds the segment from its beginning


def split_segments(trace):
    """Segments of constant physical parameters.

    A new segment begins where an event changes a physical parameter, or where an event
    repeats the complete parameter set unchanged: the rig publishes its parameters only when
    something takes effect, and with nothing changed that is a reset (~/reset: x' = 0,
    v_x' = initial_speed at a stroke start). Events that change only pacing or output
    (real_time_factor, rates, initial_speed before a reset) continue the segment. Events at one
    stamp are one combination (traces merges them). A segment starts at the first recorded
    sample if the recording began later (a late-joining recorder); segments without samples
    are left out.
    """
    if not trace.parameters:
        raise FlappingInputError(
            f'rig {trace.namespace}: no rig/parameters message was recorded, so M, A and '
            'Re_f are unknown; start the recorder before (or with) the rig')
    for name in REQUIRED_PARAMETERS:
        if name not in trace.parameters[0].values:
            raise FlappingInputError(
                f'rig {trace.namespace}: rig/parameters lacks {name!r}; the bag was not '
                'recorded from the flapping_ros rig')
    changes, causes = [], []
    previous = None
    for event in trace.parameters:
        if previous is None:
            changes.append(event)
            causes.append('start')
        elif event.physics_key() != previous.physics_key():
            changes.append(event)
            causes.append('parameters')
        elif event.values == previous.values and event.stamp > previous.stamp:
            changes.append(event)
            causes.append('reset')
        previous = event
    segments = []
    time = trace.time
    end_time = time[-1] if len(time) else changes[-1].stamp
    for i, event in enumerate(changes):
        last = i + 1 == len(changes)
        t_end = end_time if last else changes[i + 1].stamp
        start = int(np.searchsorted(time, event.stamp, side='left'))
        stop = len(time) if last else int(np.searchsorted(time, t_end, side='left'))
        if stop - start < 2:
            continue
        t_start = max(event.stamp, float(time[start]))
        t_end = min(t_end, float(time[stop - 1])) if last else t_end
        # Recorded from its beginning: a sample before the change, or the first one within
        # one and a half sample intervals of it (the publish grid need not hit the stamp).
        recorded = start > 0 or (time[start] - event.stamp
                                 <= 1.5 * (time[start + 1] - time[start]))
        segments.append(Segment(len(segments) + 1, event, t_start, t_end, start, stop,
                                causes[i], event.stamp, bool(recorded)))
    return segments

