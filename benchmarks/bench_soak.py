"""Soak of the live rig and the recorder: are all stamps on the grid in the bag, or counted?

Runs, as real processes from this venv's console scripts, on their own ROS domain with the
project's Fast DDS loopback profile: ``record -a`` first, then ``sim`` at ``--rate`` Hz (real
time, RTF 1). An rclpy client in this process changes ``re_f`` every ``--interval`` seconds
(1e4, 300, 1e3, ... as ``ros2 param set`` does; a run shorter than two intervals gets one
change half way); ``--hogs N`` busy-loop processes load the CPU
for the whole run. After ``--minutes`` the sim is stopped (SIGINT), then the recorder (SIGINT,
its per-topic report is parsed). The bag is then read with the ``mcap`` library (not the
project's reader): the header stamps of every fast topic straight from the CDR bytes, the
diagnostics decoded with ``mcap_ros2``.

Printed per fast topic: the stamps expected on the publish grid (1/rate of simulation time,
from the topic's first to its last stamp; the soak has no pauses or resets), present, missing,
counted as missing by the rig (``missing_stamps`` of the diagnostics recorded in the same
window; ``n/a`` if the rig does not report it), and the loss the recorder reported. Also the
sim/wall drift (odom stamp against the recorder's receive time, median of the first and of the
last 10 s), the RSS of both processes (VmRSS sampled every 5 s: start, end, slope), and what
``flapping-ros analyze`` says about missing stamps.

    python benchmarks/bench_soak.py --minutes 10 [--hogs 2] [--rate 1000] [--keep DIR]
"""
import argparse
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
PROFILE = os.path.join(REPO, 'config', 'fastdds_localhost.xml')
FAST = ('/odom', '/wrench/lift', '/wrench/drag', '/wrench/aero', '/clock')
RE_F_CYCLE = (1e4, 300.0, 1e3)
RSS_PERIOD = 5.0
PROGRESS_PERIOD = 10.0


def rss_mb(pid):
    """Resident set size of ``pid`` [MB] from /proc/PID/status (VmRSS), or nan."""
    try:
        with open(f'/proc/{pid}/status') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


class Output:
    """A child's combined output, collected by a thread; ``wait_for`` blocks on a line."""

    def __init__(self, process):
        self.process, self.lines, self._cond = process, [], threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stdout:
            with self._cond:
                self.lines.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for(self, text, timeout):
        deadline, seen = time.monotonic() + timeout, 0
        with self._cond:
            while True:
                if any(text in line for line in self.lines[seen:]):
                    return
                seen = len(self.lines)
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self.process.poll() is not None:
                    tail = '\n'.join(self.lines[-20:])
                    raise SystemExit(f'bench_soak: error: {text!r} not seen; output:\n{tail}')
                self._cond.wait(min(remaining, 0.5))


class ParameterClient:
    """``ros2 param set /flapping_sim ...`` from this process (its own rclpy context)."""

    def __init__(self, domain):
        import rclpy
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bench_soak_client', context=self.context)
        self.client = self.node.create_client(SetParameters, '/flapping_sim/set_parameters')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def connect(self, timeout=60.0):
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready():
            if time.monotonic() > deadline:
                raise SystemExit('bench_soak: error: no /flapping_sim/set_parameters service')
            self.executor.spin_once(timeout_sec=0.05)

    def set(self, name, value, timeout=20.0):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        future = self.client.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        result = future.result()
        if result is None or not result.results[0].successful:
            raise SystemExit(f'bench_soak: error: setting {name} failed: {result}')

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def parse_report(lines):
    """{topic: lost (str)} and the rig's counted missing stamps (str or None) from the
    recorder's report (``  /topic  type  messages  rate  lost`` lines)."""
    lost, counted = {}, None
    for line in lines:
        fields = line.split()
        if 'missing stamps (counted by the rig):' in line:
            counted = line.rsplit(':', 1)[1].strip()
        elif line.startswith('  /') and len(fields) >= 4:
            lost[fields[0]] = fields[-1]
    return lost, counted


