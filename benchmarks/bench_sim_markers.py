"""Benchmark: the rig's own CPU and publish rate at 1 kHz with markers (and TF) on, against off.

Starts one ``flapping-ros sim`` (config/sim.yaml, publish_rate_hz 1000, real_time_factor 1) in a
child process on its own ROS_DOMAIN_ID, with a subscriber in this process on odom and markers
(a viewer). It then alternates measurement windows with ``markers_rate_hz`` 0 (baseline: no
markers, no /tf) and ``markers_rate_hz`` RATE (markers on, and TF where tf2_msgs imports),
off/on/off/on ..., so that both see the same machine load as far as possible. Per window: the
node's CPU share (utime + stime from /proc/<pid>/stat over the window) and the odom rate
received. Printed: every window, then the ratios on/off of the means (CPU, rate), and their
spread over the pairs.

    python benchmarks/bench_sim_markers.py [--seconds 4] [--pairs 6] [--rate 30] [--domain N]
"""
import argparse
import importlib.util
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from visualization_msgs.msg import MarkerArray

from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.markers import PathTrail, marker_scene, plate_pose
from flapping_ros.rig.settings import SimSettings
from flapping_ros.ros.markers import TRAIL_ID, TRAIL_RATE_HZ, marker_array

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(os.path.dirname(HERE), 'config', 'sim.yaml')
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """utime + stime of a process [s] (/proc/<pid>/stat fields 14 and 15)."""
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


