"""Recording the live rig at 1 kHz on all its topics, and analysing the recording.

Runs, on a private ROS domain with DDS on localhost, the rig (``sim``, real time, publishing
odom, three wrenches and /clock at 1 kHz, diagnostics, rig/parameters) with ``record`` and,
as the baseline in the same run, a plain rclpy subscriber (SingleThreadedExecutor, raw
messages, counting only) on the same topics. After ``--duration`` seconds (default 60) it stops
the recorder with SIGINT and reports, per fast topic, the messages the rig published while the
recorder listened (from the publisher's DDS sequence numbers) against the messages in the bag,
the bag size per minute, the CPU share of the recorder and of the baseline subscriber, and
the time ``flapping-ros analyze`` needs for the bag against decoding its odom messages with
mcap_ros2 (the library a user would otherwise reach for).

    python benchmarks/bench_record.py [--duration 60] [--keep DIR]
"""
import argparse
import ast
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

FAST = ('/odom', '/wrench/lift', '/wrench/drag', '/wrench/aero', '/clock')

BASELINE = textwrap.dedent('''
    import signal, sys, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from nav_msgs.msg import Odometry
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('baseline_subscriber')
    counts = {}
    def make(topic, kind):
        counts[topic] = 0
        def callback(message, topic=topic):
            counts[topic] += 1
        node.create_subscription(kind, topic, callback,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                                 raw=True)
    make('/odom', Odometry)
    for part in ('lift', 'drag', 'aero'):
        make('/wrench/' + part, WrenchStamped)
    make('/clock', Clock)
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    print('baseline ready', flush=True)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.05)
    print('baseline counts', counts, flush=True)
''')


def cpu_seconds(pid):
    """utime + stime of a process [s] from /proc."""
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait_for_line(process, text, timeout=30.0):
    deadline = time.monotonic() + timeout
    lines = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise RuntimeError(f'{text!r} not seen; got:\n{"".join(lines)}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='seconds of recording')
    parser.add_argument('--keep', help='keep the bag in this directory')
    args = parser.parse_args()
    bindir = os.path.dirname(sys.executable)
    env = dict(os.environ, ROS_DOMAIN_ID=str(170 + os.getpid() % 30),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
               RCUTILS_LOGGING_BUFFERED_STREAM='0', MPLBACKEND='Agg',
               AMENT_PREFIX_PATH=os.pathsep.join(
                   p for p in (os.path.dirname(bindir), os.environ.get('AMENT_PREFIX_PATH'))
                   if p))
    work = tempfile.mkdtemp(prefix='bench_record_')
    bag = os.path.join(work, 'bench')
    processes = []

    def start(cmd):
        process = subprocess.Popen(cmd, env=env, cwd=work, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        processes.append(process)
        return process

    try:
        recorder = start([os.path.join(bindir, 'record'), '-o', bag])
        baseline = start([sys.executable, '-c', BASELINE])
        wait_for_line(baseline, 'baseline ready')
        wait_for_line(recorder, 'recording to')
        sim = start([os.path.join(bindir, 'sim'), '--ros-args', '-p', 'real_time_factor:=1.0',
                     '-p', 'publish_rate_hz:=1000.0'])
        wait_for_line(recorder, 'subscribed to /clock', timeout=60)
        print(f'recording {args.duration:g} s of the rig at 1 kHz ...', flush=True)
        cpu0 = {p.pid: cpu_seconds(p.pid) for p in (recorder, baseline, sim)}
        wall0 = time.monotonic()
        time.sleep(args.duration)
        wall = time.monotonic() - wall0
        cpu = {p.pid: cpu_seconds(p.pid) - cpu0[p.pid] for p in (recorder, baseline, sim)}
        recorder.send_signal(signal.SIGINT)
        baseline.send_signal(signal.SIGINT)
        report = recorder.communicate(timeout=60)[0]
        baseline_out = baseline.communicate(timeout=60)[0]
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=60)
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()

    from flapping_ros.bag.reader import BagReader
    reader = BagReader(bag)
    first, last, count = {}, {}, {}
    for message in reader.messages(list(FAST), in_log_time_order=False):
        topic = message.topic
        first.setdefault(topic, message.sequence)
        last[topic] = message.sequence
        count[topic] = count.get(topic, 0) + 1
    span = (reader.last_log_time - min(m.log_time for m in reader.messages(['/odom']))) / 1e9
    counts_line = [line for line in baseline_out.splitlines() if 'baseline counts' in line]
    baseline_counts = {}
    if counts_line:
        baseline_counts = ast.literal_eval(counts_line[0].split("counts", 1)[1].strip())
    print(f'\n{"topic":<14} {"published":>10} {"recorded":>10} {"lost":>6} {"rate [Hz]":>10} '
          f'{"baseline got":>13}')
    for topic in FAST:
        published = last[topic] - first[topic] + 1
        print(f'{topic:<14} {published:>10} {count[topic]:>10} {published - count[topic]:>6} '
              f'{(count[topic] - 1) / span:>10.1f} {baseline_counts.get(topic, 0):>13}')
    size = os.path.getsize(reader.mcap_path)
    print(f'\nbag: {reader.message_count} messages, {size / 1e6:.2f} MB for {span:.1f} s: '
          f'{size / 1e6 / span * 60:.2f} MB per minute (zstd chunks)')
    print(f'CPU share over {wall:.1f} s (of one core): recorder '
          f'{100 * cpu[recorder.pid] / wall:.1f} %, '
          f'baseline subscriber {100 * cpu[baseline.pid] / wall:.1f} %, '
          f'rig {100 * cpu[sim.pid] / wall:.1f} %; recorder / baseline = '
          f'{cpu[recorder.pid] / max(cpu[baseline.pid], 1e-9):.2f}')
    print('recorder report:\n' + '\n'.join(l for l in report.splitlines()
                                           if l.startswith(('record:', '  '))))

    # Analysis time, against decoding the odom messages with mcap_ros2 (same process).
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    from flapping_ros.recording.analysis import analyze_bag
    started = time.perf_counter()
    analysis = analyze_bag(bag)
    ours = time.perf_counter() - started
    info = reader.topics['/odom']
    decode = DecoderFactory().decoder_for('cdr', Schema(
        id=1, name=info.type, encoding='ros2msg', data=info.definition.encode()))
    started = time.perf_counter()
    decoded = sum(1 for m in reader.messages(['/odom']) if decode(m.data) is not None)
    baseline_decode = time.perf_counter() - started
    from flapping_ros.recording.figures import write_figures
    started = time.perf_counter()
    write_figures(analysis, os.path.join(work, 'figures'))
    figures = time.perf_counter() - started
    print(f'\nanalysis of the bag (every segment, model predictions): {ours:.2f} s, figures '
          f'{figures:.2f} s more; decoding its {decoded} odom messages with mcap_ros2 alone: '
          f'{baseline_decode:.2f} s; ratio (mcap_ros2 decoding / our whole analysis) '
          f'{baseline_decode / ours:.2f}')
    print('segments:', [(r.re_f, r.state, r.strouhal) for r in analysis.results])
    if args.keep:
        shutil.copytree(bag, args.keep)
        print(f'bag kept in {args.keep}')
    shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
