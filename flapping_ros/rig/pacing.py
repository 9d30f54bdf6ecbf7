"""Pacing the live rig against the wall clock (no ROS).

The rig's simulation time must track wall time x real-time factor without drift, whatever the
publish rate and timer jitter. :class:`RealTimeSchedule` says, for a wall-clock instant, which
physics step the rig should have reached: it is computed from an anchor (wall time, step
count), never accumulated tick by tick. The anchor moves only when the real-time factor
changes, on resume after a pause, and when the rig has fallen too far behind.

When the machine cannot keep up, the node does at most a time budget's worth of steps per tick
and carries the rest over (the backlog, reported as ``lag``); a stall of up to
:data:`CATCH_UP_LIMIT` is caught up exactly, every missed publish tick run in order. A backlog
longer than ``max_lag`` (= CATCH_UP_LIMIT) seconds of wall time is given up: the anchor moves to
the present, the dropped simulation time is counted and reported, and simulation time runs on
from there at wall x RTF (the rig's clock stood still for the dropped stretch, as in a pause: no
stamp is skipped). Nothing slows down silently.
"""

import dataclasses
import time

from flapping_ros.rig.diagnostics import KeepingUpWindow

#: Largest backlog [s of wall time] that is caught up rather than dropped (the node's
#: ``catch_up_limit``). The node's stream history depth is sized from it (see sim_node).
CATCH_UP_LIMIT = 1.0


class RealTimeSchedule:
    """Maps wall-clock time [s] to the step count the rig should be at.

    ``steps_per_sim_second`` = f / dt (physics steps per simulated second).
    """

    def __init__(self, steps_per_sim_second, real_time_factor, wall, steps=0,
                 max_lag=CATCH_UP_LIMIT):
        self.steps_per_sim_second = float(steps_per_sim_second)
        self.real_time_factor = float(real_time_factor)
        self.max_lag = float(max_lag)
        self.dropped_steps = 0
        self.anchor(wall, steps)

    def anchor(self, wall, steps):
        """From now on, step ``steps`` is due at wall time ``wall``."""
        self._wall0, self._steps0 = float(wall), int(steps)

    @property
    def anchor_point(self):
        """(wall time [s], step count) of the current anchor."""
        return self._wall0, self._steps0

    def set_real_time_factor(self, real_time_factor, wall, steps):
        """Change the pace; the rig continues from its current step (no jump)."""
        self.real_time_factor = float(real_time_factor)
        self.anchor(wall, steps)

    @property
    def steps_per_wall_second(self):
        return self.steps_per_sim_second * self.real_time_factor

    def due(self, wall):
        """The step count due at wall time ``wall`` (floor; never before the anchor)."""
        elapsed = max(0.0, float(wall) - self._wall0)
        return self._steps0 + int(elapsed * self.steps_per_wall_second + 1e-6)

    def lag(self, wall, steps):
        """Backlog at wall time ``wall`` when the rig is at ``steps`` [s of wall time]."""
        return max(0, self.due(wall) - steps) / self.steps_per_wall_second

    def settle(self, wall, steps):
        """After a tick: drop a backlog beyond ``max_lag``; returns the dropped steps (or 0)."""
        behind = self.due(wall) - steps
        if behind / self.steps_per_wall_second <= self.max_lag:
            return 0
        return self.drop(wall, steps)

    def drop(self, wall, steps):
        """Give up the backlog: step ``steps`` is due at ``wall`` from now on; returns the
        dropped steps (counted in :attr:`dropped_steps`)."""
        behind = max(0, self.due(wall) - steps)
        self.dropped_steps += behind
        self.anchor(wall, steps)
        return behind


class TickGrid:
    """The publish ticks: deadlines on a grid of publish periods from an origin [s wall].

    Tick ``k`` is due at ``origin + k * period``. The grid restarts with the time base
    (:meth:`restart`); a change of the publish rate continues from the last tick run, so no
    tick is run twice and none is invented in the past.
    """

    __slots__ = ('origin', 'k', 'period')

    def __init__(self, origin, period):
        self.origin, self.k, self.period = float(origin), 0, float(period)

    def restart(self, origin):
        """Tick 0 is due at ``origin`` (it publishes the current state if that is new)."""
        self.origin, self.k = float(origin), 0

    def set_period(self, period):
        """A new publish period [s]; the grid goes on from the last tick run."""
        if period == self.period:
            return
        if self.k > 0:
            self.origin += (self.k - 1) * self.period
            self.k = 1
        self.period = float(period)

    @property
    def deadline(self):
        """When the next tick is due [s wall]."""
        return self.origin + self.k * self.period

    def skip_to(self, wall):
        """Skip every tick due by ``wall`` (while paused: no ticks)."""
        self.k = int((wall - self.origin) / self.period) + 1


