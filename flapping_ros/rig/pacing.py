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
