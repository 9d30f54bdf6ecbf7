"""``flapping_sim``: the live heaving-plate rig as a ROS 2 node (``ros2 run flapping_ros sim``).

A thin adapter that builds the node and spins. The physics is
:class:`flapping_ros.rig.engine.LiveRig` (eq. 2.3 in fixed RK4 steps), the pacing
:mod:`flapping_ros.rig.pacing`, the parameters :mod:`flapping_ros.rig.settings` (ROS side:
:mod:`flapping_ros.ros.sim_parameters`), the diagnostics :mod:`flapping_ros.rig.diagnostics`,
the messages :mod:`flapping_ros.ros.sim_messages`, the twin and ``/clock`` checks
:mod:`flapping_ros.ros.rig_graph`.

Topics (relative names, so ``__ns`` and remapping work): ``odom`` (nav_msgs/Odometry, frame
``odom``, child ``plate``, both after ``frame_prefix``, by default the namespace: ``rig2/odom``
under ``/rig2``; x forward, z = the paper's heave y, SI; diagonal covariances
``pose_covariance`` / ``twist_covariance``), ``wrench/lift``,
``wrench/drag``, ``wrench/aero`` (geometry_msgs/WrenchStamped, frame ``plate``, N for the whole
span; with ``force_noise_std`` / ``force_bias`` they carry a sensor's noise and bias, see
:mod:`flapping_ros.rig.sensor_noise`, odom and the physics never do), ``rig/parameters``
(rcl_interfaces/ParameterEvent, reliable + transient local: the complete effective parameter set
at start, whenever a change takes effect, and at each reset). Absolute: ``/diagnostics``
(diagnostic_msgs/DiagnosticArray, low rate; status name ``'<node full name>: rig'``,
hardware_id ``'<node full name>'``) and ``/clock`` (only with ``publish_clock``, read-only;
another ``/clock`` publisher is reported with a WARN naming it, at the end of the start-up wait
and by the graph check). Every stamp is the simulation time. Services ``~/reset``
(std_srvs/Trigger) and ``~/pause`` (std_srvs/SetBool).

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

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from flapping_ros.rig import pacing as realtime
from flapping_ros.rig.diagnostics import (
    DIAGNOSTICS_TOPIC,
    RigReport,
    format_value,
    rig_status,
)
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.pacing import Pacer
from flapping_ros.rig.sensor_noise import measured_forces
from flapping_ros.rig.settings import SIM_PARAMETERS
from flapping_ros.ros.markers import RigViz
from flapping_ros.ros.parameter_services import ParameterServices, guarded
from flapping_ros.ros.rig_graph import RigGraph, twin_message
from flapping_ros.ros.runtime import (
    describe_exception,
    init_context,
    own_arguments,
    stop_on_signals,
)
from flapping_ros.ros.sim_messages import (
    WRENCH_PARTS,
    StateMessages,
    diagnostic_array,
    parameter_event,
)
from flapping_ros.ros.sim_parameters import (
    changes_of,
    check_params_file,
    coerce_numbers,
    declare_all,
    requested_settings,
    split_ros_args,
)
from flapping_ros.util.command_line import OneLineArgumentParser, report_error
from flapping_ros.util.errors import FlappingInputError

NODE_NAME = 'flapping_sim'
#: A backlog of up to this long [s of wall time] is caught up, every missed tick published in
#: order; beyond it the backlog is dropped (the simulation time stands still, see realtime).
CATCH_UP_LIMIT = realtime.CATCH_UP_LIMIT
#: How long a starting rig looks in the ROS graph for a node of its own name or another
#: publisher on its odom topic before it publishes anything [s]. Discovery on one machine
#: usually takes well under 0.5 s, but on a loaded machine it can take longer than this. A rig
#: found later (same name, or on this rig's odom topic) is told apart by the ``started_at``
#: value of the diagnostics both publish on /diagnostics (associated by hardware_id): the newer
#: one stops (exit 2). Any other odom publisher found later is reported (a WARN log line and
#: WARN diagnostics, see GRAPH_CHECK_PERIOD).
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


def _measure_step_cost(settings, steps=300):
    """Wall time of one physics step on this machine now [s] (a throwaway rig)."""
    rig = LiveRig(settings)
    started = time.perf_counter()
    rig.advance(steps)
    return (time.perf_counter() - started) / steps


def _sim_seconds(nanoseconds):
    return 'none' if nanoseconds is None else f'{nanoseconds * 1e-9:.6f}'


class SimNode(Node):
    """The live rig (see module docstring). ``stop`` is set when the node should end."""

    def __init__(self, stop, context=None):
        super().__init__(NODE_NAME, context=context, start_parameter_services=False,
                         automatically_declare_parameters_from_overrides=True)
        self._stop = stop
        self._failed = False
        self._lock = threading.RLock()
        self._batch = None    # changes of the parameter request being served (see _apply)
        requested = requested_settings(self)
        declare_all(self, requested)
        self._requested = requested
        self._rig = LiveRig(requested)
        self._paused = False
        self._wall_offset = time.time() - time.monotonic()
        # The pacing decisions (ROS-free); the step cost is refined while running.
        self._pacer = Pacer(self._rig, time.monotonic(), _measure_step_cost(requested))
        self._schedule = self._pacer.schedule
        self._missing_stamps, self._last_gap = 0, None   # stamps never published, (from, to) ns
        self._gap_from = self._last_published_ns = None
        self._drops_unreported, self._next_drop_warning = 0, 0.0
        self._next_diagnostics = 0.0
        self._next_status = time.monotonic() + STATUS_PERIOD
        self._next_warning = 0.0
        self._fqn = self.get_fully_qualified_name()
        self._graph = RigGraph(self)
        self._graph_conflict = None
        self.refused = None   # why this rig stopped for a twin found after its start
        self._started_at = time.time()   # UNIX s; diagnostics `started_at` (twins: see above)
        self._refuse_twins()

        self._odom_pub = self.create_publisher(Odometry, 'odom', STREAM_QOS)
        self._wrench_pubs = [self.create_publisher(WrenchStamped, f'wrench/{part}', STREAM_QOS)
                             for part in WRENCH_PARTS]
        # publish_clock is read-only: with false, no /clock publisher exists at all.
        self._clock_pub = (self.create_publisher(Clock, '/clock', STREAM_QOS)
                           if requested.publish_clock else None)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._parameters_pub = self.create_publisher(ParameterEvent, 'rig/parameters',
                                                     LATCHED_QOS)
        self._messages = StateMessages(requested.frame_prefix)
        self.create_service(Trigger, '~/reset', guarded(self, 'reset', self._on_reset))
        self.create_service(SetBool, '~/pause', guarded(self, 'pause', self._on_pause))
        ParameterServices(self, self._parameter_request,
                          accepts_integer=[n for n, s in SIM_PARAMETERS.items()
                                           if s.kind == 'float'])
        self.add_pre_set_parameters_callback(coerce_numbers)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._publish_parameters(self._rig.effective, self._rig.stamp_ns())
        self._viz = RigViz(self, requested)   # markers and /tf at markers_rate_hz (own thread)
        # (On the steady clock: with use_sim_time the node's ROS clock follows /clock, which
        # stands still while paused and does not exist with publish_clock false.)
        self.create_timer(GRAPH_CHECK_PERIOD, guarded(self, 'graph check', self._watch_graph),
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, guarded(
            self, 'diagnostics', lambda message: self._on_diagnostics(message)), 10)
        self._thread = threading.Thread(target=self._run, name='flapping_sim_pacing',
                                        daemon=True)

    # --- the graph: twins and /clock ------------------------------------------------------
    def _refuse_twins(self):
        """Before publishing: refuse to start (FlappingInputError) when another node of this
        name or another odom publisher is seen within DISCOVERY_WAIT."""
        deadline = time.monotonic() + DISCOVERY_WAIT
        while True:
            found, complete = self._graph.conflicts(publishing=False)
            now = time.monotonic()
            if found and (complete or now >= deadline + DISCOVERY_WAIT):
                raise FlappingInputError(twin_message(found))
            if (now >= deadline and not found) or self._stop.wait(0.05):
                self._clock_check()
                return

    def _clock_check(self):
        """WARN (once per change) when another node publishes /clock while this rig does too
        (at the end of the start-up wait, then with every graph check)."""
        if not self._requested.publish_clock:
            return
        text = self._graph.new_clock_publishers()
        if text:
            self.get_logger().warning(
                f'/clock already has another publisher (node {text}): two simulation times on '
                'one /clock; start all but one rig with -p publish_clock:=false')

    def _watch_graph(self):
        """Timer: a twin or another odom publisher that discovery showed only after the start
        is reported, loudly (which twin stops is decided by :meth:`_on_diagnostics`)."""
        self._clock_check()
        found, complete = self._graph.conflicts(publishing=True)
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
        """A status on /diagnostics from a rig (by hardware_id) that started earlier and, by
        the graph, is a node of this name or publishes on this rig's odom topic (so not a
        replayed recording): this rig is the newcomer and stops (exit 2)."""
        for status in message.status:
            if self.refused:
                return
            values = {kv.key: kv.value for kv in status.values}
            try:
                other = float(values.get('started_at', 'nan'))
            except ValueError:
                continue
            self.refused = self._graph.older_twin(status.hardware_id, self._started_at, other)
            if self.refused:
                self.get_logger().error(self.refused + '; stopping this one')
                self._stop.set()

    def start(self):
        """Start the pacing thread (publishing)."""
        s = self._rig.effective
        self.get_logger().info(
            f'rig ready: M={s.mass:g} A={s.amplitude:g} Re_f={s.re_f:g}, '
            f'{s.chord:g} m x {s.span:g} m plate at {s.frequency:g} Hz in '
            f'{s.density:g} kg/m^3; publishing at {s.publish_rate_hz:g} Hz, '
            f'real_time_factor {s.real_time_factor:g}')
        with self._lock:
            now = time.monotonic()
            self._started_at = time.time()
            self._reanchor(now)
            self._next_diagnostics = now + 1.0 / s.diagnostics_rate_hz
        self._thread.start()

    def join(self, timeout=5.0):
        if self._thread.is_alive():
            self._thread.join(timeout)
        self._viz.close()

    @property
    def failed(self):
        """True if the pacing thread stopped on an unexpected error."""
        return self._failed

    def summary(self):
        """One line on where the rig stopped."""
        with self._lock:
            stamp, stroke = self._rig.stamp_ns() * 1e-9, self._rig.stroke
        return f'stopped at t = {stamp:.6f} s (stroke {stroke})'

    # --- parameters -----------------------------------------------------------------------
    def _validate(self, parameters):
        """On-set: refuse anything that is not a valid complete set (the rig runs on)."""
        changes = changes_of(parameters)
        if not changes:
            return SetParametersResult(successful=True)
        try:
            with self._lock:
                candidate = self._requested.replace(**changes)
                # Until the next stroke start the old amplitude is still in force.
                candidate.replace(amplitude=self._rig.effective.amplitude)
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
        text = ', '.join(f'{name}={format_value(value)}' for name, value in changes.items())
        when = (f'; amplitude {pending:g} at the next stroke start' if pending is not None
                else '')
        self.get_logger().info(f'set {text} at t = {stamp * 1e-9:.6f} s{when}')

    def _apply(self, parameters):
        """Post-set: everything takes effect now, except the amplitude (next stroke start)."""
        changes = changes_of(parameters)
        if not changes:
            return
        with self._lock:
            self._requested = self._requested.replace(**changes)
            old_rate = self._rig.effective.real_time_factor
            changed_now = self._rig.request(self._requested)
            effective = self._rig.effective
            if effective.real_time_factor != old_rate:
                now = time.monotonic()
                self._schedule.set_real_time_factor(effective.real_time_factor, now,
                                                    self._rig.steps)
                self._reanchor(now)
            if self._batch is not None:
                self._batch.append((changes, changed_now))
            else:
                self._report_changes([(changes, changed_now)])

    def _publish_parameters(self, settings, stamp_ns):
        self._parameters_pub.publish(parameter_event(self._fqn, settings, stamp_ns))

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
    def _reanchor(self, now):
        """(Under the lock.) The time base and the tick grid restart at ``now``."""
        self._pacer.reanchor(now)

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
        """One step of the pacing loop (:meth:`flapping_ros.rig.pacing.Pacer.tick` under the
        lock, then publishing and reporting); returns how long to wait before the next [s]."""
        with self._lock:
            now = time.monotonic()
            tick = self._pacer.tick(now, self._paused)
            effective = self._rig.effective
            for event in tick.events:   # (under the lock: rig/parameters events in time order)
                self._publish_parameters(effective, event.stamp_ns)
        for event in tick.events:
            self.get_logger().info(
                f'{event.kind} took effect at t = {event.stamp_ns * 1e-9:.6f} s')
        if tick.sample is not None:
            self._publish_or_count(tick.sample, effective)
            self._pacer.window.busy += time.monotonic() - now
        if tick.dropped is not None:
            self._report_drop(*tick.dropped)
        wait = tick.wait
        if tick.dropped is not None or now >= self._next_diagnostics:
            self._next_diagnostics = now + 1.0 / effective.diagnostics_rate_hz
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
                self._pacer.window.skipped += 1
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
        messages = self._messages
        forces = measured_forces(sample.lift_n, sample.drag_n, sample.steps,
                                 settings.force_noise_std, settings.force_bias,
                                 settings.noise_seed)
        messages.fill(sample, settings, forces)
        self._odom_pub.publish(messages.odom)
        for message, publisher in zip(messages.wrenches, self._wrench_pubs):
            publisher.publish(message)
        if self._clock_pub is not None:
            self._clock_pub.publish(messages.clock)
        self._viz.note(sample, settings, self._rig.resets)

    def _report(self, now):
        """(Under the lock.) What the diagnostics report now; opens a new window."""
        rig, schedule, window = self._rig, self._schedule, self._pacer.window
        settings, paused = rig.effective, self._paused
        sample = rig.sample()
        alpha, reynolds = rig.flow_state(sample)
        lag = schedule.lag(now, rig.steps) if not paused else 0.0
        keeping_up = (window.keeping_up(lag, 1.0 / settings.publish_rate_hz, paused)
                      and self._gap_from is None)
        anchor_wall, anchor_steps = schedule.anchor_point
        per_second = schedule.steps_per_sim_second
        report = RigReport(
            settings=settings, sample=sample, attack_angle=alpha, reynolds=reynolds,
            stroke_count=sample.steps // rig.steps_per_period,
            mean_speed=rig.stroke_average.mean_speed,
            strouhal=rig.stroke_average.strouhal(settings.amplitude),
            achieved_real_time_factor=window.real_time_factor(now, rig.steps, per_second),
            achieved_publish_rate_hz=window.publish_rate(now),
            max_tick_delay=window.late,
            mean_tick_time=window.busy / window.published if window.published else math.nan,
            keeping_up=keeping_up, lag=lag, max_lag=window.max_lag,
            window_dropped_sim_time=window.dropped / per_second,
            dropped_sim_time=schedule.dropped_steps / per_second,
            catch_up_limit=schedule.max_lag, missing_stamps=self._missing_stamps,
            last_gap=self._last_gap, paused=paused,
            amplitude_pending=rig.pending_amplitude, reset_pending=rig.reset_pending,
            resets=rig.resets, anchor_sim_time=rig.stamp_ns(anchor_steps) * 1e-9,
            anchor_wall_time=anchor_wall + self._wall_offset, started_at=self._started_at,
            conflict=self._graph_conflict)
        self._pacer.new_window(now)
        return report

    def _publish_diagnostics(self, now):
        with self._lock:
            report = self._report(now)
        status = rig_status(self._fqn, report)
        self._diagnostics_pub.publish(diagnostic_array(status, report.sample.stamp_ns))
        settings, sample = report.settings, report.sample
        if not report.keeping_up and now >= self._next_warning:
            self._next_warning = now + WARN_PERIOD
            self.get_logger().warning(
                f'cannot keep up with real_time_factor {settings.real_time_factor:g}: '
                f'achieved {report.achieved_real_time_factor:.3g}, lag {report.lag:.3g} s, '
                f'{report.dropped_sim_time:.6g} s of simulation time dropped so far; lower '
                'real_time_factor or publish_rate_hz')
        if now >= self._next_status:
            self._next_status = now + STATUS_PERIOD
            self.get_logger().info(
                f't = {sample.stamp_ns * 1e-9:.3f} s, stroke {report.stroke_count}, '
                f"U' = {report.mean_speed:.6g}, St = {report.strouhal:.6g}, "
                f'x = {sample.position_m[0]:.4g} m'
                + ('' if report.keeping_up else ', NOT keeping up'))


# --- command line ---------------------------------------------------------------------------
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
        for path in split_ros_args(argv)[1]:   # our clearer messages first, then rcl's parser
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
