"""End to end in real processes: the rig, two recorders, a live change of re_f, analysis.

One run of the rig (real time factor 20 once all are connected, dt 0.002, 1 kHz publishing):
recorder A records it all and is stopped with SIGTERM; recorder K is killed with SIGKILL half
way. Re_f goes 10 -> 1e4 -> 300 by rclpy parameter calls from this test (see
helpers/live_recording.py). Then:
* ``flapping-ros analyze`` finds the three segments; St (and tau') agree with ``flapping-ros
  solve`` (independent: the return map, not the recording) within 2 %;
* rosbags (an independent reader) reads back and decodes every message, byte for byte;
* nothing was dropped: the publisher's sequence numbers are contiguous on every fast topic
  (the rate itself, 1 kHz, is the benchmark's business: here the rig shares 2 cores with two
  recorders and this test at 20 times real time);
* the killed recorder's bag holds every message of A up to at most 1 s before the kill.
"""
import json
import os
import subprocess
import sys

import pytest
import yaml
from helpers.live_recording import FAST_TOPICS, KILL_AT, SCHEDULE
from helpers.processes import venv_bin
from helpers.tables import analyze_table, record_table

from flapping_ros.bag.reader import BagReader

pytestmark = pytest.mark.ros


FAST_TYPES = {'/odom': 'nav_msgs/msg/Odometry', '/wrench/lift': 'geometry_msgs/msg/WrenchStamped',
              '/wrench/drag': 'geometry_msgs/msg/WrenchStamped',
              '/wrench/aero': 'geometry_msgs/msg/WrenchStamped',
              '/clock': 'rosgraph_msgs/msg/Clock'}

def _solve(re_f):
    out = subprocess.run([venv_bin('flapping-ros'), 'solve', '--mass', '1', '--amplitude', '1',
                          '--re-f', str(re_f), '--json'], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    return json.loads(out)


@pytest.mark.live
@pytest.mark.slow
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


@pytest.mark.live
@pytest.mark.slow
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
    re_f = [p.value.double_value for raw in theirs['/rig/parameters'] for p in
            store.deserialize_cdr(raw[1], 'rcl_interfaces/msg/ParameterEvent').new_parameters
            if p.name == 're_f']
    assert [value for i, value in enumerate(re_f) if i == 0 or value != re_f[i - 1]] == [
        value for value, _ in SCHEDULE]


@pytest.mark.live
@pytest.mark.slow
def test_nothing_dropped_at_1khz_and_report(live_run):
    bag = BagReader(live_run['full'])
    assert bag.complete and not bag.warnings
    sequences = {}
    for message in bag.messages(list(FAST_TOPICS), in_log_time_order=False):
        sequences.setdefault(message.topic, []).append(message.sequence)
    for topic in FAST_TOPICS:
        numbers = sequences[topic]
        assert len(numbers) > 1000
        assert numbers == list(range(numbers[0], numbers[0] + len(numbers))), topic
    table = record_table(live_run['recorder'])
    for topic in FAST_TOPICS:
        row = table[topic]
        assert (row['type'], int(row['messages']), row['lost']) == (
            FAST_TYPES[topic], len(sequences[topic]), '0'), row
    with open(live_run['full'] / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert info['message_count'] == bag.message_count


@pytest.mark.live
@pytest.mark.slow
def test_sigkill_loses_at_most_the_last_second(live_run):
    killed = BagReader(live_run['killed'])
    assert not killed.complete
    assert not (live_run['killed'] / 'metadata.yaml').exists()
    full = BagReader(live_run['full'])
    for topic in ('/odom', '/wrench/aero', '/clock'):
        got = [(m.sequence, m.data) for m in killed.messages([topic])]
        assert [s for s, _ in got] == list(range(got[0][0], got[0][0] + len(got))), topic
        reference = [(m.sequence, m.data) for m in full.messages([topic])]
        # The two recorders may have joined a few messages apart: compare what both hold.
        first = max(got[0][0], reference[0][0])
        assert [g for g in got if g[0] >= first] == [
            r for r in reference if first <= r[0] <= got[-1][0]], topic  # no hole, no damage
        last = max(m.log_time for m in killed.messages([topic]))
        assert live_run['kill_ns'] - last < 1.0e9, topic
    # Our tools work on it: the analysis reads it and says it was not closed.
    result = subprocess.run([venv_bin('flapping-ros'), 'analyze', str(live_run['killed']),
                             '--no-figures', '-q'], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'was not closed' in result.stderr
    rows = analyze_table(result.stdout)
    # Killed at t' = 45: the first two stretches of SCHEDULE, the second one cut short (what
    # the kill lost is checked above). The change to 1e4 is asked for at t' = 15 and takes
    # effect when the rig gets the call (later under load), before the kill.
    assert [(r['run'], r['seg'], float(r['Re_f'])) for r in rows] == [
        ('1', '1', SCHEDULE[0][0]), ('1', '2', SCHEDULE[1][0])], rows
    # K's first samples may come a little after t' = 0 (its subscription matched later).
    assert 0.0 <= float(rows[0]['t_from']) < SCHEDULE[1][1] <= float(rows[0]['t_to'])
    assert float(rows[0]['t_to']) == float(rows[1]['t_from']), rows
    assert SCHEDULE[1][1] <= float(rows[1]['t_from']) < min(KILL_AT, float(rows[1]['t_to']))
    assert rows[0]['state'] == rows[0]['St'] == rows[0]['St_model'] == 'stationary', rows[0]


def _exit_code(main, argv):
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


def test_record_refuses_bad_options(tmp_path, capsys):
    from flapping_ros.ros import record_node
    (tmp_path / 'exists').mkdir()
    for argv, words in ((['-o', str(tmp_path / 'exists')], 'already exists'),
                        (['-o', str(tmp_path / 'x'), '--flush-interval', '0'], 'flush-interval'),
                        (['-o', str(tmp_path / 'y'), '-a', '/odom'], '-a/--all'),
                        (['--compression', 'gzip'], 'invalid choice'),
                        (['-o', str(tmp_path / 'z'), '--ros-args', '-p'], 'bad ROS arguments'),
                        (['-o', str(tmp_path / 'w'), 'no spaces allowed'], 'invalid topic')):
        assert _exit_code(record_node.main, argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert [p.name for p in tmp_path.iterdir()] == ['exists']     # nothing half-made


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
