"""Benchmark of the live rig: 1 kHz publishing, and the highest real-time factor at 100 Hz.

Starts ``flapping-ros sim`` in a child process (DDS on localhost, its own ROS_DOMAIN_ID) and
measures from a subscriber in this process:

1. at publish_rate_hz 1000 and real_time_factor 1, on odom, wrench/lift, wrench/drag,
   wrench/aero and /clock: the achieved rate of each topic, the inter-arrival jitter of odom
   (|gap - 1 ms|, p50 / p99), lost stamps, the end-to-end latency (from the wall-clock instant a
   stamped simulation instant was due, per the rig's time base in its diagnostics, to the
   subscriber's callback), and the node's CPU share from /proc/<pid>/stat;
2. at publish_rate_hz 100: the highest real_time_factor the node sustains (simulation time
   advancing at >= 98 % of wall x RTF over the window, no backlog dropped, ``keeping_up``).

Baseline, in this process: the bare physics loop (LiveRig.advance, the same fixed RK4 steps)
on one core, i.e. the real-time factor the node could reach if publishing cost nothing.

    python benchmarks/bench_sim.py [--seconds 10] [--domain 150] [--json]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.settings import SimSettings

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(os.path.dirname(HERE), 'config', 'sim.yaml')
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """utime + stime of a process [s] (/proc/<pid>/stat fields 14 and 15)."""
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def bare_stepper_rtf(seconds=1.0):
    """Real-time factor of the bare physics loop (f = 1 Hz, dt = 1e-3) in this process."""
    rig = LiveRig(SimSettings())
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        rig.advance(1000)
        steps += 1000
    per_second = steps / (time.perf_counter() - started)
    return per_second * 1e-3, 1.0 / per_second


class Listener:
    """Subscriber of one rig (this process, its own rclpy context)."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bench_sim_listener', context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.odom, self.diagnostics = [], []
        self.counts = {'wrench/lift': [], 'wrench/drag': [], 'wrench/aero': [], '/clock': []}
        self.node.create_subscription(Odometry, 'odom', self._on_odom, qos)
        for topic, store in self.counts.items():
            kind = Clock if topic == '/clock' else WrenchStamped
            self.node.create_subscription(kind, topic, lambda m, s=store: s.append(time.time()),
                                          qos, raw=True)
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diagnostics, 10)
        self.params = AsyncParameterClient(self.node, '/flapping_sim')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_odom(self, message):
        stamp = message.header.stamp
        self.odom.append((time.time(), stamp.sec * 1_000_000_000 + stamp.nanosec))

    def _on_diagnostics(self, message):
        self.diagnostics.append({kv.key: kv.value for kv in message.status[0].values})

    def wait(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise SystemExit(f'bench_sim: error: timed out waiting for {what}')
            time.sleep(0.02)

    def set(self, **values):
        future = self.params.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        self.wait(future.done, 10, 'a parameter change')
        results = future.result().results
        if not all(r.successful for r in results):
            raise SystemExit(f'bench_sim: error: {[r.reason for r in results]}')

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self.context.try_shutdown()


def measure_1khz(listener, pid, seconds):
    """Rates, jitter, latency and CPU share over ``seconds`` at 1 kHz (RTF 1)."""
    listener.wait(lambda: len(listener.odom) > 2000 and listener.diagnostics, 30,
                  'the rig at 1 kHz')
    n0 = len(listener.odom)
    counts0 = {topic: len(rows) for topic, rows in listener.counts.items()}
    cpu0, wall0, own0 = cpu_seconds(pid), time.time(), time.process_time()
    load0 = os.getloadavg()[0]
    time.sleep(seconds)
    cpu1, wall1, own1 = cpu_seconds(pid), time.time(), time.process_time()
    elapsed = wall1 - wall0
    odom = np.array(listener.odom[n0:], dtype=float)
    odom = odom[odom[:, 0] <= wall1]
    base = listener.diagnostics[-1]
    due = float(base['anchor_wall_time']) + (odom[:, 1] * 1e-9 - float(base['anchor_sim_time']))
    latency = odom[:, 0] - due
    gaps = np.diff(odom[:, 0])
    steps = np.diff(odom[:, 1]) / 1e6
    rates = {'odom': len(odom) / elapsed}
    for topic, rows in listener.counts.items():
        rates[topic] = len([t for t in rows[counts0[topic]:] if t <= wall1]) / elapsed
    return {
        'seconds': elapsed,
        'rate_hz': rates,
        'jitter_ms_p50': float(np.percentile(np.abs(gaps - 1e-3), 50) * 1e3),
        'jitter_ms_p99': float(np.percentile(np.abs(gaps - 1e-3), 99) * 1e3),
        'gap_ms_p50': float(np.percentile(gaps, 50) * 1e3),
        'gap_ms_p99': float(np.percentile(gaps, 99) * 1e3),
        'stamps_missing': int(np.sum(steps - 1)),
        'latency_ms_p50': float(np.percentile(latency, 50) * 1e3),
        'latency_ms_p99': float(np.percentile(latency, 99) * 1e3),
        'node_cpu_share': (cpu1 - cpu0) / elapsed,
        'listener_cpu_share': (own1 - own0) / elapsed,
        'load_average_1min': [load0, os.getloadavg()[0]],
    }


def sustained(listener, rtf, window):
    """Set the RTF at 100 Hz publishing and say whether the node keeps up over ``window`` s."""
    listener.set(real_time_factor=float(rtf))
    time.sleep(1.0)                                    # settle after the change
    n0, d0 = len(listener.odom), len(listener.diagnostics)
    time.sleep(window)
    rows = np.array(listener.odom[n0:], dtype=float)
    diagnostics = listener.diagnostics[d0:]
    if len(rows) < 10 or not diagnostics:
        return False, 0.0
    achieved = (rows[-1, 1] - rows[0, 1]) * 1e-9 / (rows[-1, 0] - rows[0, 0])
    dropped = float(diagnostics[-1]['dropped_sim_time']) > float(
        listener.diagnostics[d0 - 1]['dropped_sim_time'])
    keeping_up = all(d['keeping_up'] == 'true' for d in diagnostics[1:])
    return bool(achieved >= 0.98 * rtf and keeping_up and not dropped), float(achieved)


def highest_rtf(listener, window):
    """Largest RTF (a doubling search, then 5 bisections) the node sustains at 100 Hz."""
    listener.set(publish_rate_hz=100.0)
    good, bad, rtf, trail = 0.0, None, 10.0, []
    while bad is None and rtf <= 1e4:
        ok, achieved = sustained(listener, rtf, window)
        trail.append((rtf, achieved, ok))
        print(f'  RTF {rtf:8.1f}: achieved {achieved:8.1f} {"ok" if ok else "NOT sustained"}',
              flush=True)
        if ok:
            good, rtf = rtf, rtf * 2.0
        else:
            bad = rtf
    for _ in range(5 if bad else 0):
        rtf = 0.5 * (good + bad)
        ok, achieved = sustained(listener, rtf, window)
        trail.append((rtf, achieved, ok))
        print(f'  RTF {rtf:8.1f}: achieved {achieved:8.1f} {"ok" if ok else "NOT sustained"}',
              flush=True)
        good, bad = (rtf, bad) if ok else (good, rtf)
    return good, trail


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='measurement window at 1 kHz [s] (default 10)')
    parser.add_argument('--window', type=float, default=3.0,
                        help='window per real-time factor tried at 100 Hz [s] (default 3)')
    parser.add_argument('--domain', type=int, default=150, help='ROS_DOMAIN_ID (default 150)')
    parser.add_argument('--json', action='store_true', help='also print the figures as JSON')
    args = parser.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

    bare_rtf, step_cost = bare_stepper_rtf()
    print(f'baseline: bare physics loop {step_cost * 1e6:.1f} us/step = RTF {bare_rtf:.0f} '
          'on one core (f = 1 Hz, dt = 1e-3)', flush=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain), PYTHONUNBUFFERED='1')
    sim = os.path.join(os.path.dirname(sys.executable), 'flapping-ros')
    listener = Listener(args.domain)
    log = tempfile.TemporaryFile('w+')
    node = subprocess.Popen([sim, 'sim', '--ros-args', '--params-file', CONFIG,
                             '-p', 'publish_rate_hz:=1000.0', '-p', 'real_time_factor:=1.0'],
                            env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        print(f'1 kHz, RTF 1: measuring for {args.seconds:g} s ...', flush=True)
        khz = measure_1khz(listener, node.pid, args.seconds)
        rates = ', '.join(f'{topic} {rate:.1f}' for topic, rate in khz['rate_hz'].items())
        print(f'  achieved rate [Hz]: {rates}  (ratio to 1000: '
              f'{min(khz["rate_hz"].values()) / 1000.0:.3f} worst topic)')
        print(f'  inter-arrival jitter |gap - 1 ms|: p50 {khz["jitter_ms_p50"]:.3f} ms, '
              f'p99 {khz["jitter_ms_p99"]:.3f} ms; stamps missing: {khz["stamps_missing"]}')
        print(f'  end-to-end latency: p50 {khz["latency_ms_p50"]:.3f} ms, '
              f'p99 {khz["latency_ms_p99"]:.3f} ms')
        print(f'  node CPU share: {khz["node_cpu_share"] * 100:.1f} % of one core '
              f'(listener: {khz["listener_cpu_share"] * 100:.1f} %); load average '
              f'{khz["load_average_1min"][0]:.2f} -> {khz["load_average_1min"][1]:.2f} '
              f'on {os.cpu_count()} cores')
        print('100 Hz: highest sustained real-time factor ...', flush=True)
        best, trail = highest_rtf(listener, args.window)
        print(f'  highest sustained RTF at 100 Hz: {best:.0f} = {best / bare_rtf:.2f} x the '
              f'bare physics loop (RTF {bare_rtf:.0f})')
        if args.json:
            print(json.dumps({'baseline_rtf': bare_rtf, 'step_cost_us': step_cost * 1e6,
                              'one_khz': khz, 'highest_rtf_100hz': best,
                              'rtf_trail': trail}, indent=2))
    finally:
        node.terminate()
        try:
            code = node.wait(10)
        except subprocess.TimeoutExpired:
            node.kill()
            code = node.wait()
        listener.close()
    log.seek(0)
    err = log.read()
    if code != 0 or 'Traceback' in err:
        print(f'bench_sim: node exit code {code}\n{err[-2000:]}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
