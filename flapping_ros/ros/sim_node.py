"""``flapping_sim``: the live heaving-plate rig as a ROS 2 node (``ros2 run flapping_ros sim``).

A thin adapter: the physics is :class:`flapping_ros.rig.engine.LiveRig` (eq. 2.3 in fixed RK4
steps), the pacing :class:`flapping_ros.rig.pacing.RealTimeSchedule`, the parameters
:mod:`flapping_ros.rig.settings`. This module only turns them into ROS interfaces.

Topics (relative names, so ``__ns`` and remapping work): ``odom`` (nav_msgs/Odometry, frame
``odom``, child ``plate``, both after ``frame_prefix``, by default the namespace: ``rig2/odom``
under ``/rig2``; x forward, z = the paper's heave y, SI; diagonal covariances
``pose_covariance`` / ``twist_covariance``), ``wrench/lift``,
``wrench/drag``, ``wrench/aero`` (geometry_msgs/WrenchStamped, frame ``plate``, N for the whole
span; with ``force_noise_std`` / ``force_bias`` they carry a sensor's noise and bias, see
:mod:`flapping_ros.rig.sensor_noise`, odom and the physics never do), ``diagnostics``
(diagnostic_msgs/DiagnosticArray, low rate), ``rig/parameters``
(rcl_interfaces/ParameterEvent, reliable + transient local: the complete effective parameter set
at start, whenever a change takes effect, and at each reset) and ``/clock`` (only with
``publish_clock``, read-only; another ``/clock`` publisher is reported with a WARN naming it, at
the end of the start-up wait and by the graph check). Every stamp is the
simulation time. Services ``~/reset`` (std_srvs/Trigger) and ``~/pause`` (std_srvs/SetBool).

Threads: the executor (main thread) serves parameters and services; a pacing thread ticks at
``publish_rate_hz`` on absolute deadlines, advances the physics to the step due at
(wall time x real_time_factor) and publishes. A lock keeps the two apart, so every change
lands between two physics steps.
"""
import contextlib
import math
import os
import sys
import threading
import time
import traceback

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterEvent,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from flapping_ros.model.constants import CONSTANT_SPECS, load_yaml_mapping
from flapping_ros.model.integrate import STEP_RULE
from flapping_ros.rig import pacing as realtime
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.frames import ODOM_FRAME, PLATE_FRAME, default_frame_prefix, frame_id
from flapping_ros.rig.pacing import RealTimeSchedule
from flapping_ros.rig.sensor_noise import measured_forces
from flapping_ros.rig.settings import SIM_PARAMETERS, SimSettings
from flapping_ros.ros.parameter_services import ParameterServices, guarded
from flapping_ros.ros.runtime import (
    describe_exception,
    init_context,
    own_arguments,
    stop_on_signals,
)
from flapping_ros.util.command_line import OneLineArgumentParser, report_error
from flapping_ros.util.errors import FlappingInputError

NODE_NAME = 'flapping_sim'
#: Share of each publish period the physics may use; the rest is for publishing and services.
STEP_BUDGET_FRACTION = 0.85
#: A backlog of up to this long [s of wall time] is caught up, every missed tick published in
#: order; beyond it the backlog is dropped (the simulation time stands still, see realtime).
CATCH_UP_LIMIT = realtime.CATCH_UP_LIMIT
#: How long a starting rig looks in the ROS graph for a node of its own name or another
#: publisher on its odom topic before it publishes anything [s]. Discovery on one machine
#: usually takes well under 0.5 s, but on a loaded machine it can take longer than this. A rig
#: found later (same name, or on this rig's odom topic, in the same namespace) is told apart by
#: the ``started_at`` value of the diagnostics both publish on one topic: the newer one stops
#: (exit 2). Any other odom publisher found later is reported (a WARN log line and WARN
#: diagnostics, see GRAPH_CHECK_PERIOD).
DISCOVERY_WAIT = 1.0
#: Seconds between two looks at the graph for a twin while running.
GRAPH_CHECK_PERIOD = 1.0
#: Seconds between status lines in the log, and between "cannot keep up" warnings.
STATUS_PERIOD = 5.0
WARN_PERIOD = 5.0

