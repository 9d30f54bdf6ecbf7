"""Benchmark of the Foxglove bridge: the rig's CPU alone vs with the bridge and one client.

Starts ``flapping-ros sim`` at publish_rate_hz 1000 (real time) in a child process on its own
ROS_DOMAIN_ID and keeps it running. Then, alternately, ``--repeats`` times:

* rig alone: the rig's CPU share over ``--seconds`` (utime + stime from /proc/<pid>/stat);
* rig + bridge: ``flapping-ros foxglove --port 0`` is started, a WebSocket client in this
  process (``websockets``, subprotocol foxglove.sdk.v1) subscribes to every advertised channel,
  and once data flows the rig's and the bridge's CPU shares and the messages per second the
  client receives per topic are measured over ``--seconds``; then the bridge is stopped.

Printed: each window, and the medians: rig alone, rig with the bridge, the bridge, the ratio
rig-with / rig-alone, the rig's own achieved publish rate (from its diagnostics, as the client
receives them) and the client's receive rates per topic. CPU share = CPU seconds / wall seconds
(1.0 = one core). On a shared machine the numbers move with the other load: repeat.

    python benchmarks/bench_foxglove.py [--seconds 10] [--repeats 3] [--domain 151] [--json]
"""
import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import threading
import time

from websockets.sync.client import connect

from flapping_ros.bag.cdr import compile_decoder

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
TICKS = os.sysconf('SC_CLK_TCK')
BIN = os.path.dirname(sys.executable)


def cpu_seconds(pid):
    """utime + stime of a process [s] (/proc/<pid>/stat fields 14 and 15)."""
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def _env(domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')
    env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE',
                   os.path.join(REPO, 'config', 'fastdds_localhost.xml'))
    prefix = os.path.dirname(BIN)
    if prefix not in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        env['AMENT_PREFIX_PATH'] = os.pathsep.join(
            p for p in (prefix, env.get('AMENT_PREFIX_PATH')) if p)
    return env


class Child:
    """A child process whose output lines are collected (for waiting on a line)."""

    def __init__(self, cmd, env):
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    def wait_for(self, pattern, timeout=60.0):
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                match = regex.search(line)
                if match:
                    return match
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f'{pattern!r} not seen; output:\n' + '\n'.join(self.lines[-20:]))

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)


class Client:
    """Subscribes to every channel and counts the messages per topic (a thread)."""

    def __init__(self, url):
        self.ws = connect(url, subprotocols=['foxglove.sdk.v1'], max_size=2 ** 24, legacy=True)
        self.counts, self.topics = {}, {}
        self.rig_rates = []      # the rig's own achieved_publish_rate_hz (its diagnostics)
        self._diagnostics = None
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        subscribed = set()
        while not self.stop:
            try:
                frame = self.ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - connection closed at the end
                return
            if isinstance(frame, str):
                message = json.loads(frame)
                if message.get('op') == 'advertise':
                    new = [c for c in message['channels'] if c['id'] not in subscribed]
                    for channel in new:
                        subscribed.add(channel['id'])
                        self.topics[channel['id']] = channel['topic']
                        if channel['topic'] == '/diagnostics':
                            self._diagnostics = compile_decoder(channel['schemaName'],
                                                                channel['schema'])
                    self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': c['id'], 'channelId': c['id']} for c in new]}))
            elif frame[0] == 0x01:
                topic = self.topics.get(int.from_bytes(frame[1:5], 'little'))
                self.counts[topic] = self.counts.get(topic, 0) + 1
                if topic == '/diagnostics' and self._diagnostics is not None:
                    for status in self._diagnostics(bytes(frame[13:]))['status']:
                        values = {kv['key']: kv['value'] for kv in status['values']}
                        if 'achieved_publish_rate_hz' in values:
                            self.rig_rates.append(float(values['achieved_publish_rate_hz']))

    def close(self):
        self.stop = True
        self.thread.join(timeout=5)
        self.ws.close()