#: Share of each publish period the physics may use; the rest is for publishing and services.
STEP_BUDGET_FRACTION = 0.85


@dataclasses.dataclass(frozen=True)
class Tick:
    """What one call of :meth:`Pacer.tick` did.

    ``sample``: the state to publish now (a PlateSample) or None; ``events``: the RigEvents
    that took effect on the way; ``dropped``: (lag [s wall], stamp [ns], steps) of a backlog
    given up, or None; ``deadline``: the tick's deadline [s wall]; ``wait``: how long until it
    is due [s] (0: go on at once).
    """

    sample: object
    events: tuple
    dropped: tuple | None
    deadline: float
    wait: float


class Pacer:
    """The pacing loop's decisions, ROS-free: which physics step each publish tick reaches,
    what it publishes, and when a backlog is given up (see the module docstring).

    Ticks lie on a :class:`TickGrid` of publish periods from the time base's anchor; tick k
    advances the physics to the step due at its deadline (not at the moment the thread woke
    up), so with an integer number of steps per tick the stamps are exactly evenly spaced. A
    late tick is run as soon as possible, then the next, back to back, until the rig is on time
    again; each publishes its state. At most a step budget (:data:`STEP_BUDGET_FRACTION` of a
    period, from the measured cost of a step) is done per call; a tick whose step is not
    reached yet is continued by the next call, and nothing is published before.

    Parameters
    ----------
    rig : LiveRig
        The physics (its ``effective`` settings give the publish rate).
    wall : float
        Now [s, monotonic]: the time base starts here at the rig's current step.
    step_cost : float
        Wall time of one physics step on this machine [s] (refined while running).
    clock : callable
        The wall clock [s] read after the physics of a tick (its backlog then is noted).
    """

    def __init__(self, rig, wall, step_cost, clock=time.monotonic):
        settings = rig.effective
        self.rig = rig
        self._clock = clock
        self.schedule = RealTimeSchedule(settings.frequency / settings.dt,
                                         settings.real_time_factor, wall, rig.steps)
        self.grid = TickGrid(wall, 1.0 / settings.publish_rate_hz)
        self.window = KeepingUpWindow(wall, rig.steps)
        self.step_cost = float(step_cost)
        self.published_steps = -1          # the step of the last state handed out to publish

    def reanchor(self, wall, new_window=True):
        """The time base restarts at ``wall`` from the current step; the tick grid restarts
        there too, its tick 0 publishing the current state if it is new."""
        self.schedule.anchor(wall, self.rig.steps)
        self.grid.restart(wall)
        if new_window:
            self.window = KeepingUpWindow(wall, self.rig.steps)

    def new_window(self, wall):
        """Open a new :class:`KeepingUpWindow` (after a diagnostics report); returns the old."""
        old, self.window = self.window, KeepingUpWindow(wall, self.rig.steps)
        return old

    def tick(self, wall, paused=False):
        """One step of the pacing loop at wall time ``wall`` [s]; returns a :class:`Tick`."""
        rig, schedule, grid, window = self.rig, self.schedule, self.grid, self.window
        sample, events, dropped = None, (), None
        period = 1.0 / rig.effective.publish_rate_hz
        grid.set_period(period)   # (a new rate: on from the last tick run)
        deadline = grid.deadline
        if deadline <= wall and paused:   # no ticks while paused
            grid.skip_to(wall)
        elif deadline <= wall:
            window.late = max(window.late, wall - deadline)
            lag = schedule.lag(wall, rig.steps)
            if lag > schedule.max_lag:
                dropped = (lag, rig.stamp_ns(), schedule.drop(wall, rig.steps))
                self.reanchor(wall, new_window=False)
                window.dropped += dropped[2]
                window.note(lag)
            else:
                target = schedule.due(deadline)
                todo = target - rig.steps
                if todo > 0:
                    budget = max(1, int(STEP_BUDGET_FRACTION * period / self.step_cost))
                    n = min(todo, budget)
                    started = time.perf_counter()
                    events = tuple(rig.advance(n))
                    if n >= 8:
                        cost = (time.perf_counter() - started) / n
                        self.step_cost = 0.8 * self.step_cost + 0.2 * cost
                if rig.steps >= target:
                    grid.k += 1
                    if rig.steps > self.published_steps:
                        sample = rig.sample()
                        self.published_steps = rig.steps
                        window.published += 1
                window.note(schedule.lag(self._clock(), rig.steps))
        return Tick(sample, events, dropped, deadline, 0.0 if deadline <= wall else deadline - wall)
