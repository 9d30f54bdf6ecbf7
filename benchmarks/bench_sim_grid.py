"""Holes in the live rig's publish grid: run the sim at 1 kHz and count missing odom stamps.

Starts ``flapping-ros sim`` (from ``--repo``'s venv, default this checkout) in a child process
on its own ROS_DOMAIN_ID and takes ``/odom`` in this process with a lean subscriber (odom and
diagnostics only, reader history 10000, so the subscriber itself does not lose messages). It
prints the stamps received, the stamps of the 1 ms grid between the first and the last that
never arrived, and what the rig itself reported (reports with ``keeping_up`` false, the
dropped simulation time, ``missing_stamps``). The baseline is the same run of another checkout
(``--repo /work/main``) under the same load: its holes against this one's.

    python benchmarks/bench_sim_grid.py [--seconds 30] [--domain 160] [--repo PATH]
"""
import argparse
import os
import subprocess
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(repo, domain, seconds):
    """One run; returns a dict of figures (see module docstring)."""
    venv = os.path.join(repo, '.venv')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               AMENT_PREFIX_PATH=venv)
    sim = subprocess.Popen([os.path.join(venv, 'bin', 'flapping-ros'), 'sim', '--ros-args',
                            '-p', 'publish_rate_hz:=1000.0'], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('grid_probe', context=context)
    stamps, reports = [], []
    node.create_subscription(
        Odometry, '/odom',
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: reports.append({kv.key: kv.value for kv in m.status[0].values}), 10)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60
        while not stamps and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        load = os.getloadavg()[0]
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        sim.send_signal(2)
        sim.wait(20)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    received = sorted(set(stamps))
    last = reports[-1] if reports else {}
    return {'received': len(received),
            'missing': (received[-1] - received[0]) // 10**6 + 1 - len(received),
            'not_keeping_up': sum(r.get('keeping_up') == 'false' for r in reports),
            'reports': len(reports), 'dropped_sim_time': last.get('dropped_sim_time'),
            'missing_stamps': last.get('missing_stamps', 'n/a'),
            'load': (load, os.getloadavg()[0])}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--domain', type=int, default=160)
    parser.add_argument('--repo', default=HERE, help='checkout whose .venv runs the sim')
    args = parser.parse_args(argv)
    r = run(args.repo, args.domain, args.seconds)
    print(f'{args.repo}: {r["received"]} odom stamps, {r["missing"]} of the 1 ms grid missing; '
          f'the rig reported keeping_up false in {r["not_keeping_up"]}/{r["reports"]} '
          f'reports, dropped_sim_time {r["dropped_sim_time"]} s, missing_stamps '
          f'{r["missing_stamps"]}; load average {r["load"][0]:.1f} -> {r["load"][1]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