#: Stream history depth: twice the largest catch-up burst (CATCH_UP_LIMIT at the highest
#: publish_rate_hz). After a stall the node publishes up to that many messages per topic back to
#: back; a KEEP_LAST writer overwrites samples a reliable reader has not yet acknowledged, so a
#: reader (recorder) that falls behind during the burst must still find them in the history.
#: 4000 at 1 s x 2000 Hz; it costs about 3 MB of memory (measured, 4 topics).
STREAM_DEPTH = int(math.ceil(2 * CATCH_UP_LIMIT * SIM_PARAMETERS['publish_rate_hz'].high))
#: Streams: reliable, with STREAM_DEPTH of history (two seconds at 2 kHz, four at 1 kHz), so a
#: subscriber or recorder stalled for less than that (a loaded machine) loses nothing.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: rig/parameters: a late joiner (a recorder) gets the parameters in force at once.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Names rclpy declares itself; allowed in parameter files without a warning.
_RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def _descriptor(spec):
    """A ROS ParameterDescriptor for a ParameterSpec."""
    descriptor = ParameterDescriptor(name=spec.name, description=spec.description,
                                     read_only=spec.read_only)
    if spec.kind == 'bool':
        descriptor.type = ParameterType.PARAMETER_BOOL
        return descriptor
    if spec.kind == 'string':
        descriptor.type = ParameterType.PARAMETER_STRING
        descriptor.additional_constraints = 'empty, or ends in "/"; no leading "/"'
        return descriptor
    descriptor.type = ParameterType.PARAMETER_DOUBLE
    descriptor.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                          to_value=float(spec.high), step=0.0)]
    if spec.name in CONSTANT_SPECS and not CONSTANT_SPECS[spec.name][3]:
        descriptor.additional_constraints = f'> {spec.low:g} (lower bound excluded)'
    elif not spec.low_inclusive:
        descriptor.additional_constraints = f'> {spec.low:g} (lower bound excluded)'
    elif spec.name == 'dt':
        descriptor.additional_constraints = STEP_RULE
    elif spec.integer:
        descriptor.additional_constraints = 'a whole number (integers are accepted)'
    return descriptor


def _measure_step_cost(settings, steps=300):
    """Wall time of one physics step on this machine now [s] (a throwaway rig)."""
    rig = LiveRig(settings)
    started = time.perf_counter()
    rig.advance(steps)
    return (time.perf_counter() - started) / steps


def _set_stamp(stamp, nanoseconds):
    stamp.sec, stamp.nanosec = divmod(int(nanoseconds), 1_000_000_000)


_UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'   # rmw's name for an endpoint whose node is not known


def _twin_message(found):
    return (f'{"; ".join(found)}: one rig per name and per topic set; start this one in its '
            'own namespace (-r __ns:=/rig2) or on another ROS_DOMAIN_ID')


def _join(namespace, name):
    return f'{namespace.rstrip("/")}/{name}'


def _diagonal_covariance(variance):
    """A row-major 6x6 covariance with ``variance`` on the diagonal, 0 elsewhere."""
    return [variance if row == column else 0.0 for row in range(6) for column in range(6)]


def _sim_seconds(nanoseconds):
    return 'none' if nanoseconds is None else f'{nanoseconds * 1e-9:.6f}'


