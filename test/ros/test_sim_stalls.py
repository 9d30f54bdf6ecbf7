"""The live rig under stalls: every stamp on the publish grid is published, or counted.

The node runs in its own process at 1 kHz (one physics step per message, dt / f = 1 ms) and is
frozen with SIGSTOP / SIGCONT, as a loaded machine would freeze it. A lean subscriber in the
test process (odom and diagnostics only, so it keeps up) collects every odom stamp; the
expected stamps are the integers of milliseconds between the first and the last received one
(the independent reference: the grid follows from dt, f and publish_rate_hz alone).
"""
import signal
import threading
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from helpers.processes import venv_bin, wait_until
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

pytestmark = [pytest.mark.ros, pytest.mark.live]

SIM = venv_bin('flapping-ros')
MS = 1_000_000


class StampProbe:
    """Odom stamps [ns] and diagnostics key/values of one rig, collected in a spinning thread."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('stall_probe', context=self.context)
        self.stamps, self.diagnostics = [], []
        stream = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Odometry, '/odom', self._on_odom, stream)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on_odom(self, message):
        stamp = message.header.stamp
        self.stamps.append(stamp.sec * 1_000_000_000 + stamp.nanosec)

    def _on_diag(self, message):
        status = message.status[0]
        self.diagnostics.append((status.level, status.message,
                                 {kv.key: kv.value for kv in status.values}))

    def wait_until(self, predicate, timeout, what):
        wait_until(predicate, timeout, what)

    def wait_stamp(self, stamp_ns, timeout=20.0):
        self.wait_until(lambda: self.stamps and self.stamps[-1] >= stamp_ns, timeout,
                        f'odom at {stamp_ns * 1e-9:.3f} s')

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self._thread.join(5)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def stamp_probe(ros_domain):
    made = []

    def _make():
        made.append(StampProbe(ros_domain))
        return made[-1]

    yield _make
    for item in made:
        item.close()


def start_rig(launch, *params):
    cmd = [SIM, 'sim', '--ros-args', '-p', 'publish_rate_hz:=1000.0',
           '-p', 'diagnostics_rate_hz:=10.0']
    for item in params:
        cmd += ['-p', item]
    return launch(cmd)


def stall(rig, seconds):
    """Freeze the node's process for ``seconds`` of wall time."""
    rig.signal(signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        rig.signal(signal.SIGCONT)


def missing_on_grid(stamps, step_ns=MS):
    """Grid stamps between the first and last received one that never arrived (sorted list)."""
    received = set(stamps)
    first, last = min(received), max(received)
    return [s for s in range(first, last + 1, step_ns) if s not in received]


@pytest.mark.slow
def test_stalls_up_to_the_catch_up_limit_lose_no_stamp(launch, stamp_probe):
    probe = stamp_probe()
    rig = start_rig(launch)
    probe.wait_until(lambda: len(probe.stamps) > 200 and probe.diagnostics, 30, 'odom')
    for seconds in (0.03, 0.08, 0.15, 0.3, 0.12):
        stall(rig, seconds)
        probe.wait_stamp(probe.stamps[-1] + 200 * MS)    # caught up and 0.2 s further
    end = probe.stamps[-1] + 300 * MS
    probe.wait_stamp(end)
    count = len(probe.diagnostics)
    probe.wait_until(lambda: len(probe.diagnostics) >= count + 2, 10, 'diagnostics after')
    stamps = list(probe.stamps)
    # In order, no duplicates, and every millisecond between the first and the last present.
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert missing_on_grid(stamps) == []
    assert len(stamps) > 1500
    kv = probe.diagnostics[-1][2]
    assert kv['missing_stamps'] == '0' and kv['last_gap_from'] == 'none'
    assert float(kv['dropped_sim_time']) == 0.0
    assert float(kv['catch_up_limit']) >= 0.5
    # The stalls were seen by the node (its largest lag in some window is that of a stall).
    assert max(float(d[2]['max_lag']) for d in probe.diagnostics) >= 0.2
    assert rig.proc.poll() is None and 'Traceback' not in rig.output


def test_a_stall_beyond_the_limit_is_flagged_and_leaves_no_hole(launch, stamp_probe):
    probe = stamp_probe()
    rig = start_rig(launch)
    probe.wait_until(lambda: len(probe.stamps) > 200 and probe.diagnostics, 30, 'odom')
    before = probe.stamps[-1]
    stall(rig, 1.6)
    probe.wait_stamp(before + 500 * MS)
    rig.wait_for(r'WARN.*stall', timeout=10)
    probe.wait_until(lambda: any(d[2]['keeping_up'] == 'false' for d in probe.diagnostics),
                     10, 'keeping_up false')
    probe.wait_stamp(probe.stamps[-1] + 300 * MS)
    stamps = list(probe.stamps)
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert missing_on_grid(stamps) == []
    kv = probe.diagnostics[-1][2]
    # The rig's clock stood still for the stall beyond the catch-up limit: dropped simulation
    # time (not stamps), reported at once with level WARN.
    warned = [d for d in probe.diagnostics if d[2]['keeping_up'] == 'false']
    assert warned[0][0] == b'\x01'
    limit = float(kv['catch_up_limit'])
    assert limit <= float(kv['dropped_sim_time']) <= 1.6 + 0.5
    assert kv['missing_stamps'] == '0'
    assert rig.proc.poll() is None


def test_a_state_that_cannot_be_published_is_counted_exactly(ros_domain):
    """In process: the node's odom publisher refuses the states in [100, 130) ms (an injected
    fault in front of the real rclpy publisher); those 15 stamps (500 Hz) are counted."""
    import os

    from flapping_ros.ros.runtime import init_context
    from flapping_ros.ros.sim_node import SimNode

    os.environ['ROS_DOMAIN_ID'] = str(ros_domain)
    try:
        context = init_context('sim', ['--ros-args', '-p', 'publish_rate_hz:=500.0',
                                       '-p', 'diagnostics_rate_hz:=20.0'])
    finally:
        del os.environ['ROS_DOMAIN_ID']
    stop = threading.Event()
    node = SimNode(stop, context)
    refused, diagnostics = [], []

    class Refusing:
        def __init__(self, publisher):
            self.publisher = publisher

        def publish(self, message):
            stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
            if 100 * MS <= stamp < 130 * MS:
                refused.append(stamp)
                raise RuntimeError('injected publish failure')
            self.publisher.publish(message)

    node._odom_pub = Refusing(node._odom_pub)
    listener = rclpy.create_node('stall_listener', context=context)
    listener.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: diagnostics.append((m.status[0].level,
                                      {kv.key: kv.value for kv in m.status[0].values})), 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(listener)
    try:
        node.start()
        deadline = time.monotonic() + 20
        while not any(float(kv['sim_time']) > 0.3 for _, kv in diagnostics):
            assert time.monotonic() < deadline and not node.failed
            executor.spin_once(timeout_sec=0.05)
    finally:
        stop.set()
        node.join()
        executor.shutdown()
        listener.destroy_node()
        node.destroy_node()
        context.try_shutdown()
    assert refused == list(range(100 * MS, 130 * MS, 2 * MS))
    kv = diagnostics[-1][1]
    assert int(kv['missing_stamps']) == len(refused) == 15
    assert (float(kv['last_gap_from']), float(kv['last_gap_to'])) == (0.098, 0.13)
    # At once: a WARN report stamped at the first state after the gap, keeping_up false.
    at_gap = [d for d in diagnostics if d[1]['sim_time'] == repr(0.13)]
    assert at_gap and at_gap[0][0] == b'\x01' and at_gap[0][1]['keeping_up'] == 'false'
