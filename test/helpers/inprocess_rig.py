"""Recordings of the rig's physics built in this process, fast, for the analysis tests.

:class:`InProcessRig` drives the ROS-free :class:`flapping_ros.rig.engine.LiveRig` the way
``sim_node`` does (parameter changes through ``request``, resets at the next stroke start, an
event on rig/parameters for everything that takes effect, samples on a publish grid of
1/publish_rate_hz of simulation time, skipped stamps counted in diagnostics as ``missing_stamps``)
and writes what the rig would publish as real ROS messages (rclpy.serialization) into a bag with
:class:`flapping_ros.bag.writer.BagWriter`, with log times from a model wall clock.

It also keeps the truth the analysis never sees: every stretch of constant physics with the
rig's own v_x' at its first stroke start (the initial condition of the return map), the stamps
really skipped, and what was published.
"""
import dataclasses

from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.writer import BagWriter
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.settings import SimSettings
from flapping_ros.ros.message_definitions import message_definition

EPOCH_NS = 1_700_000_000_000_000_000
QOS = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
       'deadline': {'sec': 9223372036, 'nsec': 854775807},
       'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
       'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
       'avoid_ros_namespace_conventions': False}
TOPICS = (('odom', 'nav_msgs/msg/Odometry'),
          ('rig/parameters', 'rcl_interfaces/msg/ParameterEvent'))
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
#: Where the rig publishes its diagnostics now (absolute, every rig's) ...
DIAGNOSTICS_TOPIC = '/diagnostics'


@dataclasses.dataclass
class Stretch:
    """Constant physics from ``start_s`` (simulation time) on: the truth of one segment."""

    run: int
    start_s: float
    mass: float
    amplitude: float
    re_f: float
    cause: str                       # 'start', 'parameters', 'reset'
    v_at_stroke_start: float | None = None   # rig's v_x' at its first stroke start
    end_s: float | None = None
    samples: int = 0                 # published (and recorded) samples inside it


def legacy_diagnostics_topic(namespace):
    """... and where it published them before: relative, ``<namespace>/diagnostics``."""
    return f'{namespace}/diagnostics'


def add_rig_topics(writer, namespace='', diagnostics=DIAGNOSTICS_TOPIC):
    """Add one rig's odom and rig/parameters topics (in ``namespace``) and the diagnostics
    topic (if the bag does not have it yet)."""
    topics = [(f'{namespace}/{suffix}', type_name) for suffix, type_name in TOPICS]
    for name, type_name in topics + [(diagnostics, DIAGNOSTICS_TYPE)]:
        if name not in writer.topics:
            encoding, text = message_definition(type_name)
            writer.add_topic(TopicInfo(name, type_name, [QOS], '', encoding, text))
    return writer


def open_bag(path, namespace='', diagnostics=DIAGNOSTICS_TOPIC):
    """A BagWriter with the rig's odom, rig/parameters and diagnostics topics."""
    return add_rig_topics(BagWriter(path), namespace, diagnostics)


def _set_stamp(stamp, ns):
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