def cdr_stamp_ns(data):
    """The first builtin_interfaces/Time of a CDR message (header.stamp or clock) [ns]."""
    order = '<' if data[1] == 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def read_bag(directory):
    """Stamps and receive times per fast topic, and the rig's diagnostics, from the MCAP file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = next(os.path.join(directory, n) for n in sorted(os.listdir(directory))
                if n.endswith('.mcap'))
    stamps = {topic: [] for topic in FAST}
    log_times = {topic: [] for topic in FAST}
    diagnostics = []
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message in reader.iter_messages(topics=list(FAST)):
            stamps[channel.topic].append(cdr_stamp_ns(message.data))
            log_times[channel.topic].append(message.log_time)
        stream.seek(0)
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, message, decoded in reader.iter_decoded_messages(topics=['/diagnostics']):
            for status in decoded.status:
                values = {kv.key: kv.value for kv in status.values}
                stamp = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec
                diagnostics.append((stamp, values))
    return ({t: np.array(v, dtype=np.int64) for t, v in stamps.items()},
            {t: np.array(v, dtype=np.int64) for t, v in log_times.items()}, diagnostics)


def grid_stats(stamps, period_ns):
    """Expected, present, missing stamps on the grid from the first to the last stamp, and the
    gaps (from, to) [ns] of missing stretches."""
    if len(stamps) == 0:
        return 0, 0, 0, []
    index = np.rint((stamps - stamps[0]) / period_ns).astype(np.int64)
    unique = np.unique(index)
    expected = int(unique[-1]) + 1
    steps = np.diff(unique)
    holes = np.nonzero(steps > 1)[0]
    gaps = [(int(stamps[0] + unique[i] * period_ns), int(stamps[0] + unique[i + 1] * period_ns))
            for i in holes]
    return expected, len(unique), expected - len(unique), gaps


def counted_in_window(diagnostics, first_ns, last_ns):
    """The rig's ``missing_stamps`` counted between ``first_ns`` and ``last_ns`` (sim time), as
    the difference of the last diagnostics before each; None if the rig does not report it."""
    series = [(stamp, int(float(v['missing_stamps']))) for stamp, v in diagnostics
              if 'missing_stamps' in v]
    if not series:
        return None
    before = [count for stamp, count in series if stamp <= first_ns]
    end = [count for stamp, count in series if stamp <= last_ns + 1_000_000_000] or [0]
    return end[-1] - (before[-1] if before else 0)


def slope_per_minute(samples):
    """Least-squares slope of [(t [s], value)] per minute, or nan."""
    data = np.array([s for s in samples if np.isfinite(s[1])], dtype=float)
    if len(data) < 3:
        return float('nan')
    return float(np.polyfit(data[:, 0] / 60.0, data[:, 1], 1)[0])


def drift_ms(stamps, log_times, window_s=10.0):
    """Change of (receive wall time - stamp) [ms] from the first to the last ``window_s``."""
    if len(stamps) < 10:
        return float('nan'), float('nan')
    offset = (log_times - stamps) / 1e6
    t = (stamps - stamps[0]) / 1e9
    first = np.median(offset[t <= window_s])
    last = np.median(offset[t >= t[-1] - window_s])
    return float(last - first), float(np.percentile(offset - first, 99))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--minutes', type=float, default=10.0, help='soak length (default 10)')
    parser.add_argument('--hogs', type=int, default=0, help='CPU hog processes (default 0)')
    parser.add_argument('--rate', type=float, default=1000.0,
                        help='publish_rate_hz of the rig (default 1000)')
    parser.add_argument('--interval', type=float, default=60.0,
                        help='seconds between re_f changes (default 60; the first comes half '
                        'way through a run shorter than two intervals)')
    parser.add_argument('--domain', type=int, default=101 + os.getpid() % 29,
                        help='ROS_DOMAIN_ID (default 101-129 from the pid)')
    parser.add_argument('--keep', help='copy the bag to this directory')
    args = parser.parse_args(argv)
    if not (args.minutes > 0 and 0 <= args.hogs <= 16 and 1 <= args.rate <= 10000
            and args.interval > 0 and 0 <= args.domain <= 232):
        print('bench_soak: error: need --minutes > 0, 0 <= --hogs <= 16, 1 <= --rate <= 1e4, '
              '--interval > 0, 0 <= --domain <= 232', file=sys.stderr)
        return 2
    bindir = os.path.dirname(sys.executable)
    os.environ.update(
        ROS_DOMAIN_ID=str(args.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        FASTRTPS_DEFAULT_PROFILES_FILE=PROFILE, PYTHONUNBUFFERED='1',
        RCUTILS_LOGGING_BUFFERED_STREAM='0',
        AMENT_PREFIX_PATH=os.pathsep.join(
            p for p in (os.path.dirname(bindir), os.environ.get('AMENT_PREFIX_PATH')) if p))
    work = tempfile.mkdtemp(prefix='bench_soak_')
    bag = os.path.join(work, 'soak')
    processes, hogs = [], []

    def start(cmd):
        process = subprocess.Popen(cmd, cwd=work, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        processes.append(process)
        return process, Output(process)

    client = None
    rss = {'sim': [], 'record': []}
    try:
        recorder, recorder_out = start([os.path.join(bindir, 'record'), '-a', '-o', bag])
        recorder_out.wait_for('recording to', 60)
        sim, sim_out = start([os.path.join(bindir, 'sim'), '--ros-args',
                              '-p', f'publish_rate_hz:={args.rate}',
                              '-p', 'real_time_factor:=1.0', '-p', f're_f:={RE_F_CYCLE[0]}'])
        recorder_out.wait_for('subscribed to /clock', 60)
        client = ParameterClient(args.domain)
        client.connect()
        for _ in range(args.hogs):
            hogs.append(subprocess.Popen([sys.executable, '-c', 'while True: pass']))
        print(f'soak: {args.minutes:g} min, sim at {args.rate:g} Hz (RTF 1), record -a, '
              f're_f changed every {args.interval:g} s, {args.hogs} CPU hog(s), domain '
              f'{args.domain}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores',
              flush=True)
        started = time.monotonic()
        end = started + args.minutes * 60.0
        # The first change after one interval, or half way through a run shorter than two.
        next_change = started + min(args.interval, args.minutes * 30.0)
        next_rss, next_progress, changes = started, started + PROGRESS_PERIOD, 0
        re_f = RE_F_CYCLE[0]
        while True:
            now = time.monotonic()
            if now >= next_rss:
                for name, process in (('sim', sim), ('record', recorder)):
                    rss[name].append((now - started, rss_mb(process.pid)))
                next_rss += RSS_PERIOD
            if now >= end:
                break
            for name, process in (('sim', sim), ('record', recorder)):
                if process.poll() is not None:
                    out = sim_out if name == 'sim' else recorder_out
                    raise SystemExit(f'bench_soak: error: {name} exited with '
                                     f'{process.returncode}:\n' + '\n'.join(out.lines[-20:]))
            if now >= next_change:
                changes += 1
                re_f = RE_F_CYCLE[changes % len(RE_F_CYCLE)]
                client.set('re_f', re_f)
                next_change += args.interval
            if now >= next_progress:
                size = sum(os.path.getsize(os.path.join(bag, n)) for n in os.listdir(bag)
                           if n.endswith('.mcap')) / 1e6
                elapsed = int(now - started)
                print(f'  [{elapsed // 60:d}:{elapsed % 60:02d} / {args.minutes:g} min] '
                      f're_f {re_f:g}, RSS sim {rss["sim"][-1][1]:.1f} MB, record '
                      f'{rss["record"][-1][1]:.1f} MB, bag {size:.1f} MB, load '
                      f'{os.getloadavg()[0]:.2f}', flush=True)
                next_progress += PROGRESS_PERIOD
            time.sleep(max(0.0, min(next_rss, next_change, next_progress, end)
                           - time.monotonic()))
        wall = time.monotonic() - started
        load = os.getloadavg()[0]
        for hog in hogs:
            hog.kill()
        sim.send_signal(signal.SIGINT)
        sim.wait(60)
        recorder.send_signal(signal.SIGINT)
        recorder.wait(120)
        time.sleep(0.2)              # the output threads take the last lines
    finally:
        for hog in hogs:
            if hog.poll() is None:
                hog.kill()
            hog.wait()
        if client is not None:
            client.close()
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()
    if recorder.returncode != 0:
        print(f'bench_soak: recorder exit code {recorder.returncode}:\n'
              + '\n'.join(recorder_out.lines[-20:]), file=sys.stderr)
    lost, _ = parse_report(recorder_out.lines)

    stamps, log_times, diagnostics = read_bag(bag)
    period = 1e9 / args.rate
    print(f'\nafter {wall / 60:.2f} min (load average {load:.2f} at the end), {changes} re_f '
          f'changes; bag read with the mcap library')
    print(f'{"topic":<14} {"expected":>9} {"present":>9} {"missing":>8} {"counted":>8} '
          f'{"rec. lost":>9}  gaps (largest [ms])')
    all_gaps = {}
    for topic in FAST:
        data = stamps[topic]
        expected, present, missing, gaps = grid_stats(data, period)
        all_gaps[topic] = gaps
        counted = (counted_in_window(diagnostics, int(data[0]), int(data[-1]))
                   if len(data) else None)
        largest = max(((b - a) / 1e6 for a, b in gaps), default=0.0)
        print(f'{topic:<14} {expected:>9} {present:>9} {missing:>8} '
              f'{"n/a" if counted is None else counted:>8} {lost.get(topic, "n/a"):>9}  '
              f'{len(gaps)} ({largest:.0f})')
    duplicates = {t: len(stamps[t]) - grid_stats(stamps[t], period)[1] for t in FAST}
    if any(duplicates.values()):
        print('stamps recorded more than once: ' + ', '.join(
            f'{t} {n}' for t, n in duplicates.items() if n))
    shown = all_gaps['/odom'][:5]
    if shown:
        print('odom gaps (sim time [s], first 5): ' + ', '.join(
            f'{a / 1e9:.3f}-{b / 1e9:.3f}' for a, b in shown))
    print('recorder report:\n' + '\n'.join(
        line for line in recorder_out.lines if line.startswith(('record:', '  '))))
    drift, lag99 = drift_ms(stamps['/odom'], log_times['/odom'])
    print(f'sim/wall drift (odom stamp vs receive time, median of first vs last 10 s): '
          f'{drift:+.3f} ms over {wall / 60:.2f} min; p99 of the delivery lag above the '
          f'start: {lag99:.2f} ms')
    dropped = [float(v['dropped_sim_time']) for _, v in diagnostics if 'dropped_sim_time' in v]
    if dropped:   # a backlog beyond catch_up_limit stops the rig's clock (counted, not a hole)
        print(f'simulation time the rig dropped (its clock stood still, diagnostics '
              f'dropped_sim_time): {dropped[-1] * 1e3:.3f} ms; drift less that: '
              f'{drift - dropped[-1] * 1e3:+.3f} ms')
    for name in ('sim', 'record'):
        samples = rss[name]
        print(f'RSS {name:<6}: start {samples[0][1]:.1f} MB, end {samples[-1][1]:.1f} MB, '
              f'slope {slope_per_minute(samples):+.3f} MB/min ({len(samples)} samples)')
    analyze = subprocess.run([os.path.join(bindir, 'flapping-ros'), 'analyze', bag,
                              '--no-figures', '-q'], capture_output=True, text=True,
                             timeout=600, env=dict(os.environ, MPLBACKEND='Agg'))
    said = [line.strip() for line in (analyze.stdout + analyze.stderr).splitlines()
            if 'missing' in line.lower()]
    print('flapping-ros analyze (exit {}): {}'.format(
        analyze.returncode, '; '.join(said) if said else 'says nothing about missing stamps'))
    if args.keep:
        shutil.copytree(bag, args.keep)
        print(f'bag kept in {args.keep}')
    shutil.rmtree(work, ignore_errors=True)
    return 0 if recorder.returncode == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
