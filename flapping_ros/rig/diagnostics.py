"""What the live rig reports in its diagnostics: key/values, level and message (no ROS).

The node publishes one ``diagnostic_msgs/DiagnosticStatus`` per diagnostics tick on the
absolute topic :data:`DIAGNOSTICS_TOPIC` (where diagnostic_aggregator and rqt_robot_monitor
read). Every reader tells the rigs apart by ``hardware_id`` = the node's full name (contract:
:func:`status_name`, :func:`hardware_id`), never by the topic's namespace. This module holds
the ROS-free part: the pace bookkeeping between two reports (:class:`KeepingUpWindow`), the
snapshot the node takes under its lock (:class:`RigReport`) and what it turns into
(:func:`rig_status`).
"""
import dataclasses
import math

#: The topic of the rig's diagnostics: absolute, as ROS diagnostics tools expect.
DIAGNOSTICS_TOPIC = '/diagnostics'
#: The rig's status name ends in this (``'/rig2/flapping_sim: rig'``).
STATUS_SUFFIX = ': rig'
#: Levels of diagnostic_msgs/DiagnosticStatus (its constants are bytes; these are their values).
OK, WARN = 0, 1
#: The key of the rig's count of publish-grid stamps it never published (recorder, analyze).
MISSING_STAMPS_KEY = 'missing_stamps'


def status_name(node_name):
    """The rig's status name for a node full name (``'/rig2/flapping_sim'``)."""
    return f'{node_name}{STATUS_SUFFIX}'


def hardware_id(node_name):
    """The rig's ``hardware_id``: the node's full name (readers associate by it)."""
    return node_name


def rig_of_status(name, hardware):
    """The node full name a diagnostics status belongs to, or None if it is not a rig's.

    Parameters
    ----------
    name, hardware : str
        The status's ``name`` and ``hardware_id``.

    Returns
    -------
    str or None
        ``hardware`` for a rig status (name ending in ``': rig'``); for a status of an old rig
        without a hardware_id, the name without its suffix.
    """
    if not name.endswith(STATUS_SUFFIX):
        return None
    return hardware or name[:-len(STATUS_SUFFIX)]