class InProcessRig:
    """One run of the rig (one node start), publishing into ``writer`` (see module doc)."""

    def __init__(self, writer, values, wall_s=0.0, node='/flapping_sim', namespace='',
                 run=1, truth=None, diagnostics_keys=True, real_time_factor=20.0,
                 diagnostics=DIAGNOSTICS_TOPIC):
        self.writer, self.node, self.namespace, self.run = writer, node, namespace, run
        self.diagnostics_topic = diagnostics
        self.settings = SimSettings.from_mapping(values)
        self.rig = LiveRig(self.settings)
        self.wall_s = wall_s                 # model wall clock [s] at the current step
        self.rtf = real_time_factor
        self.missing = 0                     # stamps skipped (the rig's own count)
        self.diagnostics_keys = diagnostics_keys
        self.truth = truth if truth is not None else []
        self.published = 0
        self._last_diag = -1e9
        self._stretch('start')
        self._publish_parameters(self.rig.stamp_ns())

    # --- what the rig publishes ------------------------------------------------------------
    def _log_ns(self):
        return EPOCH_NS + int(round(self.wall_s * 1e9))

    def _write(self, suffix, message, extra_ns=0, topic=None):
        from rclpy.serialization import serialize_message
        log = self._log_ns() + extra_ns
        self.writer.write(topic or f'{self.namespace}/{suffix}', serialize_message(message),
                          log, log)

    def _publish_parameters(self, stamp_ns):
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.parameter import Parameter
        event = ParameterEvent(node=self.node)
        _set_stamp(event.stamp, stamp_ns)
        event.new_parameters = [Parameter(name, value=value).to_parameter_msg()
                                for name, value in self.rig.effective.as_dict().items()]
        self._write('rig/parameters', event)

    def _publish_diagnostics(self):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        values = [KeyValue(key='sim_time', value=repr(self.rig.stamp_ns() * 1e-9))]
        if self.diagnostics_keys:
            values.append(KeyValue(key='missing_stamps', value=str(self.missing)))
        status = DiagnosticStatus(name=f'{self.node}: rig', hardware_id=self.node,
                                  values=values)
        array = DiagnosticArray(status=[status])
        _set_stamp(array.header.stamp, self.rig.stamp_ns())
        self._write(None, array, extra_ns=1000, topic=self.diagnostics_topic)
        self._last_diag = self.rig.stamp_ns() * 1e-9

    def _publish_sample(self):
        from nav_msgs.msg import Odometry
        sample = self.rig.sample()
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = 'odom', 'plate'
        _set_stamp(odom.header.stamp, sample.stamp_ns)
        odom.pose.pose.orientation.w = 1.0
        odom.pose.pose.position.x, odom.pose.pose.position.z = sample.position_m
        odom.twist.twist.linear.x, odom.twist.twist.linear.z = sample.velocity_m_s
        self._write('odom', odom)
        self.published += 1
        if self.truth and self.truth[-1].run == self.run:
            self.truth[-1].samples += 1

    # --- truth ---------------------------------------------------------------------------
    def _stretch(self, cause):
        e = self.rig.effective
        now = self.rig.stamp_ns() * 1e-9
        if self.truth and self.truth[-1].run == self.run and self.truth[-1].end_s is None:
            self.truth[-1].end_s = now
        at_stroke_start = self.rig.steps % self.rig.steps_per_period == 0
        self.truth.append(Stretch(self.run, now, e.mass, e.amplitude, e.re_f, cause,
                                  self.rig.sample().vx if at_stroke_start else None))

    def _note_stroke_start(self):
        last = self.truth[-1]
        if last.run == self.run and last.v_at_stroke_start is None:
            last.v_at_stroke_start = self.rig.sample().vx

    # --- driving -------------------------------------------------------------------------
    @property
    def steps_per_publish(self):
        per = self.rig.steps_per_period / (self.settings.publish_rate_hz
                                           / self.settings.frequency)
        assert abs(per - round(per)) < 1e-9, 'publish grid must fall on steps'
        return int(round(per))

    def advance(self, periods, skip=(), lose=()):
        """Run ``periods`` flapping periods, publishing on the grid.

        ``skip``: indices of publish ticks (from here) the rig skips (and counts);
        ``lose``: ticks published but never recorded (the rig does not know).
        """
        ticks = int(round(periods * self.rig.steps_per_period / self.steps_per_publish))
        period_s = 1.0 / self.settings.publish_rate_hz
        skipped = False
        for k in range(ticks):
            # Step by step up to the tick, stopping at stroke starts for the truth.
            todo = self.steps_per_publish
            while todo > 0:
                chunk = min(todo, self.rig.steps_per_period
                            - self.rig.steps % self.rig.steps_per_period)
                events = self.rig.advance(chunk)
                todo -= chunk
                for event in events:
                    self._publish_parameters(event.stamp_ns)
                    self._stretch('reset' if event.kind == 'reset' else 'parameters')
                if self.rig.steps % self.rig.steps_per_period == 0:
                    self._note_stroke_start()
            self.wall_s += period_s / self.rtf
            if k in skip:
                self.missing += 1
                skipped = True
                continue
            if k not in lose:
                self._publish_sample()
            if skipped or self.rig.stamp_ns() * 1e-9 - self._last_diag >= 1.0:
                self._publish_diagnostics()    # at once after skipped stamps (contract)
                skipped = False

    def set(self, **changes):
        """A set_parameters call: one event for everything that takes effect at once."""
        self.settings = self.settings.replace(**changes)
        if self.rig.request(self.settings):
            self._publish_parameters(self.rig.stamp_ns())
            if any(n in changes for n in ('re_f', 'mass')):
                self._stretch('parameters')

    def set_one_by_one(self, **changes):
        """What rclpy's non-atomic set_parameters did: one event per parameter, same stamp."""
        for name, value in changes.items():
            self.set(**{name: value})

    def reset(self):
        self.rig.request_reset()

    def pause(self, wall_seconds):
        """Paused: the wall clock runs, the simulation time does not, nothing is published."""
        self.wall_s += wall_seconds

    def stop(self):
        last = self.truth[-1]
        if last.run == self.run and last.end_s is None:
            last.end_s = self.rig.stamp_ns() * 1e-9


def values(**changes):
    """A complete start-up parameter set (SimSettings defaults, dt 0.005, RTF 20)."""
    base = {'dt': 0.005, 'publish_rate_hz': 20.0, 'real_time_factor': 20.0}
    base.update(changes)
    return base