def window(pids, seconds):
    """CPU shares of ``pids`` over ``seconds`` of wall time."""
    start = [cpu_seconds(pid) for pid in pids]
    wall = time.monotonic()
    time.sleep(seconds)
    wall = time.monotonic() - wall
    return [(cpu_seconds(pid) - s) / wall for pid, s in zip(pids, start)], wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--domain', type=int, default=151)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args(argv)
    env = _env(args.domain)
    sim = Child([os.path.join(BIN, 'flapping-ros'), 'sim', '--ros-args',
                 '-p', 'publish_rate_hz:=1000.0', '-p', 'real_time_factor:=1.0'], env)
    alone, with_bridge, bridge_cpu, rates, rig_rate = [], [], [], [], []
    try:
        sim.wait_for('rig ready')
        time.sleep(2.0)
        for repeat in range(args.repeats):
            (rig,), _ = window([sim.proc.pid], args.seconds)
            alone.append(rig)
            print(f'[{repeat + 1}] rig alone: {rig:.3f} CPU', flush=True)
            bridge = Child([os.path.join(BIN, 'flapping-ros'), 'foxglove', '--port', '0'], env)
            bridge_started = time.monotonic()
            client = None
            try:
                url = bridge.wait_for(r'on (ws://127\.0\.0\.1:\d+)').group(1)
                client = Client(url)
                deadline = time.monotonic() + 30
                while client.counts.get('/odom', 0) < 500:
                    if time.monotonic() > deadline:
                        raise RuntimeError('no /odom through the bridge')
                    time.sleep(0.1)
                before = dict(client.counts)
                rates_before = len(client.rig_rates)
                (rig, fox), wall = window([sim.proc.pid, bridge.proc.pid], args.seconds)
                received = {t: (client.counts.get(t, 0) - before.get(t, 0)) / wall
                            for t in client.counts}
                own = client.rig_rates[rates_before:]
                rig_rate.append(statistics.median(own) if own else float('nan'))
            finally:
                if client is not None:
                    client.close()
                bridge.stop()
            lifetime = time.monotonic() - bridge_started
            taken = bridge.wait_for(r'messages taken: .*/odom (\d+)', timeout=10)
            print(f'[{repeat + 1}] the bridge took {taken.group(1)} /odom messages over DDS in '
                  f'its {lifetime:.1f} s (start-up and discovery included)', flush=True)
            with_bridge.append(rig)
            bridge_cpu.append(fox)
            rates.append(received)
            print(f'[{repeat + 1}] rig with bridge: {rig:.3f} CPU, bridge {fox:.3f} CPU; '
                  f'rig publishes {rig_rate[-1]:.0f}/s (its diagnostics); client receives/s: '
                  + ', '.join(f'{t} {r:.0f}' for t, r in sorted(received.items())),
                  flush=True)
    finally:
        sim.stop()
    median = statistics.median
    result = {
        'seconds': args.seconds, 'repeats': args.repeats,
        'rig_alone_cpu': median(alone), 'rig_with_bridge_cpu': median(with_bridge),
        'bridge_cpu': median(bridge_cpu), 'rig_publish_rate_hz': median(rig_rate),
        'rig_cpu_ratio': median(with_bridge) / median(alone),
        'client_rates_hz': {t: median(r.get(t, 0.0) for r in rates)
                            for t in sorted(set().union(*rates))},
        'windows': {'alone': alone, 'with_bridge': with_bridge, 'bridge': bridge_cpu},
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"median over {args.repeats} windows of {args.seconds:g} s: rig alone "
              f"{result['rig_alone_cpu']:.3f} CPU | rig with bridge "
              f"{result['rig_with_bridge_cpu']:.3f} CPU, bridge {result['bridge_cpu']:.3f} CPU"
              f" | rig with / alone = {result['rig_cpu_ratio']:.2f}")
        print(f"the rig's own publish rate (diagnostics) {result['rig_publish_rate_hz']:.0f}/s; "
              'client receive rates [1/s]: ' + ', '.join(
            f'{t} {r:.0f}' for t, r in result['client_rates_hz'].items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