class Viewer:
    """Counts odom and markers of one rig (this process, its own rclpy context)."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bench_markers_viewer', context=self.context)
        self.odom = self.markers = 0
        self.arrivals = []
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Odometry, 'odom', self._on_odom, qos, raw=True)
        self.node.create_subscription(MarkerArray, 'markers', self._on_markers, 10, raw=True)
        self.reports = []    # (monotonic time, achieved_publish_rate_hz) from the rig itself
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.params = AsyncParameterClient(self.node, '/flapping_sim')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_odom(self, _message):
        self.odom += 1
        self.arrivals.append(time.monotonic())

    def _on_diagnostics(self, message):
        for status in message.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.hardware_id == '/flapping_sim' and 'achieved_publish_rate_hz' in values:
                self.reports.append((time.monotonic(),
                                     float(values['achieved_publish_rate_hz'])))

    def _on_markers(self, _message):
        self.markers += 1

    def wait(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise SystemExit(f'bench_sim_markers: error: timed out waiting for {what}')
            time.sleep(0.02)

    def set(self, **values):
        self.wait(self.params.services_are_ready, 30, 'the parameter services')
        future = self.params.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        self.wait(future.done, 10, 'a parameter change')
        results = future.result().results
        if not all(r.successful for r in results):
            raise SystemExit(f'bench_sim_markers: error: {[r.reason for r in results]}')

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.thread.join(5)
        self.node.destroy_node()
        self.context.try_shutdown()


def build_cost(rate, real_time_factor=1.0, repeats=120):
    """Mean wall time to build and serialise one MarkerArray in this process [s], the trail in
    every k-th (as the rig sends them), and the trail length, for the default settings at
    ``real_time_factor`` (trail_strokes x rate / real_time_factor points, at most
    MAX_TRAIL_POINTS + 2)."""
    settings = SimSettings()
    rig, trail = LiveRig(settings), PathTrail(1e9 / settings.frequency)
    steps = max(1, round(settings.steps_per_period * real_time_factor / rate))
    for _ in range(int(settings.trail_strokes * rate / real_time_factor) + 5):
        rig.advance(steps)
        sample = rig.sample()
        trail.add(sample.stamp_ns, plate_pose(sample).position, int(settings.trail_strokes))
    array, every = None, max(1, round(rate / TRAIL_RATE_HZ))
    serialize_message(marker_array(marker_scene(sample, settings, trail, 0.05), 'odom'))  # warm
    started = time.perf_counter()
    for k in range(repeats):      # (as RigViz.send: the trail in every `every`-th array)
        with_trail = k % every == 0
        scene = marker_scene(sample, settings, trail, settings.marker_force_scale)
        array = marker_array(scene, 'odom', array, with_trail)
        serialize_message(array if with_trail else MarkerArray(markers=array.markers[:TRAIL_ID]))
    return (time.perf_counter() - started) / repeats, len(trail)


def window(viewer, pid, seconds):
    """Over ``seconds``: (node CPU share of one core, the rig's own publish rate [Hz] (mean of
    its diagnostics' achieved_publish_rate_hz in the window), odom rate received [Hz], markers
    rate received [Hz], p99 of the odom inter-arrival jitter |gap - 1 ms| here [ms])."""
    odom0, markers0, arrivals0 = viewer.odom, viewer.markers, len(viewer.arrivals)
    cpu0, wall0 = cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    cpu1, wall1 = cpu_seconds(pid), time.monotonic()
    elapsed = wall1 - wall0
    gaps = np.diff(viewer.arrivals[arrivals0:])
    jitter = float(np.percentile(np.abs(gaps - 1e-3), 99) * 1e3) if gaps.size else math.nan
    own = [rate for at, rate in list(viewer.reports) if wall0 + 0.5 < at <= wall1]
    return ((cpu1 - cpu0) / elapsed, statistics.fmean(own) if own else math.nan,
            (viewer.odom - odom0) / elapsed, (viewer.markers - markers0) / elapsed, jitter)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=4.0, help='per window [s] (default 4)')
    parser.add_argument('--pairs', type=int, default=6, help='off/on pairs (default 6)')
    parser.add_argument('--rate', type=float, default=30.0,
                        help='markers_rate_hz when on (default 30, the default of the rig)')
    parser.add_argument('--domain', type=int, default=random.randrange(160, 230),
                        help='ROS_DOMAIN_ID (default: a random one in 160..229, so that other '
                        'runs on the machine are not met)')
    args = parser.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    tf = importlib.util.find_spec('tf2_msgs') is not None
    print(f'markers on = markers_rate_hz {args.rate:g}, TF on /tf '
          f'{"on too" if tf else "off (tf2_msgs not importable)"}; off = markers_rate_hz 0; '
          f'{args.pairs} pairs of {args.seconds:g} s windows; {os.cpu_count()} cores, load '
          f'average {os.getloadavg()[0]:.2f}', flush=True)
    for rtf, what in ((1.0, 'real time'), (0.01, 'RTF 0.01, the longest trail')):
        cost, points = build_cost(args.rate, rtf)
        print(f'in this process, {what}: one MarkerArray (trail of {points} points in every '
              f'{max(1, round(args.rate / TRAIL_RATE_HZ))}th) built and serialised in '
              f'{cost * 1e6:.0f} us on average = {cost * args.rate * 100:.2f} % of one core at '
              f'{args.rate:g} Hz', flush=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain), PYTHONUNBUFFERED='1')
    sim = os.path.join(os.path.dirname(sys.executable), 'flapping-ros')
    viewer = Viewer(args.domain)
    log = tempfile.TemporaryFile('w+')
    node = subprocess.Popen([sim, 'sim', '--ros-args', '--params-file', CONFIG,
                             '-p', 'publish_rate_hz:=1000.0', '-p', 'real_time_factor:=1.0',
                             '-p', 'markers_rate_hz:=0.0'],
                            env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    rows = {'off': [], 'on': []}
    try:
        viewer.wait(lambda: viewer.odom > 2000, 60, 'the rig at 1 kHz')
        for pair in range(args.pairs):
            for mode, rate in (('off', 0.0), ('on', args.rate)):
                viewer.set(markers_rate_hz=rate)
                time.sleep(0.5)                               # settle after the change
                cpu, rate, odom_hz, markers_hz, jitter = window(viewer, node.pid, args.seconds)
                rows[mode].append((cpu, rate, jitter))
                print(f'  pair {pair + 1} {mode:>3}: node CPU {cpu * 100:5.1f} % of one core, '
                      f'publish rate {rate:7.1f} Hz (received here: odom {odom_hz:7.1f} Hz, '
                      f'jitter p99 {jitter:.2f} ms; markers {markers_hz:4.1f} Hz); load average '
                      f'{os.getloadavg()[0]:.2f}', flush=True)
    finally:
        node.terminate()
        try:
            code = node.wait(10)
        except subprocess.TimeoutExpired:
            node.kill()
            code = node.wait()
        viewer.close()
    log.seek(0)
    output = log.read()
    if code != 0 or 'Traceback' in output:
        print(f'bench_sim_markers: node exit code {code}\n{output[-2000:]}', file=sys.stderr)
        return 1
    mean = {mode: [statistics.fmean(column) for column in zip(*values)]
            for mode, values in rows.items()}
    cpu_ratio, rate_ratio = (mean['on'][i] / mean['off'][i] for i in range(2))
    pair_cpu = [on[0] / off[0] for off, on in zip(rows['off'], rows['on'])]
    pair_rate = [on[1] / off[1] for off, on in zip(rows['off'], rows['on'])]
    print(f'ratio on/off (means): node CPU {cpu_ratio:.3f} ({mean["off"][0] * 100:.1f} % -> '
          f'{mean["on"][0] * 100:.1f} %), publish rate {rate_ratio:.4f} ({mean["off"][1]:.1f} '
          f'-> {mean["on"][1]:.1f} Hz)')
    print(f'  per pair: CPU {", ".join(f"{r:.3f}" for r in pair_cpu)} (median '
          f'{statistics.median(pair_cpu):.3f}); publish rate '
          f'{", ".join(f"{r:.4f}" for r in pair_rate)} (median {statistics.median(pair_rate):.4f})')
    print(f'  odom inter-arrival jitter p99 received here (mean of windows): off '
          f'{mean["off"][2]:.2f} ms, on {mean["on"][2]:.2f} ms')
    within = abs(cpu_ratio - 1) <= 0.10 and abs(rate_ratio - 1) <= 0.10
    print(f'  within 10 %: {"yes" if within else "NO"} (on a shared machine: see the spread '
          'of the pairs, and repeat)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
