"""``replay`` in real processes: a subscriber sees what the live rig published.

The subscriber is a second recorder (its bag is read back with our reader and compared byte for
byte with the original); the bag replayed is the live rig's recording
(helpers/live_recording.py), and a small
synthetic bag for --loop, --topics and --clock.
"""
import signal

import pytest
from helpers import synthetic_bags
from helpers.processes import venv_bin

from flapping_ros.bag.cdr import compile_decoder
from flapping_ros.bag.reader import BagReader
from flapping_ros.ros import replay_node

pytestmark = pytest.mark.ros

RATE = 4.0


def _by_topic(path):
    messages = {}
    for message in BagReader(path).messages():
        messages.setdefault(message.topic, []).append(message)
    return messages


@pytest.mark.live
@pytest.mark.slow
def test_replay_reproduces_the_recorded_messages(live_run, launch, tmp_path):
    original = _by_topic(live_run['full'])
    recorder = launch([venv_bin('record'), '-o', tmp_path / 'replayed', *sorted(original)])
    recorder.wait_for('recording to')
    replay = launch([venv_bin('replay'), live_run['full'], '--rate', str(RATE),
                     '--wait-for-subscribers', '1'])
    assert replay.wait(120) == 0, replay.output
    assert f'published {sum(len(v) for v in original.values())} messages' in replay.output
    recorder.signal(signal.SIGINT)
    assert recorder.wait(30) == 0, recorder.output
    replayed = _by_topic(tmp_path / 'replayed')
    assert set(replayed) == set(original)
    for topic, messages in original.items():
        assert [m.data for m in replayed[topic]] == [m.data for m in messages], topic
    # Original timing, divided by the rate (the replay cannot be early; allow it to be late).
    span = (original['/odom'][-1].log_time - original['/odom'][0].log_time) / RATE
    replayed_span = replayed['/odom'][-1].log_time - replayed['/odom'][0].log_time
    assert 0.95 * span <= replayed_span <= span + 2e9
    # Original QoS, as offered by the replaying publishers.
    bag = BagReader(tmp_path / 'replayed')
    assert bag.topics['/rig/parameters'].qos_profiles[0]['durability'] == 'transient_local'
    assert bag.topics['/odom'].qos_profiles[0]['reliability'] == 'reliable'
    assert bag.topics['/odom'].qos_profiles[0]['durability'] == 'volatile'


@pytest.mark.slow
def test_replay_loop_topic_selection_and_clock(launch, tmp_path):
    writer, t, _, _ = synthetic_bags.write_synthetic_bag(tmp_path / 'small', [(1e4, 0.0, 4.0)])
    recorder = launch([venv_bin('record'), '-o', tmp_path / 'got', '/odom', '/clock',
                       '/rig/parameters'])
    recorder.wait_for('recording to')
    replay = launch([venv_bin('replay'), tmp_path / 'small', '--topics', '/odom', '--loop',
                     '--rate', '10', '--clock', '100', '--wait-for-subscribers', '1'])
    replay.wait_for('loop: pass 3', timeout=60)
    replay.signal(signal.SIGINT)
    assert replay.wait(30) == 0, replay.output
    recorder.signal(signal.SIGINT)
    assert recorder.wait(30) == 0
    original = _by_topic(tmp_path / 'small')
    got = _by_topic(tmp_path / 'got')
    assert '/rig/parameters' not in got                  # not selected
    odom = [m.data for m in got['/odom']]
    bag_odom = [m.data for m in original['/odom']]
    assert len(odom) >= 2 * len(bag_odom)                 # looped
    assert odom[:2 * len(bag_odom)] == bag_odom * 2
    # /clock carries the bag's time (its log times), advancing at 100 Hz of wall time.
    decode = compile_decoder('rosgraph_msgs/msg/Clock', BagReader(
        tmp_path / 'got').topics['/clock'].definition)
    clock = [decode(m.data) for m in got['/clock']]
    clock_ns = [c['clock.sec'] * 1_000_000_000 + c['clock.nanosec'] for c in clock]
    first, last = original['/odom'][0].log_time, original['/odom'][-1].log_time
    assert len(clock_ns) > 20
    assert all(first <= c <= last for c in clock_ns)
    assert sorted(clock_ns[:10]) == clock_ns[:10]


def _exit_code(argv):
    try:
        return replay_node.main(argv)
    except SystemExit as exit_:
        return exit_.code


def test_replay_refuses_bad_input(tmp_path, capsys):
    synthetic_bags.write_synthetic_bag(tmp_path / 'bag', [(1e4, 0.0, 1.0)])
    for argv, words in (([str(tmp_path / 'missing')], 'no such file or directory'),
                        ([str(tmp_path / 'bag'), '--topics', '/nope'], 'not in'),
                        ([str(tmp_path / 'bag'), '--rate', '0'], '--rate'),
                        ([str(tmp_path / 'bag'), '--clock', '-5'], '--clock'),
                        ([str(tmp_path / 'bag'), '--rate', 'fast'], 'invalid float')):
        assert _exit_code(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