def _fmt(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    return str(value)


class SimNode(Node):
    """The live rig (see module docstring). ``stop`` is set when the node should end."""

    def __init__(self, stop, context=None):
        super().__init__(NODE_NAME, context=context, start_parameter_services=False,
                         automatically_declare_parameters_from_overrides=True)
        self._stop = stop
        self._failed = False
        self._lock = threading.RLock()
        self._batch = None    # changes of the parameter request being served (see _apply)
        requested = self._settings_from_overrides()
        for name, spec in SIM_PARAMETERS.items():
            self.declare_parameter(name, requested[name], _descriptor(spec), ignore_override=True)
        self._requested = requested
        self._rig = LiveRig(requested)
        self._paused = False
        self._wall_offset = time.time() - time.monotonic()
        self._schedule = RealTimeSchedule(requested['frequency'] / requested['dt'],
                                          requested['real_time_factor'], time.monotonic())
        self._step_cost = _measure_step_cost(requested)   # s per step, refined while running
        self._window = _Window(time.monotonic(), 0)
        self._grid_origin, self._grid_k = time.monotonic(), 0     # the tick grid (see _pace)
        self._grid_period = 1.0 / requested['publish_rate_hz']
        self._published_steps = -1           # the step of the last published state
        self._missing_stamps, self._last_gap = 0, None   # stamps never published, (from, to) ns
        self._gap_from = self._last_published_ns = None
        self._drops_unreported, self._next_drop_warning = 0, 0.0
        self._next_diagnostics = 0.0
        self._next_status = time.monotonic() + STATUS_PERIOD
        self._next_warning = 0.0
        self._fqn = self.get_fully_qualified_name()
        self._graph_conflict = None
        self._clock_others = None   # other /clock publishers last reported (see _clock_check)
        self.refused = None   # why this rig stopped for a twin found after its start
        self._started_at = time.time()   # UNIX s; diagnostics `started_at` (twins: see above)
        self._refuse_twins()

        self._odom_pub = self.create_publisher(Odometry, 'odom', STREAM_QOS)
        self._wrench_pubs = [self.create_publisher(WrenchStamped, f'wrench/{part}', STREAM_QOS)
                             for part in ('lift', 'drag', 'aero')]
        # publish_clock is read-only: with false, no /clock publisher exists at all.
        self._clock_pub = (self.create_publisher(Clock, '/clock', STREAM_QOS)
                           if requested['publish_clock'] else None)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self._parameters_pub = self.create_publisher(ParameterEvent, 'rig/parameters',
                                                     LATCHED_QOS)
        self._build_messages()
        self.create_service(Trigger, '~/reset', guarded(self, 'reset', self._on_reset))
        self.create_service(SetBool, '~/pause', guarded(self, 'pause', self._on_pause))
        ParameterServices(self, self._parameter_request,
                          accepts_integer=[n for n, s in SIM_PARAMETERS.items()
                                           if s.kind == 'float'])
        self.add_pre_set_parameters_callback(self._coerce_numbers)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._publish_parameters(self._rig.effective, self._rig.stamp_ns())
        # (On the steady clock: with use_sim_time the node's ROS clock follows /clock, which
        # stands still while paused and does not exist with publish_clock false.)
        self.create_timer(GRAPH_CHECK_PERIOD, guarded(self, 'graph check', self._watch_graph),
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(DiagnosticArray, 'diagnostics', guarded(
            self, 'diagnostics', lambda message: self._on_diagnostics(message)), 10)
        self._thread = threading.Thread(target=self._run, name='flapping_sim_pacing',
                                        daemon=True)

    # --- start-up -------------------------------------------------------------------------
    def _settings_from_overrides(self):
        """The requested settings from --params-file / -p, validated (FlappingInputError).

        Public rclpy API only: the node is created with
        ``automatically_declare_parameters_from_overrides``, so every override is a declared
        parameter here; each of ours is read back and undeclared (to be declared again with
        its descriptor and the validated value), an unknown one is warned about and undeclared.
        """
        values = {'frame_prefix': default_frame_prefix(self.get_namespace())}
        for name in self.list_parameters([], 0).names:
            if name in SIM_PARAMETERS:
                values[name] = self.get_parameter(name).value
                self.undeclare_parameter(name)
            elif name not in _RCLPY_PARAMETERS and not name.startswith('qos_overrides.'):
                self.get_logger().warning(
                    f'ignoring unknown parameter {name!r}; known: {", ".join(SIM_PARAMETERS)}')
                self.undeclare_parameter(name)
        try:
            return SimSettings(values)
        except FlappingInputError as error:
            raise FlappingInputError(f'bad start-up parameter: {error}') from None

    def _conflicts(self):
        """What else in the ROS graph claims this rig's name or odom topic.

        Returns (lines, complete): ``complete`` is False while a publisher's node name is not
        known yet (the endpoint is often discovered before its node's name).
        """
        found = []
        same = [(ns, name) for name, ns in self.get_node_names_and_namespaces()
                if _join(ns, name) == self._fqn]
        topic = self.resolve_topic_name('odom')
        publishers = self.get_publishers_info_by_topic(topic)
        names = [_join(p.node_namespace, p.node_name) for p in publishers]
        unknown = sum(name.endswith(_UNKNOWN_NODE) for name in names)
        own = names.count(self._fqn) - int(hasattr(self, '_odom_pub'))
        if len(same) > 1 or own > 0:
            found.append(f'a node named {self._fqn} is already running on this ROS domain')
        others = sorted(set(names) - {self._fqn})
        others = [name for name in others if not name.endswith(_UNKNOWN_NODE)] + (
            ['not yet known'] if unknown else [])
        if others and (own <= 0 or [o for o in others if o != 'not yet known']):
            found.append(f'{topic} already has a publisher (node {", ".join(others)})')
        return found, not unknown

    def _refuse_twins(self):
        """Before publishing: refuse to start (FlappingInputError) when another node of this
        name or another odom publisher is seen within DISCOVERY_WAIT."""
        deadline = time.monotonic() + DISCOVERY_WAIT
        while True:
            found, complete = self._conflicts()
            now = time.monotonic()
            if found and (complete or now >= deadline + DISCOVERY_WAIT):
                raise FlappingInputError(_twin_message(found))
            if (now >= deadline and not found) or self._stop.wait(0.05):
                self._clock_check()
                return

    def _clock_check(self):
        """WARN (once per change) when another node publishes /clock while this rig does too
        (at the end of the start-up wait, then with every graph check)."""
        if not self._requested['publish_clock']:
            return
        names = {_join(p.node_namespace, p.node_name)
                 for p in self.get_publishers_info_by_topic('/clock')} - {self._fqn}
        if any(name.endswith(_UNKNOWN_NODE) for name in names):
            names = {n for n in names if not n.endswith(_UNKNOWN_NODE)} | {'(name not yet known)'}
        text = ', '.join(sorted(names)) or None
        if text == self._clock_others:
            return
        self._clock_others = text
        if text:
            self.get_logger().warning(
                f'/clock already has another publisher (node {text}): two simulation times on '
                'one /clock; start all but one rig with -p publish_clock:=false')

    def _watch_graph(self):
        """Timer: a twin or another odom publisher that discovery showed only after the start
        is reported, loudly (which twin stops is decided by :meth:`_on_diagnostics`)."""
        self._clock_check()
        found, complete = self._conflicts()
        if found and not complete:
            return   # (look again when the node's name is known)
        text = '; '.join(found)
        with self._lock:
            before, self._graph_conflict = self._graph_conflict, text or None
        if found and text != before:
            self.get_logger().warning(
                f'{text}: two rigs answer the same requests and publish on the same topics; '
                'stop one of them (one rig per name and per topic set)')

    def _on_diagnostics(self, message):
        """Diagnostics on this rig's topic from a rig that started earlier and, by the graph,
        is a node of this name or publishes on this rig's odom topic (so not a replayed
        recording): this rig is the newcomer and stops (exit 2)."""
        for status in message.status:
            values = {kv.key: kv.value for kv in status.values}
            try:
                other = float(values.get('started_at', 'nan'))
            except ValueError:
                continue
            if self.refused or not other < self._started_at:
                continue
            before = f'started {self._started_at - other:.3g} s before this one'
            if status.hardware_id == self._fqn:
                twins = sum(_join(ns, name) == self._fqn
                            for name, ns in self.get_node_names_and_namespaces())
                if twins > 1:
                    self.refused = _twin_message(
                        [f'a node named {self._fqn} is already running on this ROS domain '
                         f'({before})'])
            else:
                topic = self.resolve_topic_name('odom')
                if status.hardware_id in {_join(p.node_namespace, p.node_name) for p in
                                          self.get_publishers_info_by_topic(topic)}:
                    self.refused = _twin_message(
                        [f'{topic} already has a publisher (node {status.hardware_id}, '
                         f'{before})'])
            if self.refused:
                self.get_logger().error(self.refused + '; stopping this one')
                self._stop.set()

    def start(self):
        """Start the pacing thread (publishing)."""
        s = self._rig.effective
        self.get_logger().info(
            f'rig ready: M={s["mass"]:g} A={s["amplitude"]:g} Re_f={s["re_f"]:g}, '
            f'{s["chord"]:g} m x {s["span"]:g} m plate at {s["frequency"]:g} Hz in '
            f'{s["density"]:g} kg/m^3; publishing at {s["publish_rate_hz"]:g} Hz, '
            f'real_time_factor {s["real_time_factor"]:g}')
        with self._lock:
            now = time.monotonic()
            self._started_at = time.time()
            self._reanchor(now)
            self._next_diagnostics = now + 1.0 / s['diagnostics_rate_hz']
        self._thread.start()

    def join(self, timeout=5.0):
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def failed(self):
        """True if the pacing thread stopped on an unexpected error."""
        return self._failed

    def summary(self):
        """One line on where the rig stopped."""
        with self._lock:
            stamp, stroke = self._rig.stamp_ns() * 1e-9, self._rig.stroke
        return f'stopped at t = {stamp:.6f} s (stroke {stroke})'

    def _build_messages(self):
        self._stamp = Time()
        self._odom = Odometry()
        prefix = self._requested['frame_prefix']
        odom_frame, plate_frame = frame_id(prefix, ODOM_FRAME), frame_id(prefix, PLATE_FRAME)
        self._odom.header.frame_id, self._odom.child_frame_id = odom_frame, plate_frame
        self._covariances = None   # (pose, twist) variances on the diagonals now
        self._odom.header.stamp = self._stamp
        self._odom.pose.pose.orientation.w = 1.0   # the plate stays horizontal (theta = 0)
        self._wrenches = []
        for _ in self._wrench_pubs:
            message = WrenchStamped()
            message.header.frame_id = plate_frame
            message.header.stamp = self._stamp
            self._wrenches.append(message)
        self._clock_msg = Clock()
        self._clock_msg.clock = self._stamp

    # --- parameters -----------------------------------------------------------------------
    def _coerce_numbers(self, parameters):
        """Pre-set: integers for float parameters (``ros2 param set ... re_f 100``) -> doubles."""
        result = []
        for parameter in parameters:
            spec = SIM_PARAMETERS.get(parameter.name)
            if (spec is not None and spec.kind == 'float'
                    and parameter.type_ == Parameter.Type.INTEGER):
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE,
                                      float(parameter.value))
            result.append(parameter)
        return result

    def _changes(self, parameters):
        return {p.name: p.value for p in parameters if p.name in SIM_PARAMETERS}

    def _validate(self, parameters):
        """On-set: refuse anything that is not a valid complete set (the rig runs on)."""
        changes = self._changes(parameters)
        if not changes:
            return SetParametersResult(successful=True)
        try:
            with self._lock:
                candidate = self._requested.replace(**changes)
                # Until the next stroke start the old amplitude is still in force.
                candidate.replace(amplitude=self._rig.effective['amplitude'])
        except FlappingInputError as error:
            return SetParametersResult(successful=False, reason=' '.join(str(error).split()))
        return SetParametersResult(successful=True)

    @contextlib.contextmanager
    def _parameter_request(self):
        """Around one parameter service request: the lock is held throughout, so no physics
        step falls between its parameters, and all its changes make one rig/parameters event
        and one log line (rclpy applies a set_parameters request one parameter at a time)."""
        with self._lock:
            outer, self._batch = self._batch, [] if self._batch is None else self._batch
            try:
                yield
            finally:
                batch, self._batch = self._batch, outer
                if outer is None and batch:
                    self._report_changes(batch)

    def _report_changes(self, batch):
        """(Under the lock.) One event and one log line for a request's changes."""
        changes, changed_now = {}, False
        for items, now in batch:
            changes.update(items)
            changed_now = changed_now or now
        stamp = self._rig.stamp_ns()
        pending = self._rig.pending_amplitude
        if changed_now:   # (under the lock: rig/parameters events stay in time order)
            self._publish_parameters(self._rig.effective, stamp)
        text = ', '.join(f'{name}={_fmt(value)}' for name, value in changes.items())
        when = (f'; amplitude {pending:g} at the next stroke start' if pending is not None
                else '')
        self.get_logger().info(f'set {text} at t = {stamp * 1e-9:.6f} s{when}')

    def _apply(self, parameters):
        """Post-set: everything takes effect now, except the amplitude (next stroke start)."""
        changes = self._changes(parameters)
        if not changes:
            return
        with self._lock:
            self._requested = self._requested.replace(**changes)
            old_rate = self._rig.effective['real_time_factor']
            changed_now = self._rig.request(self._requested)
            effective = self._rig.effective
            if effective['real_time_factor'] != old_rate:
                now = time.monotonic()
                self._schedule.set_real_time_factor(effective['real_time_factor'], now,
                                                    self._rig.steps)
                self._reanchor(now)
            if self._batch is not None:
                self._batch.append((changes, changed_now))
            else:
                self._report_changes([(changes, changed_now)])

    def _publish_parameters(self, settings, stamp_ns):
        event = ParameterEvent()
        _set_stamp(event.stamp, stamp_ns)
        event.node = self._fqn
        event.new_parameters = [Parameter(name, value=value).to_parameter_msg()
                                for name, value in settings.as_dict().items()]
        self._parameters_pub.publish(event)

    # --- services -------------------------------------------------------------------------
    def _on_reset(self, request, response):
        with self._lock:
            step = self._rig.request_reset()
            paused = self._paused
        when = f't = {self._rig.stamp_ns(step) * 1e-9:.6f} s'
        response.success = True
        response.message = (f'reset at the next stroke start, {when}'
                            + (' (rig paused: after resume)' if paused else ''))
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        with self._lock:
            now = time.monotonic()
            stamp = self._rig.stamp_ns() * 1e-9
            if request.data == self._paused:
                response.message = f'already {"paused" if self._paused else "running"}'
            elif request.data:
                self._paused = True
                response.message = f'paused at t = {stamp:.6f} s'
            else:
                self._paused = False
                self._reanchor(now)
                response.message = f'resumed at t = {stamp:.6f} s'
        response.success = True
        self.get_logger().info(response.message)
        return response

    # --- pacing thread --------------------------------------------------------------------
    # Why main had silent holes (issue 11): the old loop ran a missed tick back to back only
    # while it was less than CATCH_UP_SECONDS (50 ms) late; after a longer stall it jumped to
    # the current tick, and that one tick advanced the physics through every missed step
    # (up to the step budget) but published only the last state. The stamps in between were
    # never published, and nothing counted them: settle() counted only a backlog beyond 1 s.
    # Now every tick of the grid is run, in order, and the physics stops at each tick's step
    # until that state is published; only a backlog beyond CATCH_UP_LIMIT is given up, by
    # moving the time base (the rig's clock stands still, no stamp is skipped; counted as
    # dropped_sim_time and reported at once).
    def _reanchor(self, now, new_window=True):
        """(Under the lock.) The time base restarts at ``now`` from the current step; the
        tick grid restarts there too, its tick 0 publishing the current state if it is new."""
        self._schedule.anchor(now, self._rig.steps)
        self._grid_origin, self._grid_k = now, 0
        if new_window:
            self._window = _Window(now, self._rig.steps)

    def _run(self):
        """Run the publish ticks until stopped (see :meth:`_pace`)."""
        try:
            while not self._stop.is_set():
                wait = self._pace()
                if wait > 0 and self._stop.wait(wait):
                    break
        except Exception:  # a bug, not bad input: log it fully and stop the node
            self.get_logger().error('rig loop failed:\n' + traceback.format_exc())
            self._failed = True
            self._stop.set()

    def _pace(self):
        """One step of the pacing loop; returns how long to wait before the next [s].

        Ticks lie on a grid of publish periods from the time base's anchor; tick k advances the
        physics to the step due at its deadline (not at the moment the thread woke up), so with
        an integer number of steps per tick the stamps are exactly evenly spaced. A late tick
        is run as soon as possible, then the next, back to back, until the rig is on time
        again; each publishes its state. At most a step budget of physics is done per call (the
        lock is released in between for parameter and service requests); a tick whose step is
        not reached yet is continued by the next call, and nothing is published before.
        """
        sample, events, dropped = None, (), None
        with self._lock:
            now = time.monotonic()
            effective = self._rig.effective
            period = 1.0 / effective['publish_rate_hz']
            if period != self._grid_period:   # publish rate changed: on from the last tick run
                if self._grid_k > 0:
                    self._grid_origin += (self._grid_k - 1) * self._grid_period
                    self._grid_k = 1
                self._grid_period = period
            deadline = self._grid_origin + self._grid_k * period
            if deadline <= now and self._paused:   # no ticks while paused
                self._grid_k = int((now - self._grid_origin) / period) + 1
            elif deadline <= now:
                rig = self._rig
                self._window.late = max(self._window.late, now - deadline)
                lag = self._schedule.lag(now, rig.steps)
                if lag > self._schedule.max_lag:
                    dropped = (lag, rig.stamp_ns(), self._schedule.drop(now, rig.steps))
                    self._reanchor(now, new_window=False)
                    self._window.dropped += dropped[2]
                    self._window.note(lag)
                else:
                    target = self._schedule.due(deadline)
                    todo = target - rig.steps
                    if todo > 0:
                        budget = max(1, int(STEP_BUDGET_FRACTION * period / self._step_cost))
                        n = min(todo, budget)
                        started = time.perf_counter()
                        events = rig.advance(n)
                        if n >= 8:
                            cost = (time.perf_counter() - started) / n
                            self._step_cost = 0.8 * self._step_cost + 0.2 * cost
                    if rig.steps >= target:
                        self._grid_k += 1
                        if rig.steps > self._published_steps:
                            sample = rig.sample()
                            self._published_steps = rig.steps
                            self._window.published += 1
                    self._window.note(self._schedule.lag(time.monotonic(), rig.steps))
                effective = rig.effective
            for event in events:   # (under the lock: rig/parameters events stay in time order)
                self._publish_parameters(effective, event.stamp_ns)
            wait = 0.0 if deadline <= now else deadline - now
        for event in events:
            self.get_logger().info(
                f'{event.kind} took effect at t = {event.stamp_ns * 1e-9:.6f} s')
        if sample is not None:
            self._publish_or_count(sample, effective)
            self._window.busy += time.monotonic() - now
        if dropped is not None:
            self._report_drop(*dropped)
        if dropped is not None or now >= self._next_diagnostics:
            self._next_diagnostics = now + 1.0 / effective['diagnostics_rate_hz']
            self._publish_diagnostics(now)
        elif wait > 0:
            wait = min(wait, self._next_diagnostics - now)
        return wait

    def _report_drop(self, lag, stamp_ns, steps):
        now = time.monotonic()
        self._drops_unreported += 1
        if now < self._next_drop_warning:
            return
        self._next_drop_warning = now + WARN_PERIOD
        count, self._drops_unreported = self._drops_unreported, 0
        self.get_logger().warning(
            f'{lag:.3g} s behind the wall clock, beyond catch_up_limit '
            f'{self._schedule.max_lag:g} s (a stall of this process or an overloaded '
            f'machine): the simulation time stood still at t = {stamp_ns * 1e-9:.6f} s, '
            f'{steps / self._schedule.steps_per_sim_second:.6g} s of simulation time dropped '
            f'({count} time{"s" if count > 1 else ""} since the last such warning); no stamp '
            'skipped')

    def _publish_or_count(self, sample, settings):
        """Publish a state; a state that cannot be published is counted as a missing stamp."""
        try:
            self._publish_sample(sample, settings)
        except Exception as error:   # rclpy refused the message (e.g. the context is closing)
            if self._stop.is_set():
                return
            with self._lock:
                self._missing_stamps += 1
                self._window.skipped += 1
                opened = self._gap_from is None
                if opened:
                    self._gap_from = self._last_published_ns
            if opened:   # (one line per gap here, one when it closes)
                self.get_logger().warning(
                    f'could not publish the state at t = {sample.stamp_ns * 1e-9:.6f} s '
                    f'({describe_exception(error)}); counted in missing_stamps')
            return
        gap = None
        with self._lock:
            if self._gap_from is not None:
                gap = self._last_gap = (self._gap_from, sample.stamp_ns)
                self._gap_from = None
            self._last_published_ns = sample.stamp_ns
        if gap is not None:
            self.get_logger().warning(
                f'stamps missing between t = {_sim_seconds(gap[0])} s and t = '
                f'{gap[1] * 1e-9:.6f} s ({self._missing_stamps} missing since start)')
            self._publish_diagnostics(time.monotonic())

    def _publish_sample(self, sample, settings):
        """Publish a state: odom exact, the wrenches as the sensor measures them (noise and
        bias of :mod:`flapping_ros.rig.sensor_noise`, per ``settings`` in force at the state)."""
        _set_stamp(self._stamp, sample.stamp_ns)
        odom = self._odom
        covariances = (settings['pose_covariance'], settings['twist_covariance'])
        if covariances != self._covariances:   # (live parameters: rebuilt only on a change)
            self._covariances = covariances
            odom.pose.covariance = _diagonal_covariance(covariances[0])
            odom.twist.covariance = _diagonal_covariance(covariances[1])
        position, twist = odom.pose.pose.position, odom.twist.twist.linear
        position.x, position.z = sample.position_m
        twist.x, twist.z = sample.velocity_m_s
        self._odom_pub.publish(odom)
        forces = measured_forces(sample.lift_n, sample.drag_n, sample.steps,
                                 settings['force_noise_std'], settings['force_bias'],
                                 settings['noise_seed'])
        for message, force, publisher in zip(self._wrenches, forces, self._wrench_pubs):
            message.wrench.force.x, message.wrench.force.z = force
            publisher.publish(message)
        if self._clock_pub is not None:
            self._clock_pub.publish(self._clock_msg)

    def _publish_diagnostics(self, now):
        with self._lock:
            rig, schedule = self._rig, self._schedule
            settings, paused = rig.effective, self._paused
            sample = rig.sample()
            alpha, reynolds = rig.flow_state(sample)
            window = self._window
            achieved = window.real_time_factor(now, rig.steps, schedule.steps_per_sim_second)
            publish_rate = window.publish_rate(now)
            tick_late = window.late
            tick_time = window.busy / window.published if window.published else math.nan
            lag = schedule.lag(now, rig.steps) if not paused else 0.0
            keeping_up = window.keeping_up(lag, 1.0 / settings['publish_rate_hz'], paused)
            missing, last_gap = self._missing_stamps, self._last_gap
            keeping_up = keeping_up and self._gap_from is None
            window_dropped_s = window.dropped / schedule.steps_per_sim_second
            max_lag = window.max_lag
            dropped_s = schedule.dropped_steps / schedule.steps_per_sim_second
            anchor_wall, anchor_steps = schedule.anchor_point
            mean_speed = rig.stroke_average.mean_speed
            strouhal = rig.stroke_average.strouhal(settings['amplitude'])
            pending, reset_pending = rig.pending_amplitude, rig.reset_pending
            conflict = self._graph_conflict
            self._window = _Window(now, rig.steps)
        stamp = sample.stamp_ns
        values = {
            're_f': settings['re_f'], 'amplitude': settings['amplitude'],
            'mass': settings['mass'], 'force_noise_std': settings['force_noise_std'],
            'force_bias': settings['force_bias'], 'noise_seed': int(settings['noise_seed']),
            'attack_angle': alpha,
            'attack_angle_deg': math.degrees(alpha), 'reynolds': reynolds,
            'stroke_count': sample.steps // rig.steps_per_period,
            'stroke_averaged_speed': mean_speed,
            'stroke_averaged_speed_m_s': mean_speed * settings.rig.speed_scale,
            'strouhal': strouhal, 'sim_time': stamp * 1e-9, 'steps': sample.steps,
            'real_time_factor': settings['real_time_factor'],
            'achieved_real_time_factor': achieved,
            'publish_rate_hz': settings['publish_rate_hz'],
            'achieved_publish_rate_hz': publish_rate,
            'max_tick_delay': tick_late, 'mean_tick_time': tick_time,
            'keeping_up': keeping_up, 'lag': lag, 'max_lag': max_lag,
            'dropped_sim_time': dropped_s, 'catch_up_limit': schedule.max_lag,
            'missing_stamps': missing,
            'last_gap_from': 'none' if last_gap is None or last_gap[0] is None
                             else last_gap[0] * 1e-9,
            'last_gap_to': 'none' if last_gap is None else last_gap[1] * 1e-9,
            'paused': paused, 'amplitude_pending': 'none' if pending is None else pending,
            'reset_pending': reset_pending, 'resets': rig.resets,
            'anchor_sim_time': rig.stamp_ns(anchor_steps) * 1e-9,
            'anchor_wall_time': anchor_wall + self._wall_offset,
            'started_at': self._started_at,
        }
        status = DiagnosticStatus(name=f'{self._fqn}: rig', hardware_id=self._fqn)
        if not keeping_up:
            status.level = DiagnosticStatus.WARN
            status.message = (f'not keeping up: real_time_factor {settings["real_time_factor"]:g} '
                              f'requested, {achieved:.3g} achieved')
            if window_dropped_s:
                status.message += (f'; {window_dropped_s:.6g} s of simulation time dropped '
                                   f'(backlog beyond catch_up_limit {schedule.max_lag:g} s)')
            if missing:
                status.message += f'; {missing} stamps missing since start'
        elif paused:
            status.level, status.message = DiagnosticStatus.OK, 'paused'
        else:
            status.level = DiagnosticStatus.OK
            if math.isnan(mean_speed):
                status.message = 'first stroke'
            elif abs(mean_speed) <= 1e-3 * settings['amplitude']:
                status.message = f"stationary (U' = {mean_speed:.3g})"
            else:
                status.message = f'moving, St {strouhal:.4g}'
        if conflict:
            status.level = DiagnosticStatus.WARN
            status.message = f'{conflict}; {status.message}'
        status.values = [KeyValue(key=key, value=_fmt(value)) for key, value in values.items()]
        array = DiagnosticArray(status=[status])
        _set_stamp(array.header.stamp, stamp)
        self._diagnostics_pub.publish(array)
        if not keeping_up and now >= self._next_warning:
            self._next_warning = now + WARN_PERIOD
            self.get_logger().warning(
                f'cannot keep up with real_time_factor {settings["real_time_factor"]:g}: '
                f'achieved {achieved:.3g}, lag {lag:.3g} s, {dropped_s:.6g} s of simulation '
                'time dropped so far; lower real_time_factor or publish_rate_hz')
        if now >= self._next_status:
            self._next_status = now + STATUS_PERIOD
            self.get_logger().info(
                f't = {stamp * 1e-9:.3f} s, stroke {values["stroke_count"]}, '
                f"U' = {mean_speed:.6g}, St = {strouhal:.6g}, x = {sample.position_m[0]:.4g} m"
                + ('' if keeping_up else ', NOT keeping up'))


class _Window:
    """Pace bookkeeping between two diagnostics: the largest lag and any dropped steps."""

    __slots__ = ('wall', 'steps', 'max_lag', 'dropped', 'skipped', 'published', 'late', 'busy')

    def __init__(self, wall, steps):
        self.wall, self.steps, self.max_lag, self.dropped = wall, steps, 0.0, 0
        self.skipped, self.published, self.late, self.busy = 0, 0, 0.0, 0.0

    def publish_rate(self, wall):
        elapsed = wall - self.wall
        return self.published / elapsed if elapsed > 0 else math.nan

    def note(self, lag):
        self.max_lag = max(self.max_lag, lag)

    def real_time_factor(self, wall, steps, steps_per_sim_second):
        elapsed = wall - self.wall
        return (steps - self.steps) / steps_per_sim_second / elapsed if elapsed > 0 else math.nan

    def keeping_up(self, lag, period, paused=False):
        """Nothing dropped or skipped since the last diagnostics and (almost) no backlog left
        now (while paused: nothing skipped).

        A stall that was caught up does not count; ``max_lag`` reports it.
        """
        if self.dropped or self.skipped:
            return False
        return paused or lag <= max(5.0 * period, 0.05)


# --- command line ---------------------------------------------------------------------------
def _split_ros_args(argv):
    """(own arguments, the ROS arguments' --params-file paths) as rcl would split them."""
    own, files, in_ros, expect_file = [], [], False, False
    for arg in argv:
        if expect_file:
            files.append(arg)
            expect_file = False
        elif arg == '--ros-args':
            in_ros = True
        elif in_ros and arg == '--':
            in_ros = False
        elif in_ros:
            expect_file = arg == '--params-file'
        else:
            own.append(arg)
    return own, files


def check_params_file(path):
    """Check a ROS parameter file before rcl reads it (one-line FlappingInputError).

    Every top-level entry is a node name (possibly nested by namespace, ``rig1: {flapping_sim:
    ...}``) that ends in a ``ros__parameters`` mapping.
    """
    def check(name, entry):
        if isinstance(entry, dict) and 'ros__parameters' in entry:
            if isinstance(entry['ros__parameters'], dict):
                return
        elif isinstance(entry, dict) and entry:
            for key, value in entry.items():
                check(f'{name}/{key}', value)
            return
        raise FlappingInputError(
            f'{path}: entry {name!r} must be a mapping with a "ros__parameters" mapping, '
            f'e.g. "/**/{NODE_NAME}: {{ros__parameters: {{re_f: 1000.0}}}}"')

    for node_name, entry in load_yaml_mapping(path).items():
        check(str(node_name), entry)


def _parser(prog):
    parser = OneLineArgumentParser(
        prog=prog, description='Run the live simulated heaving-plate rig (ROS 2 node '
        f'"{NODE_NAME}"). ROS arguments follow --ros-args, e.g. '
        '--ros-args --params-file config/sim.yaml -p re_f:=100.0 -r __ns:=/rig1')
    parser.add_argument('--duration', type=float, default=0.0, metavar='SECONDS',
                        help='stop after this many wall-clock seconds (default: run until '
                        'SIGINT/SIGTERM)')
    return parser


def main(argv=None):
    """Entry point of ``ros2 run flapping_ros sim`` and ``flapping-ros sim``; returns exit code."""
    stop = threading.Event()
    with stop_on_signals(stop.set):
        return _main(argv, stop)


def _main(argv, stop):
    if argv is None:
        prog, argv = os.path.basename(sys.argv[0]) or 'sim', sys.argv[1:]
    else:
        prog, argv = 'flapping-ros sim', list(argv)
    try:
        for path in _split_ros_args(argv)[1]:   # our clearer messages first, then rcl's parser
            check_params_file(path)
        own = own_arguments(prog, argv)
    except FlappingInputError as error:
        return _fail(prog, error)
    args = _parser(prog).parse_args(own)
    if not (math.isfinite(args.duration) and args.duration >= 0):
        return _fail(prog, f'--duration must be a finite number >= 0, got {args.duration!r}')
    try:
        context = init_context(prog, argv)
    except FlappingInputError as error:
        return _fail(prog, error)
    node = None
    try:
        try:
            node = SimNode(stop, context)
        except FlappingInputError as error:
            return _fail(prog, error)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.start()
        started = time.monotonic()
        failures, next_report = 0, 0.0
        while not stop.is_set() and context.ok():
            try:
                executor.spin_once(timeout_sec=0.05)
            except Exception as error:   # whatever a request did, the rig runs on
                if not context.ok():
                    break
                failures += 1
                if time.monotonic() >= next_report:   # (a repeating failure: one line per 5 s)
                    next_report = time.monotonic() + WARN_PERIOD
                    node.get_logger().error(
                        f'a request failed and was dropped: {describe_exception(error)} '
                        f'({failures} so far); the rig runs on')
            if args.duration and time.monotonic() - started >= args.duration:
                break
        stop.set()
        node.join()
        node.get_logger().info(node.summary())
        if node.refused:
            return _fail(prog, node.refused)
        return 1 if node.failed else 0
    finally:
        stop.set()
        if node is not None:
            node.join()
            node.destroy_node()
        context.try_shutdown()


def _fail(prog, error):
    report_error(prog, error)
    return 2


if __name__ == '__main__':
    sys.exit(main())
