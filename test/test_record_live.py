"""End to end in real processes: the rig, two recorders, a live change of re_f, analysis.

One run of the rig (real time factor 20, dt 0.002, 1 kHz publishing): recorder A records it
all and is stopped with SIGTERM; recorder K is killed with SIGKILL half way. Re_f goes
10 -> 1e4 -> 300 by rclpy parameter calls from this test. Then:
* ``flapping-ros analyze`` finds the three segments; St (and tau') agree with ``flapping-ros
  solve`` (independent: the return map, not the recording) within 2 %;
* rosbags (an independent reader) reads back and decodes every message, byte for byte;
* nothing was dropped at 1 kHz: the publisher's sequence numbers are contiguous;
* the killed recorder's bag holds every message of A up to at most 1 s before the kill.
"""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml
from conftest import ManagedProcess, next_domain_id, venv_bin

from flapping_ros.bag_format import BagReader

RTF = 20.0
SCHEDULE = [(10.0, 0.0), (1e4, 15.0), (300.0, 75.0)]    # (re_f, from t' = sim seconds)
END = 105.0
KILL_AT = 45.0
FAST_TOPICS = ('/odom', '/wrench/lift', '/wrench/drag', '/wrench/aero', '/clock')


class Driver:
    """An rclpy node in this process: follows /clock, sets the rig's parameters."""

    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('test_driver', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = -1.0
        self.node.create_subscription(
            Clock, '/clock', self._on_clock,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def _on_clock(self, message):
        self.sim_time = message.clock.sec + message.clock.nanosec * 1e-9

    def wait_sim_time(self, seconds, timeout=90.0):
        deadline = time.monotonic() + timeout
        while self.sim_time < seconds:
            assert time.monotonic() < deadline, f'sim time stuck at {self.sim_time}'
            self.executor.spin_once(timeout_sec=0.05)

    def connect(self, timeout=30.0):
        """Find the rig's parameter service (discovery takes a while: do it before timing)."""
        from rcl_interfaces.srv import SetParameters

        self.client = self.node.create_client(SetParameters, '/flapping_sim/set_parameters')
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready():
            assert time.monotonic() < deadline, 'no /flapping_sim/set_parameters service'
            self.executor.spin_once(timeout_sec=0.05)

    def set_parameter(self, name, value, timeout=20.0):
        """``ros2 param set /flapping_sim name value``, waiting for the answer."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        future = self.client.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        result = future.result()
        assert result is not None and result.results[0].successful, result

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def child_env(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')
    return env


@pytest.fixture(scope='module')
def live_run(tmp_path_factory):
    root = tmp_path_factory.mktemp('live')
    domain = next_domain_id()
    env = child_env(domain)
    started = []

    def start(cmd):
        process = ManagedProcess([str(c) for c in cmd], env, cwd=root)
        started.append(process)
        return process

    driver = Driver(domain)
    try:
        recorder = start([venv_bin('record'), '-o', 'full'])
        killed = start([venv_bin('record'), '-o', 'killed'])
        for process in (recorder, killed):
            process.wait_for('recording to')
        sim = start([venv_bin('sim'), '--ros-args', '-p', f'real_time_factor:={RTF}',
                     '-p', f're_f:={SCHEDULE[0][0]}', '-p', 'dt:=0.002'])
        for process in (recorder, killed):
            process.wait_for(r'subscribed to /odom')
            process.wait_for(r'subscribed to /rig/parameters')
        driver.connect()
        kill_ns = None
        for re_f, at in SCHEDULE[1:]:
            if kill_ns is None and at > KILL_AT:
                driver.wait_sim_time(KILL_AT)
                killed.signal(signal.SIGKILL)
                kill_ns = time.time_ns()
            driver.wait_sim_time(at)
            driver.set_parameter('re_f', re_f)
        driver.wait_sim_time(END)
        recorder.signal(signal.SIGTERM)
        assert recorder.wait(30) == 0, recorder.output
        sim.signal(signal.SIGINT)
        sim.wait(30)
        killed.wait(10)
        yield {'root': root, 'full': root / 'full', 'killed': root / 'killed',
               'kill_ns': kill_ns, 'recorder': recorder.output, 'sim': sim.output}
    finally:
        driver.close()
        for process in started:
            process.kill()


def _solve(re_f):
    out = subprocess.run([venv_bin('flapping-ros'), 'solve', '--mass', '1', '--amplitude', '1',
                          '--re-f', str(re_f), '--json'], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    return json.loads(out)


def test_analyze_finds_every_segment_and_st_agrees_with_solve(live_run, tmp_path):
    result = subprocess.run(
        [venv_bin('flapping-ros'), 'analyze', str(live_run['full']), '--json',
         '--out-dir', str(tmp_path / 'figures'), '--curve-points', '2', '-q'],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    segments = report['segments']
    assert [s['re_f'] for s in segments] == [re_f for re_f, _ in SCHEDULE]
    for segment, (_, at) in zip(segments[1:], SCHEDULE[1:]):
        # The change took effect when the rig handled the call: shortly after it was asked.
        assert at <= segment['t_start'] < at + 10.0
    assert all(os.path.getsize(path) > 10_000 for path in report['figures'])
    for segment in segments:
        solved = _solve(segment['re_f'])
        if solved['terminal'] is None:
            assert segment['state'] == 'stationary' and segment['settled'], segment
        else:
            assert segment['state'] == 'flight' and segment['settled'], segment
            assert segment['strouhal'] == pytest.approx(solved['terminal']['strouhal'],
                                                        rel=0.02)
            assert segment['re_u'] == pytest.approx(solved['terminal']['re_u'], rel=0.02)
        if segment['tau_fit'] is not None:
            assert segment['tau_fit'] == pytest.approx(solved['stationary']['tau_prime'],
                                                       rel=0.02)
    # The first two segments start near rest: both have a tau' (decay, then growth).
    assert segments[0]['tau_fit'] < 0 < segments[1]['tau_fit']


def test_rosbags_reads_back_every_message(live_run):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    ours = {}
    for message in BagReader(live_run['full']).messages():
        ours.setdefault(message.topic, []).append((message.log_time, message.data))
    theirs = {}
    with Reader(live_run['full']) as reader:
        assert {c.topic for c in reader.connections} == set(ours)
        for connection, timestamp, raw in reader.messages():
            store.deserialize_cdr(raw, connection.msgtype)        # strict: whole message
            theirs.setdefault(connection.topic, []).append((timestamp, bytes(raw)))
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {t: sorted(v) for t, v in theirs.items()} == {t: sorted(v) for t, v in ours.items()}
    assert counts == {t: len(v) for t, v in ours.items()}
    assert qos['/rig/parameters'].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/rig/parameters'].reliability.name == 'RELIABLE'
    assert qos['/odom'].durability.name == 'VOLATILE'
    # Every parameter set, as the bag alone tells it: M, A, Re_f, dimensions, constants.
    event = store.deserialize_cdr(theirs['/rig/parameters'][0][1],
                                  'rcl_interfaces/msg/ParameterEvent')
    names = {p.name for p in event.new_parameters}
    assert {'re_f', 'amplitude', 'mass', 'chord', 'span', 'frequency', 'density', 'alpha_s',
            'c_d_pi2_lr'} <= names
    assert len(theirs['/rig/parameters']) == len(SCHEDULE)


def test_nothing_dropped_at_1khz_and_report(live_run):
    bag = BagReader(live_run['full'])
    assert bag.complete and not bag.warnings
    sequences = {}
    for message in bag.messages(list(FAST_TOPICS), in_log_time_order=False):
        sequences.setdefault(message.topic, []).append(message.sequence)
    wall = (bag.last_log_time - min(m.log_time for m in bag.messages(['/odom']))) / 1e9
    for topic in FAST_TOPICS:
        numbers = sequences[topic]
        assert numbers == list(range(numbers[0], numbers[0] + len(numbers))), topic
        assert len(numbers) > 600 * wall, (topic, len(numbers), wall)   # ~1 kHz
    report = live_run['recorder']
    for topic in FAST_TOPICS:
        line = next(line for line in report.splitlines() if line.strip().startswith(topic + ' '))
        fields = line.split()
        assert int(fields[2]) == len(sequences[topic]) and fields[-1] == '0', line
    with open(live_run['full'] / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert info['message_count'] == bag.message_count


def test_sigkill_loses_at_most_the_last_second(live_run):
    killed = BagReader(live_run['killed'])
    assert not killed.complete
    assert not (live_run['killed'] / 'metadata.yaml').exists()
    full = BagReader(live_run['full'])
    for topic in ('/odom', '/wrench/aero', '/clock'):
        got = [(m.sequence, m.data) for m in killed.messages([topic])]
        reference = [(m.sequence, m.data) for m in full.messages([topic])
                     if m.sequence <= got[-1][0]]
        start = next(i for i, item in enumerate(reference) if item[0] == got[0][0])
        assert got == reference[start:], topic          # everything, no hole, no damage
        last = max(m.log_time for m in killed.messages([topic]))
        assert live_run['kill_ns'] - last < 1.0e9, topic
    # Our tools work on it: the analysis reads it and says it was not closed.
    result = subprocess.run([venv_bin('flapping-ros'), 'analyze', str(live_run['killed']),
                             '--no-figures', '-q'], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'was not closed' in result.stderr
    assert ' 1 ' in result.stdout and 'stationary' in result.stdout


def _exit_code(main, argv):
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


def test_record_refuses_bad_options(tmp_path, capsys):
    from flapping_ros import record_node
    (tmp_path / 'exists').mkdir()
    for argv, words in ((['-o', str(tmp_path / 'exists')], 'already exists'),
                        (['-o', str(tmp_path / 'x'), '--flush-interval', '0'], 'flush-interval'),
                        (['-o', str(tmp_path / 'y'), '-a', '/odom'], '-a/--all'),
                        (['--compression', 'gzip'], 'invalid choice')):
        assert _exit_code(record_node.main, argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / 'x').exists() and not (tmp_path / 'y').exists()


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
