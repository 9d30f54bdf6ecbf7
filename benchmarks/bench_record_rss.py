"""Recorder memory over a bounded run: the rig at 1 kHz in real time, ``record`` on its topics.

Samples the recorder's (and the rig's) resident set size (VmRSS from /proc/PID/status) every
``--every`` seconds for ``--minutes`` minutes and prints the samples and the least-squares
slope [MB/min] after the first ``--warmup`` seconds (allocators and DDS settle at start).

    python benchmarks/bench_record_rss.py [--minutes 4] [--every 5] [--bindir DIR]

``--bindir`` picks the ``record`` and ``sim`` executables (default: this venv's), so the same
script measures another checkout (e.g. main's) for a before/after comparison.
"""
import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time


def rss_mb(pid, key='VmRSS'):
    """VmRSS (or RssAnon, RssFile, RssShmem) of a process [MB] from /proc/PID/status."""
    with open(f'/proc/{pid}/status') as stream:
        for line in stream:
            if line.startswith(key + ':'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def parts(pid):
    """RSS split: anonymous (heap), file-backed (libraries), shared memory (DDS segments)."""
    return tuple(rss_mb(pid, key) for key in ('RssAnon', 'RssFile', 'RssShmem'))


def slope(points):
    """Least-squares slope of (t [s], y) in y per minute."""
    n = len(points)
    if n < 2:
        return float('nan')
    mt = sum(t for t, _ in points) / n
    my = sum(y for _, y in points) / n
    num = sum((t - mt) * (y - my) for t, y in points)
    den = sum((t - mt) ** 2 for t, _ in points)
    return num / den * 60.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--minutes', type=float, default=4.0)
    parser.add_argument('--every', type=float, default=5.0)
    parser.add_argument('--warmup', type=float, default=30.0)
    parser.add_argument('--bindir', default=os.path.dirname(sys.executable))
    parser.add_argument('--domain', type=int, default=150 + os.getpid() % 50)
    args = parser.parse_args()
    bindir = os.path.abspath(args.bindir)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
               AMENT_PREFIX_PATH=os.path.dirname(bindir))
    work = tempfile.mkdtemp(prefix='bench_rss_')
    processes = []
    try:
        recorder = subprocess.Popen([os.path.join(bindir, 'record'), '-o',
                                     os.path.join(work, 'bag')], env=env, cwd=work,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        processes.append(recorder)
        sim = subprocess.Popen([os.path.join(bindir, 'sim'), '--ros-args', '-p',
                                'real_time_factor:=1.0', '-p', 'publish_rate_hz:=1000.0'],
                               env=env, cwd=work, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        processes.append(sim)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = recorder.stdout.readline()
            if not line or 'subscribed to /clock' in line:
                break
        start = time.monotonic()
        samples = []
        print(f'{"t [s]":>7} {"recorder [MB]":>14} {"anon":>7} {"file":>7} {"shmem":>7} '
              f'{"rig [MB]":>9}', flush=True)
        while time.monotonic() - start < args.minutes * 60:
            t = time.monotonic() - start
            samples.append((t, rss_mb(recorder.pid), rss_mb(sim.pid)))
            anon, file_, shmem = parts(recorder.pid)
            samples[-1] += (anon, shmem)
            print(f'{t:7.1f} {samples[-1][1]:14.2f} {anon:7.2f} {file_:7.2f} {shmem:7.2f} '
                  f'{samples[-1][2]:9.2f}', flush=True)
            time.sleep(args.every)
        recorder.send_signal(signal.SIGINT)
        report = recorder.communicate(timeout=60)[0]
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=60)
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()
        shutil.rmtree(work, ignore_errors=True)
    late = [s for s in samples if s[0] >= args.warmup]
    print(f'recorder RSS slope after {args.warmup:g} s: '
          f'{slope([(s[0], s[1]) for s in late]):+.3f} MB/min '
          f'({late[0][1]:.2f} -> {late[-1][1]:.2f} MB; anonymous '
          f'{slope([(s[0], s[3]) for s in late]):+.3f}, shared memory '
          f'{slope([(s[0], s[4]) for s in late]):+.3f} MB/min); rig '
          f'{slope([(s[0], s[2]) for s in late]):+.3f} MB/min')
    print('\n'.join(l for l in report.splitlines() if l.startswith(('record:', '  '))))


if __name__ == '__main__':
    main()
