"""The live rig ``flapping_sim`` in a separate process, watched and driven over real DDS.

Each test starts the node with the ``launch`` fixture on its own ROS_DOMAIN_ID and listens
with a :class:`RigProbe` (rclpy in this process, its own context on the same domain).
Physics is checked against independent computations: the return-map terminal state (St),
scipy ``solve_ivp`` runs, the closed-form heave and Newton's second law on received messages.
"""
import math
import signal
import threading
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from helpers.processes import REPO, venv_bin, wait_until
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from flapping_ros.model.integrate import reference_run
from flapping_ros.model.return_map import terminal_state
from flapping_ros.rig.settings import SIM_PARAMETERS

pytestmark = pytest.mark.ros

SIM = venv_bin('flapping-ros')
CONFIG = f'{REPO}/config/sim.yaml'


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class RigProbe:
    """Subscribes to every topic of one rig and calls its services (rclpy, own context)."""

    def __init__(self, domain_id, namespace=''):
        self.ns = namespace.rstrip('/')
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('sim_test_probe', context=self.context)
        self.odom, self.clock, self.diagnostics, self.parameters = [], [], [], []
        self.wrench = {'lift': [], 'drag': [], 'aero': []}
        stream = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sub = self.node.create_subscription
        sub(Odometry, f'{self.ns}/odom', self._on_odom, stream)
        for part, store in self.wrench.items():
            sub(WrenchStamped, f'{self.ns}/wrench/{part}',
                lambda m, store=store: store.append(
                    (time.time(), ns_of(m.header.stamp), m.header.frame_id,
                     m.wrench.force.x, m.wrench.force.z)), stream)
        sub(Clock, '/clock', lambda m: self.clock.append((time.time(), ns_of(m.clock))),
            stream)
        # (Absolute /diagnostics for every rig: this rig's status is the one whose hardware_id
        # is its node's full name.)
        sub(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        sub(ParameterEvent, f'{self.ns}/rig/parameters', self._on_parameters, latched)
        self.fqn = f'{self.ns}/flapping_sim'
        self.params = AsyncParameterClient(self.node, self.fqn)
        self._reset = self.node.create_client(Trigger, f'{self.fqn}/reset')
        self._pause = self.node.create_client(SetBool, f'{self.fqn}/pause')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on_odom(self, m):
        p, v = m.pose.pose.position, m.twist.twist.linear
        self.covariance = (ns_of(m.header.stamp), list(m.pose.covariance),
                           list(m.twist.covariance))
        self.odom.append((time.time(), ns_of(m.header.stamp), p.x, p.z, v.x, v.z,
                          m.header.frame_id, m.child_frame_id))

    def _on_diagnostics(self, m):
        mine = [s for s in m.status if s.hardware_id == self.fqn]
        if not mine:
            return
        status = mine[0]
        assert status.name == f'{self.fqn}: rig', status.name
        self.diagnostics.append((ns_of(m.header.stamp), status.level, status.message,
                                 {kv.key: kv.value for kv in status.values}))

    def _on_parameters(self, m):
        values = {p.name: parameter_value_to_python(p.value) for p in m.new_parameters}
        self.parameters.append((ns_of(m.stamp), m.node, values))

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self.context.try_shutdown()
        self._thread.join(5)

    # --- waiting --------------------------------------------------------------------------
    def wait_until(self, predicate, timeout, what):
        wait_until(predicate, timeout, what)

    def wait_sim_time(self, seconds, timeout=30.0):
        """Wait until an odom message stamped at or after ``seconds`` [sim s] arrived."""
        self.wait_until(lambda: self.odom and self.odom[-1][1] >= seconds * 1e9, timeout,
                        f'odom at sim time {seconds} s')

    def wait_ready(self, timeout=20.0):
        self.wait_until(lambda: self.odom and self.parameters, timeout, 'odom and rig/parameters')
        self.wait_until(self.params.services_are_ready, timeout, 'parameter services')

    # --- services -------------------------------------------------------------------------
    def _call(self, future, timeout=10.0):
        self.wait_until(future.done, timeout, 'a service response')
        return future.result()

    def set(self, **values):
        """Set parameters one by one (like ``ros2 param set``); returns the results."""
        params = [Parameter(name, value=value) for name, value in values.items()]
        return self._call(self.params.set_parameters(params)).results

    def get(self, *names):
        response = self._call(self.params.get_parameters(list(names)))
        return [parameter_value_to_python(v) for v in response.values]

    def reset(self):
        assert self._reset.wait_for_service(10)
        return self._call(self._reset.call_async(Trigger.Request()))

    def pause(self, flag):
        assert self._pause.wait_for_service(10)
        return self._call(self._pause.call_async(SetBool.Request(data=flag)))

    # --- data -----------------------------------------------------------------------------
    def odom_array(self):
        """Received odom as arrays: receive time [UNIX s], stamp_ns, x, z, vx, vz (copy)."""
        rows = [r[:6] for r in list(self.odom)]
        return np.array(rows, dtype=float).T


@pytest.fixture
def probe(ros_domain):
    made = []

    def _probe(namespace=''):
        made.append(RigProbe(ros_domain, namespace))
        return made[-1]

    yield _probe
    for item in made:
        item.close()


def start_rig(launch, *params, args=(), config=True, namespace=None):
    """Launch ``flapping-ros sim`` with ``-p name:=value`` overrides."""
    cmd = [SIM, 'sim', *args, '--ros-args']
    if config:
        cmd += ['--params-file', CONFIG]
    for item in params:
        cmd += ['-p', item]
    if namespace:
        cmd += ['-r', f'__ns:={namespace}']
    return launch(cmd)


# --- independent references -------------------------------------------------------------------
CHORD, FREQ, SPAN, RHO = 0.05, 1.0, 0.25, 1000.0     # config/sim.yaml's rig


def dimensionless(odom):
    """t', x', y', v_x', v_y' from an odom array (see RigProbe.odom_array)."""
    return (odom[1] * 1e-9 * FREQ, odom[2] / CHORD, odom[3] / CHORD, odom[4] / (CHORD * FREQ),
            odom[5] / (CHORD * FREQ))


def reference_states(pieces, v0, times, x0=0.0):
    """scipy solve_ivp (rtol 1e-10) through [(t_start, t_end, M, A, Re_f)]: (x', v_x') at times.

    The rig's fixed RK4 steps (dt = 1e-3) agree with it to ~1e-6 relative (docs/model.md); a change
    applied one tick (>= 10 steps) early or late shows as > 1e-4.
    """
    times = np.asarray(times, dtype=float)
    x, v = x0, v0
    out = np.full((2, times.size), np.nan)
    out[:, times == pieces[0][0]] = np.array([[x0], [v0]])
    for t_start, t_end, mass, amplitude, re_f in pieces:
        mask = (times > t_start) & (times <= t_end)
        t_eval = np.append(times[mask], t_end)
        result = reference_run(mass, amplitude, re_f, t_end, v0=v, x0=x, t0=t_start,
                               t_eval=np.unique(t_eval))
        out[:, mask] = np.array([np.interp(times[mask], result.t, row) for row in result.y])
        x, v = result.y[0, -1], result.y[1, -1]
    return out


def settle_events(probe, count, timeout=10.0):
    probe.wait_until(lambda: len(probe.parameters) >= count, timeout,
                     f'{count} rig/parameters events')
    return probe.parameters[count - 1]


# --- tests ----------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.live
def test_every_topic_at_the_configured_rate_with_sim_time_stamps(launch, probe):
    p = probe()
    rig = start_rig(launch, 'publish_rate_hz:=500.0', 'real_time_factor:=2.0',
                    'diagnostics_rate_hz:=4.0')
    p.wait_ready()
    p.wait_sim_time(p.odom[-1][1] * 1e-9 + 5.0)    # 2.5 s of wall time
    t_end = time.time()
    t_start = t_end - 2.0
    # Every stream at 500 Hz (+-5 %), evenly stamped 4 physics steps = 4 ms apart.
    streams = {'odom': p.odom, 'clock': p.clock, **p.wrench}
    stamp_sets = {}
    for name, rows in streams.items():
        rows = [r for r in list(rows) if t_start <= r[0] <= t_end]
        assert len(rows) / 2.0 == pytest.approx(500.0, rel=0.05), name
        stamps = np.array([r[1] for r in rows])
        assert np.all(np.diff(stamps) > 0), name
        assert np.median(np.diff(stamps)) == 4_000_000, name
        stamp_sets[name] = set(stamps.tolist())
    common = set.intersection(*stamp_sets.values())
    assert len(common) > 0.95 * len(stamp_sets['odom'])
    odom = [r for r in p.odom]
    assert {(r[6], r[7]) for r in odom} == {('odom', 'plate')}
    assert {r[2] for rows in p.wrench.values() for r in rows} == {'plate'}
    # Simulation time = wall time x 2 from the rig's time base: no message arrives before its
    # simulated instant is due on the wall clock, and the delay does not drift.
    kv = p.diagnostics[-1][3]
    assert float(kv['anchor_sim_time']) == 0.0
    o = p.odom_array()
    delay = o[0] - (float(kv['anchor_wall_time']) + o[1] * 1e-9 / 2.0)
    assert delay.min() > -1e-3
    third = delay.size // 3
    assert abs(delay[:third].min() - delay[-third:].min()) < 5e-3
    assert np.median(delay) < 0.05
    # Heave is the paper's y' = A sin(2 pi t'), v_y' = 2 pi A cos(2 pi t'), in metres along z.
    t, _, y, _, vy = dimensionless(o)
    np.testing.assert_allclose(y, np.sin(2 * np.pi * t), atol=1e-12)
    np.testing.assert_allclose(vy, 2 * np.pi * np.cos(2 * np.pi * t), atol=1e-11)
    # The complete effective parameter set, latched, stamped at the start.
    stamp, node, values = p.parameters[0]
    assert (stamp, node) == (0, '/flapping_sim')
    expected = {name: spec.default for name, spec in SIM_PARAMETERS.items()}
    expected.update(publish_rate_hz=500.0, real_time_factor=2.0, diagnostics_rate_hz=4.0)
    assert values == expected
    # Diagnostics at about 4 Hz, with the dimensionless state of the message they are stamped at.
    diagnostics = list(p.diagnostics)
    assert len(diagnostics) >= 8
    by_stamp = {r[1]: r for r in odom}
    checked = 0
    for stamp, level, message, kv in diagnostics[1:]:
        assert level in (b'\x00', b'\x01'), message     # OK, or WARN (not keeping up)
        assert float(kv['re_f']) == 1e4 and float(kv['amplitude']) == 1.0
        assert float(kv['mass']) == 1.0
        assert float(kv['sim_time']) == stamp * 1e-9
        assert int(kv['stroke_count']) == stamp // 10**9
        if stamp in by_stamp:
            row = by_stamp[stamp]
            vx, vy = row[4] / CHORD, row[5] / CHORD
            assert float(kv['reynolds']) == pytest.approx(1e4 * math.hypot(vx, vy), rel=1e-9)
            alpha = math.atan(vy / vx)
            assert float(kv['attack_angle']) == pytest.approx(alpha, rel=1e-9)
            checked += 1
    assert checked >= 3
    for key in ('stroke_averaged_speed', 'strouhal', 'lag', 'achieved_real_time_factor'):
        assert key in diagnostics[-1][3]
    # Asked for far more than the machine can do, it says so (diagnostics and log) and drops
    # the backlog beyond 1 s instead of silently slowing down.
    assert p.set(real_time_factor=5000.0)[0].successful
    p.wait_until(lambda: p.diagnostics[-1][3]['keeping_up'] == 'false'
                 and float(p.diagnostics[-1][3]['dropped_sim_time']) > 0, 10, 'keeping_up false')
    level, message, kv = p.diagnostics[-1][1:]
    assert level == b'\x01' and 'not keeping up' in message
    assert float(kv['achieved_real_time_factor']) < 5000.0
    rig.wait_for('cannot keep up with real_time_factor 5000', timeout=10)
    assert rig.proc.poll() is None


@pytest.mark.slow
@pytest.mark.live
def test_flight_converges_to_the_strouhal_number_of_the_terminal_state(launch, probe):
    p = probe()
    start_rig(launch, 'real_time_factor:=25.0', 'publish_rate_hz:=100.0')
    p.wait_ready()
    p.wait_sim_time(45.0, timeout=60)
    # (DDS discovery may take a few seconds: use the last ten strokes received, after t' = 35.)
    p.wait_sim_time(p.odom[0][1] * 1e-9 + 10.5, timeout=60)
    end = math.floor(p.odom[-1][1] * 1e-9)
    p.wait_until(lambda: p.diagnostics and p.diagnostics[-1][0] >= (end - 1) * 1e9, 10,
                 'diagnostics')
    kv = p.diagnostics[-1][3]
    t, x, _, _, _ = dimensionless(p.odom_array())
    st_model = terminal_state(1.0, 1.0, 1e4).strouhal     # what `flapping-ros solve` prints
    # Stroke-averaged speed U' from the received positions at the stroke starts end-10, end-5,
    # end (interpolated between messages when a stamp is not exactly there).
    starts = [end - 10.0, end - 5.0, end]
    assert starts[0] >= 35.0 and np.max(np.diff(t[t >= starts[0] - 1.0])) <= 1.0
    x_at = np.interp(starts, t, x)
    u1, u2 = (x_at[1] - x_at[0]) / 5.0, (x_at[2] - x_at[1]) / 5.0
    assert u2 == pytest.approx(u1, rel=2e-3)             # settled
    strouhal = 2.0 * 1.0 / u2                            # St = 2 A / U'
    assert strouhal == pytest.approx(st_model, rel=0.01)
    # The node's own running estimate agrees.
    assert float(kv['strouhal']) == pytest.approx(st_model, rel=0.01)
    assert kv['keeping_up'] == 'true' or float(kv['dropped_sim_time']) == 0.0


@pytest.mark.slow
@pytest.mark.live
def test_trajectory_does_not_depend_on_publish_rate(launch, probe):
    from flapping_ros.rig.engine import LiveRig
    from flapping_ros.rig.settings import SimSettings
    fast, slow = probe('/fast'), probe('/slow')
    common = ['real_time_factor:=4.0', 're_f:=300.0', 'initial_speed:=0.5']
    start_rig(launch, 'publish_rate_hz:=400.0', *common, namespace='/fast')
    start_rig(launch, 'publish_rate_hz:=37.0', 'publish_clock:=false', *common,
              namespace='/slow')
    fast.wait_ready()
    slow.wait_ready()
    slow.wait_sim_time(slow.odom[0][1] * 1e-9 + 8.0)
    fast.wait_sim_time(slow.odom[-1][1] * 1e-9)
    # Each probe may have joined its rig late (discovery under load), so at least 3 sim
    # seconds of /fast are awaited before the rates are compared.
    fast.wait_sim_time(fast.odom[0][1] * 1e-9 + 3.0)
    a, b = fast.odom_array(), slow.odom_array()
    assert len(b[0]) > 30
    # stamps per simulated second: 400 / 4 on /fast, 37 / 4 on /slow
    assert (len(a[1]) - 1) / np.ptp(a[1]) * 1e9 == pytest.approx(100.0, rel=0.02)
    assert (len(b[1]) - 1) / np.ptp(b[1]) * 1e9 == pytest.approx(9.25, rel=0.02)
    # 10 steps per tick on /fast, 108.1 on /slow: the same states at the same stamps, bit for
    # bit, as one offline run of the same fixed steps.
    offline = LiveRig(SimSettings().replace(re_f=300.0, initial_speed=0.5))
    for odom in (a, b):
        expected = []
        for stamp in odom[1]:
            offline_steps = int(round(stamp * 1e-6))       # dt / f = 1 ms per step
            if offline_steps < offline.steps:
                offline = LiveRig(SimSettings().replace(re_f=300.0, initial_speed=0.5))
            offline.advance(offline_steps - offline.steps)
            s = offline.sample()
            expected.append((*s.position_m, *s.velocity_m_s))
        np.testing.assert_array_equal(odom[2:6], np.array(expected).T)
    shared, ia, ib = np.intersect1d(a[1], b[1], return_indices=True)
    assert shared.size >= 3
    np.testing.assert_array_equal(a[2:, ia], b[2:, ib])
    # ... and that is the solve_ivp trajectory.
    t, x, _, vx, _ = dimensionless(b)
    reference = reference_states([(0.0, t[-1], 1.0, 1.0, 300.0)], 0.5, t)
    np.testing.assert_allclose(np.vstack([x, vx]), reference, rtol=1e-5, atol=1e-8)
    # /slow does not publish /clock (publish_clock false): all clock stamps are /fast's.
    assert {c[1] for c in fast.clock} <= set(a[1].astype(np.int64).tolist()) | {
        c[1] for c in fast.clock if c[1] > a[1][-1] or c[1] < a[1][0]}
    assert fast.parameters[0][1] == '/fast/flapping_sim'
    assert slow.parameters[0][2]['publish_rate_hz'] == 37.0


@pytest.mark.slow
@pytest.mark.live
def test_forces_are_consistent_with_the_motion(launch, probe):
    p = probe()
    start_rig(launch, 'publish_rate_hz:=500.0', 'real_time_factor:=1.0', 'initial_speed:=5.0',
              'mass:=2.0')
    p.wait_ready()
    p.wait_sim_time(p.odom[0][1] * 1e-9 + 2.0)
    odom = {r[1]: r for r in list(p.odom)}
    wrench = {part: {r[1]: r for r in list(rows)} for part, rows in p.wrench.items()}
    stamps = sorted(set(odom) & set(wrench['lift']) & set(wrench['drag']) & set(wrench['aero']))
    assert len(stamps) > 500
    m_eff = 2.0 * RHO * CHORD ** 2 * SPAN               # (m + m11) span = M rho l^2 s [kg]
    values = p.parameters[0][2]
    assert (values['mass'], values['chord'], values['span'], values['density']) == (
        2.0, CHORD, SPAN, RHO)
    h = 2_000_000                                        # 2 steps per tick at RTF 1, 500 Hz
    available = set(stamps)
    checked, worst, scale = 0, 0.0, 0.0
    for now in stamps:
        lift, drag, aero = (np.array(wrench[k][now][3:5]) for k in ('lift', 'drag', 'aero'))
        v = np.array(odom[now][4:6])
        speed = np.hypot(*v)
        # Drag opposite to the velocity, lift perpendicular to it, aero their sum.
        assert abs(drag[0] * v[1] - drag[1] * v[0]) <= 1e-9 * np.hypot(*drag) * speed
        assert drag @ v < 0
        assert abs(lift @ v) <= 1e-9 * np.hypot(*lift) * speed
        np.testing.assert_allclose(aero, drag + lift, rtol=1e-12, atol=1e-15)
        # Newton: F_x = (m + m11) dv_x/dt, dv_x/dt by the 5-point central difference.
        around = [now + k * h for k in (-2, -1, 1, 2)]
        if not available.issuperset(around):
            continue
        vm2, vm1, vp1, vp2 = (odom[stamp][4] for stamp in around)
        accel = (vm2 - 8.0 * vm1 + 8.0 * vp1 - vp2) / (12.0 * h * 1e-9)
        worst = max(worst, abs(aero[0] - m_eff * accel))
        scale = max(scale, abs(aero[0]))
        checked += 1
    assert checked > 300 and scale > 1e-3
    assert worst <= 1e-3 * scale


@pytest.mark.slow
@pytest.mark.live
def test_re_f_10_stays_stationary(launch, probe):
    from flapping_ros.model.stability import stationary_multiplier
    p = probe()
    start_rig(launch, 're_f:=10.0', 'real_time_factor:=10.0', 'publish_rate_hz:=100.0')
    p.wait_ready()
    p.wait_sim_time(max(13.0, p.odom[0][1] * 1e-9 + 4.0))
    t, x, y, vx, _ = dimensionless(p.odom_array())
    assert np.max(np.abs(x)) < 0.05                           # chords: it never leaves
    np.testing.assert_allclose(y, np.sin(2 * np.pi * t), atol=1e-12)   # while it flaps
    # v_x' decays by the Floquet multiplier lambda_0^2 per stroke: v(t' + 1) / v(t') for every
    # pair of messages one period apart (any phase: the linearised dynamics is scalar).
    stamps = np.round(t * 1000).astype(np.int64)
    index = {stamp: i for i, stamp in enumerate(stamps)}
    pairs = [(i, index[stamp + 1000]) for i, stamp in enumerate(stamps)
             if stamp >= 3000 and stamp + 1000 in index]
    assert len(pairs) >= 20 and abs(vx[-1]) < 1e-3 * 0.01
    ratios = np.array([vx[j] / vx[i] for i, j in pairs])
    np.testing.assert_allclose(ratios, stationary_multiplier(1.0, 1.0, 10.0) ** 2, rtol=1e-3)
    p.wait_until(lambda: p.diagnostics and p.diagnostics[-1][0] >= 8e9, 10, 'diagnostics')
    assert p.diagnostics[-1][2].startswith('stationary')


@pytest.mark.slow
@pytest.mark.live
def test_live_re_f_and_amplitude_changes_take_effect_as_specified(launch, probe):
    p = probe()
    start_rig(launch, 're_f:=300.0', 'real_time_factor:=10.0', 'publish_rate_hz:=200.0',
              'initial_speed:=0.5')
    p.wait_ready()
    p.wait_sim_time(p.odom[0][1] * 1e-9 + 1.3)
    p.wait_until(lambda: p.diagnostics, 10, 'diagnostics')
    kv = p.diagnostics[-1][3]

    def due(wall):   # the rig's time base: simulation time due at a wall-clock time [ns]
        return (float(kv['anchor_sim_time']) + (wall - float(kv['anchor_wall_time'])) * 10.0) * 1e9

    before = p.odom[-1][1]
    assert p.set(re_f=1e4)[0].successful
    replied = time.time()
    s1, _, values = settle_events(p, 2)
    assert values['re_f'] == 1e4 and values['amplitude'] == 1.0
    # At once: after the last state seen before the request, before the reply came back.
    assert before <= s1 <= due(replied)
    p.wait_sim_time(s1 * 1e-9 + 3.2)
    before = p.odom[-1][1]
    assert p.set(amplitude=0.5)[0].successful
    replied = time.time()
    assert p.get('amplitude') == [0.5]                 # the ROS parameter changes at once ...
    s2, _, values = settle_events(p, 3)
    assert values['amplitude'] == 0.5 and values['re_f'] == 1e4
    # ... the rig at the next stroke start after the request.
    assert s2 % 10**9 == 0 and before < s2 <= due(replied) + 1e9
    p.wait_sim_time(s2 * 1e-9 + 2.0)
    t, x, y, vx, _ = dimensionless(p.odom_array())
    t1, t2 = s1 * 1e-9, s2 * 1e-9
    amplitude = np.where(t <= t2, 1.0, 0.5)
    np.testing.assert_allclose(y, amplitude * np.sin(2 * np.pi * t), atol=1e-12)
    reference = reference_states([(0.0, t1, 1.0, 1.0, 300.0), (t1, t2, 1.0, 1.0, 1e4),
                                  (t2, t[-1], 1.0, 0.5, 1e4)], 0.5, t)
    np.testing.assert_allclose(np.vstack([x, vx]), reference, rtol=1e-5, atol=1e-9)
    # Bit for bit the fixed steps with re_f changed at step s1 and A at step s2, and not one
    # tick (50 steps) or one stroke earlier or later.
    from flapping_ros.rig.engine import LiveRig
    from flapping_ros.rig.settings import SimSettings
    o = p.odom_array()

    def offline_x(re_f_step, amplitude_request_step, end_step):
        settings = SimSettings().replace(re_f=300.0, initial_speed=0.5)
        rig = LiveRig(settings)
        rig.advance(re_f_step)
        rig.request(settings.replace(re_f=1e4))
        rig.advance(amplitude_request_step - rig.steps)
        rig.request(settings.replace(re_f=1e4, amplitude=0.5))   # waits for a stroke start
        rig.advance(end_step - rig.steps)
        return rig.sample().position_m[0]

    n1, n2, end = s1 // 10**6, s2 // 10**6, int(o[1][-1]) // 10**6
    assert offline_x(n1, n2 - 1, end) == o[2][-1]
    for wrong in ((n1 - 50, n2 - 1), (n1 + 50, n2 - 1), (n1, n2 - 1001), (n1, n2)):
        assert offline_x(*wrong, end) != o[2][-1], wrong


@pytest.mark.live
def test_bad_values_are_refused_while_the_rig_runs_on(launch, probe):
    p = probe()
    start_rig(launch, 'real_time_factor:=5.0', 'publish_rate_hz:=200.0')
    p.wait_ready()
    count = len(p.odom)
    bad = [('re_f', math.nan), ('re_f', math.inf), ('re_f', -1.0), ('re_f', 'fast'),
           ('re_f', True), ('amplitude', 0.0), ('mass', 1e-3), ('alpha_s', 0.0),
           ('dt', 0.002), ('chord', 0.1), ('publish_rate_hz', 0.5), ('publish_clock', 3)]
    started = time.time()
    for name, value in bad:
        result = p.set(**{name: value})[0]
        assert not result.successful, (name, value)
        assert result.reason and '\n' not in result.reason, result.reason
        assert name in result.reason or 'type' in result.reason, result.reason
    finished = time.time()
    assert p.get('re_f', 'amplitude', 'mass', 'alpha_s', 'dt', 'chord') == [
        1e4, 1.0, 1.0, SIM_PARAMETERS['alpha_s'].default, 1e-3, 0.05]
    assert len(p.parameters) == 1                               # nothing took effect
    # It published all along: no gap in the stream while the values were refused.
    recv = np.array([r[0] for r in p.odom[count:]])
    during = recv[(recv >= started) & (recv <= finished)]
    assert during.size > 0.5 * 200 * (finished - started)
    assert np.max(np.diff(recv)) < 0.5
    # An integer, as `ros2 param set /flapping_sim re_f 100` sends it, is a valid value.
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rclpy.parameter import get_parameter_value
    as_cli = Parameter.from_parameter_msg(ParameterMsg(name='re_f',
                                                       value=get_parameter_value('100')))
    assert as_cli.type_ == Parameter.Type.INTEGER
    assert p._call(p.params.set_parameters([as_cli])).results[0].successful
    assert p.get('re_f') == [100.0]
    assert settle_events(p, 2)[2]['re_f'] == 100.0


@pytest.mark.slow
@pytest.mark.live
def test_pause_and_reset(launch, probe):
    p = probe()
    start_rig(launch, 'real_time_factor:=10.0', 'publish_rate_hz:=200.0')
    p.wait_ready()
    p.wait_sim_time(21.3)
    response = p.pause(True)
    assert response.success and response.message.startswith('paused at t = ')
    paused_stamp = round(float(response.message.split()[-2]) * 1e9)
    time.sleep(0.7)                                    # nothing new may come while paused
    count = len(p.odom)
    assert max(r[1] for r in p.odom) <= paused_stamp
    assert max(c[1] for c in p.clock) <= paused_stamp
    assert p.diagnostics[-1][3]['paused'] == 'true'
    assert p.pause(True).message == 'already paused'
    assert p.pause(False).success
    p.wait_until(lambda: p.odom[-1][1] > paused_stamp, 5, 'odom after resume')
    # Simulation time resumes where it stopped (no jump for the paused wall time).
    first_after = min(r[1] for r in p.odom[count:] if r[1] > paused_stamp)
    assert first_after - paused_stamp <= 10**9     # a few ticks, not the 7 s of the paused wall
    # Reset: the initial condition (x = 0, v_x' = 0.01) at the next stroke start.
    x_before = p.odom[-1][2]
    assert x_before > 1.0                              # it was flying (metres)
    response = p.reset()
    assert response.success and 'next stroke start' in response.message
    s_reset, _, values = settle_events(p, 2)
    assert s_reset % 10**9 == 0 and values == p.parameters[0][2]
    p.wait_sim_time(s_reset * 1e-9 + 3.0)
    t, x, _, vx, _ = dimensionless(p.odom_array())
    after = t >= s_reset * 1e-9
    shifted = t[after] - s_reset * 1e-9
    assert shifted[0] == 0.0 and (x[after][0], vx[after][0]) == (0.0, 0.01)
    reference = reference_states([(0.0, shifted[-1], 1.0, 1.0, 1e4)], 0.01, shifted)
    np.testing.assert_allclose(np.vstack([x[after], vx[after]]), reference, rtol=1e-5,
                               atol=1e-8)
    assert np.all(x[~after][-20:] > 1.0 / CHORD)


@pytest.mark.live
def test_sigterm_and_sigint_stop_the_node_cleanly(launch, probe):
    probes = {sig: probe(f'/{sig.name.lower()}') for sig in (signal.SIGTERM, signal.SIGINT)}
    rigs = {sig: start_rig(launch, 'publish_rate_hz:=200.0', namespace=f'/{sig.name.lower()}')
            for sig in probes}
    for sig, rig in rigs.items():
        probes[sig].wait_ready()
    for sig, rig in rigs.items():
        rig.signal(sig)
    for sig, rig in rigs.items():
        assert rig.wait(10) == 0, rig.output
        assert 'Traceback' not in rig.output and 'stopped at t =' in rig.output, rig.output


@pytest.mark.parametrize('case', ['yaml', 'missing', 'structure', 'type', 'range', 'dt',
                                  'ros_args', 'own_args'])
def test_bad_command_line_input_is_one_line(case, launch, tmp_path):
    files = {'yaml': 'flapping_sim:\n  ros__parameters:\n    re_f: [1, 2\n',
             'structure': '- re_f\n- 100\n',
             'type': '/**/flapping_sim:\n  ros__parameters:\n    re_f: fast\n'}
    cmd = [SIM, 'sim']
    if case in files:
        path = tmp_path / 'p.yaml'
        path.write_text(files[case])
        cmd += ['--ros-args', '--params-file', path]
    cmd += {'missing': ['--ros-args', '--params-file', tmp_path / 'none.yaml'],
            'range': ['--ros-args', '-p', 'amplitude:=-1.0'],
            'dt': ['--ros-args', '-p', 'dt:=0.003'],
            'ros_args': ['--ros-args', '--no-such-flag'],
            'own_args': ['--duration', 'soon']}.get(case, [])
    expect = {'yaml': 'not valid YAML', 'missing': 'no such file', 'structure': 'mapping',
              'type': 're_f must be a number', 'range': 'amplitude = -1 is out of range',
              'dt': 'does not divide a quarter stroke', 'ros_args': 'bad ROS arguments',
              'own_args': '--duration'}[case]
    process = launch(cmd)
    assert process.wait(30) == 2
    lines = [line for line in process.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith('flapping-ros sim: error: '), lines
    assert expect in lines[0]


@pytest.mark.slow
@pytest.mark.live
def test_installed_sim_executable_from_a_colcon_build(colcon_install, launch, ros_env, probe):
    from helpers.processes import installed_env
    exe = colcon_install / 'lib' / 'flapping_ros' / 'sim'
    config = colcon_install / 'share' / 'flapping_ros' / 'config' / 'sim.yaml'
    assert exe.is_file() and config.is_file()
    p = probe()
    rig = launch([exe, '--ros-args', '--params-file', config, '-p', 'real_time_factor:=5.0',
                  '-p', 'publish_rate_hz:=100.0'], env=installed_env(colcon_install, ros_env))
    p.wait_ready()
    p.wait_sim_time(2.0)
    assert p.parameters[0][2]['re_f'] == 1e4
    bad = launch([exe, '--ros-args', '-p', 're_f:=nan'],
                 env=installed_env(colcon_install, ros_env))
    assert bad.wait(30) == 2
    assert bad.output.strip().startswith('sim: error: bad start-up parameter: re_f'), bad.output
    rig.signal(signal.SIGTERM)
    assert rig.wait(10) == 0 and 'Traceback' not in rig.output


def _clock_publishers(p):
    return sorted((i.node_namespace, i.node_name)
                  for i in p.node.get_publishers_info_by_topic('/clock'))


@pytest.mark.slow
@pytest.mark.live
def test_frames_covariance_and_clock_of_rigs_side_by_side(launch, probe):
    root, rig2 = probe(), probe('/rig2')
    first = start_rig(launch, 'publish_rate_hz:=100.0')
    root.wait_ready()
    second = start_rig(launch, 'publish_rate_hz:=100.0', 'publish_clock:=false',
                       'pose_covariance:=4e-06', 'twist_covariance:=2.5e-05',
                       namespace='/rig2')
    rig2.wait_ready()
    # Frames: prefixed by the namespace under /rig2, unchanged at the root.
    assert {(r[6], r[7]) for r in list(rig2.odom)} == {('rig2/odom', 'rig2/plate')}
    assert {r[2] for rows in rig2.wrench.values() for r in rows} == {'rig2/plate'}
    assert {(r[6], r[7]) for r in list(root.odom)} == {('odom', 'plate')}
    assert {r[2] for rows in root.wrench.values() for r in rows} == {'plate'}
    assert rig2.get('frame_prefix') == ['rig2/'] and root.get('frame_prefix') == ['']
    assert rig2.parameters[0][2]['frame_prefix'] == 'rig2/'
    # Covariance: the parameters on the diagonals, 0 elsewhere (defaults 1e-9 at the root).
    for p, pose, twist in ((rig2, 4e-6, 2.5e-5), (root, 1e-9, 1e-9)):
        _, pose_cov, twist_cov = p.covariance
        assert np.array_equal(np.array(pose_cov).reshape(6, 6), np.eye(6) * pose)
        assert np.array_equal(np.array(twist_cov).reshape(6, 6), np.eye(6) * twist)
    # Live covariance; read-only frame_prefix and publish_clock; a variance of 0 refused.
    assert rig2.set(pose_covariance=1e-4)[0].successful
    rig2.wait_until(lambda: rig2.covariance[1][0] == 1e-4, 10, 'the new pose covariance')
    assert np.array_equal(np.array(rig2.covariance[1]).reshape(6, 6), np.eye(6) * 1e-4)
    for name, value in (('frame_prefix', 'x/'), ('publish_clock', True),
                        ('pose_covariance', 0.0), ('twist_covariance', -1.0)):
        result = rig2.set(**{name: value})[0]
        assert not result.successful and result.reason, (name, result)
    # /clock: the /rig2 rig (publish_clock false) has no /clock publisher at all.
    root.wait_until(lambda: ('/rig2', 'flapping_sim') in {
        (i.node_namespace, i.node_name)
        for i in root.node.get_publishers_info_by_topic('/rig2/odom')}, 10, '/rig2 discovered')
    assert _clock_publishers(root) == [('/', 'flapping_sim')]
    # A third rig that publishes /clock too: it warns at start naming the first, and the
    # first warns about it (its graph check).
    third = start_rig(launch, 'publish_rate_hz:=100.0', namespace='/rig3')
    third.wait_for(r'/clock already has another publisher \(node /flapping_sim\)', timeout=20)
    first.wait_for(r'/clock already has another publisher \(node /rig3/flapping_sim\)',
                   timeout=20)
    assert 'another publisher' not in second.output     # it does not publish /clock
    assert first.proc.poll() is None and second.proc.poll() is None