def format_value(value):
    """A diagnostics value as text: ``true``/``false``, ``repr`` of a float, else ``str``."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    return str(value)


class KeepingUpWindow:
    """Pace bookkeeping between two diagnostics reports (wall times in s of ``monotonic``).

    ``max_lag`` the largest backlog seen [s], ``dropped`` the physics steps given up,
    ``skipped`` the states that could not be published, ``published`` the states published,
    ``late`` the largest delay of a tick after its deadline [s], ``busy`` the wall time spent
    publishing [s].
    """

    __slots__ = ('wall', 'steps', 'max_lag', 'dropped', 'skipped', 'published', 'late', 'busy')

    def __init__(self, wall, steps):
        self.wall, self.steps, self.max_lag, self.dropped = wall, steps, 0.0, 0
        self.skipped, self.published, self.late, self.busy = 0, 0, 0.0, 0.0

    def publish_rate(self, wall):
        """States published per wall second since the window opened [Hz] (NaN at once)."""
        elapsed = wall - self.wall
        return self.published / elapsed if elapsed > 0 else math.nan

    def note(self, lag):
        """Remember a backlog [s]."""
        self.max_lag = max(self.max_lag, lag)

    def real_time_factor(self, wall, steps, steps_per_sim_second):
        """Simulated seconds per wall second since the window opened (NaN at once)."""
        elapsed = wall - self.wall
        return (steps - self.steps) / steps_per_sim_second / elapsed if elapsed > 0 else math.nan

    def keeping_up(self, lag, period, paused=False):
        """Nothing dropped or skipped since the window opened and (almost) no backlog left
        now (while paused: nothing skipped).

        A stall that was caught up does not count; ``max_lag`` reports it.

        Parameters
        ----------
        lag : float
            Backlog now [s of wall time].
        period : float
            Publish period [s]; a backlog up to max(5 periods, 50 ms) counts as on time.
        paused : bool
            The rig is paused (no backlog can build up).
        """
        if self.dropped or self.skipped:
            return False
        return paused or lag <= max(5.0 * period, 0.05)


@dataclasses.dataclass(frozen=True)
class RigReport:
    """What the node measured for one diagnostics report (taken under its lock).

    Times in s (simulation time unless named wall), rates in Hz, speeds in chords per period.
    """

    settings: object          # the SimSettings in force
    sample: object            # the PlateSample now
    attack_angle: float       # [rad]
    reynolds: float           # instantaneous Reynolds number [-]
    stroke_count: int
    mean_speed: float         # stroke-averaged U' (NaN during the first stroke)
    strouhal: float           # St = 2A/U' of the last complete stroke
    achieved_real_time_factor: float
    achieved_publish_rate_hz: float
    max_tick_delay: float     # [s wall]
    mean_tick_time: float     # [s wall]
    keeping_up: bool
    lag: float                # [s wall]
    max_lag: float            # [s wall]
    window_dropped_sim_time: float   # dropped since the last report
    dropped_sim_time: float          # dropped since start
    catch_up_limit: float     # [s wall]
    missing_stamps: int       # states never published since start
    last_gap: tuple | None    # (from or None, to) [ns] of the last stretch of missing stamps
    paused: bool
    amplitude_pending: float | None
    reset_pending: bool
    resets: int
    anchor_sim_time: float
    anchor_wall_time: float   # [UNIX s]
    started_at: float         # [UNIX s] (which of two twins started first)
    conflict: str | None      # another rig found in the graph, or None


@dataclasses.dataclass(frozen=True)
class RigStatus:
    """One diagnostics status, ROS-free: level (:data:`OK`, :data:`WARN`), message, values."""

    name: str
    hardware_id: str
    level: int
    message: str
    values: tuple             # ((key, text), ...)


def _gap_seconds(nanoseconds):
    return 'none' if nanoseconds is None else nanoseconds * 1e-9


def report_values(report):
    """The key/values of a :class:`RigReport`, in the order they are published (dict)."""
    settings, sample, gap = report.settings, report.sample, report.last_gap
    return {
        're_f': settings.re_f, 'amplitude': settings.amplitude,
        'mass': settings.mass, 'force_noise_std': settings.force_noise_std,
        'force_bias': settings.force_bias, 'noise_seed': int(settings.noise_seed),
        'attack_angle': report.attack_angle,
        'attack_angle_deg': math.degrees(report.attack_angle), 'reynolds': report.reynolds,
        'stroke_count': report.stroke_count,
        'stroke_averaged_speed': report.mean_speed,
        'stroke_averaged_speed_m_s': report.mean_speed * settings.rig.speed_scale,
        'strouhal': report.strouhal, 'sim_time': sample.stamp_ns * 1e-9, 'steps': sample.steps,
        'real_time_factor': settings.real_time_factor,
        'achieved_real_time_factor': report.achieved_real_time_factor,
        'publish_rate_hz': settings.publish_rate_hz,
        'achieved_publish_rate_hz': report.achieved_publish_rate_hz,
        'max_tick_delay': report.max_tick_delay, 'mean_tick_time': report.mean_tick_time,
        'keeping_up': report.keeping_up, 'lag': report.lag, 'max_lag': report.max_lag,
        'dropped_sim_time': report.dropped_sim_time, 'catch_up_limit': report.catch_up_limit,
        MISSING_STAMPS_KEY: report.missing_stamps,
        'last_gap_from': 'none' if gap is None else _gap_seconds(gap[0]),
        'last_gap_to': 'none' if gap is None else gap[1] * 1e-9,
        'paused': report.paused,
        'amplitude_pending': ('none' if report.amplitude_pending is None
                              else report.amplitude_pending),
        'reset_pending': report.reset_pending, 'resets': report.resets,
        'anchor_sim_time': report.anchor_sim_time,
        'anchor_wall_time': report.anchor_wall_time,
        'started_at': report.started_at,
    }


def report_level(report):
    """(level, message) of a :class:`RigReport`: WARN when not keeping up or in conflict."""
    settings, mean_speed = report.settings, report.mean_speed
    if not report.keeping_up:
        level = WARN
        message = (f'not keeping up: real_time_factor {settings.real_time_factor:g} '
                   f'requested, {report.achieved_real_time_factor:.3g} achieved')
        if report.window_dropped_sim_time:
            message += (f'; {report.window_dropped_sim_time:.6g} s of simulation time dropped '
                        f'(backlog beyond catch_up_limit {report.catch_up_limit:g} s)')
        if report.missing_stamps:
            message += f'; {report.missing_stamps} stamps missing since start'
    elif report.paused:
        level, message = OK, 'paused'
    else:
        level = OK
        if math.isnan(mean_speed):
            message = 'first stroke'
        elif abs(mean_speed) <= 1e-3 * settings.amplitude:
            message = f"stationary (U' = {mean_speed:.3g})"
        else:
            message = f'moving, St {report.strouhal:.4g}'
    if report.conflict:
        level, message = WARN, f'{report.conflict}; {message}'
    return level, message


def rig_status(node_name, report):
    """The :class:`RigStatus` of a rig (node full name) for one report."""
    level, message = report_level(report)
    values = tuple((key, format_value(value)) for key, value in report_values(report).items())
    return RigStatus(status_name(node_name), hardware_id(node_name), level, message, values)
