"""Loss counted per publisher: two publishers on one topic, one of which really loses messages.

Real processes on a private domain: the recorder on /chatter; publisher A (keep-last 1000) is
there first, publisher B (keep-last 1) appears after the recorder has subscribed. While the
recorder is stopped (SIGSTOP), B sends a burst far beyond what its history and the transport
hold, so some of B's messages never reach the recorder: a real loss (KEEP_LAST overflow on the
publisher side). Independent references: what each publisher says it sent, and the bag read
with the `mcap` library's seeking reader and with rosbags.
"""
import os
import re
import signal
import subprocess
import sys

import pytest
from helpers.processes import ManagedProcess, venv_bin
from helpers.tables import record_table

pytestmark = pytest.mark.ros

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # test/
PUBLISHER = os.path.join(HERE, 'helpers', 'publisher_process.py')


class _Driven(ManagedProcess):
    """A ManagedProcess with its stdin open for commands."""

    def __init__(self, cmd, env):
        super().__init__(cmd, env, stdin=subprocess.PIPE)


@pytest.fixture
def publishers(ros_env):
    started = []

    def start(name, depth):
        process = _Driven([sys.executable, PUBLISHER, name, '/chatter', str(depth)], ros_env)
        started.append(process)
        return process

    yield start
    for process in started:
        process.kill()


def _send(process, count, size, total):
    process.proc.stdin.write(f'send {count} {size}\n')
    process.proc.stdin.flush()
    process.wait_for(rf'^sent {total}$', timeout=60)


@pytest.mark.slow
def test_two_publishers_loss_is_exact_per_publisher(launch, publishers, tmp_path):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    bag = tmp_path / 'bag'
    recorder = launch([venv_bin('record'), '-o', bag, '/chatter', '/rosout',
                       '/parameter_events'])
    a = publishers('pub_a', 1000)
    gid_a = a.wait_for(r'^ready ([0-9a-f]{32})$', timeout=60).group(1)
    recorder.wait_for(r'subscribed to /chatter', timeout=30)
    _send(a, 300, 100, 300)
    b = publishers('pub_b', 1)                  # appears after subscribing
    gid_b = b.wait_for(r'^ready ([0-9a-f]{32})$', timeout=60).group(1)
    _send(b, 5, 100, 5)
    for process in (a, b):      # the recorder has matched both (B's first ones may predate it)
        process.proc.stdin.write('ack 30\n')
        process.proc.stdin.flush()
        process.wait_for(r'^acked True$', timeout=60)
        with process._cond:
            process.lines.clear()
    recorder.signal(signal.SIGSTOP)
    try:
        _send(b, 3000, 30_000, 3005)                           # history 1: overflows
        _send(a, 300, 100, 600)                                # history 1000: holds
    finally:
        recorder.signal(signal.SIGCONT)
    _send(b, 5, 100, 3010)
    _send(a, 5, 100, 605)
    # Stop the recorder once every publisher's last message is acknowledged (reliable: in the
    # recorder's history, which it drains before closing).
    for process in (a, b):
        process.proc.stdin.write('ack 30\n')
        process.proc.stdin.flush()
        process.wait_for(r'^acked True$', timeout=60)
    for process in (a, b):
        process.proc.stdin.write('quit\n')
        process.proc.stdin.flush()
        assert process.wait(30) == 0
    recorder.signal(signal.SIGINT)
    assert recorder.wait(60) == 0, recorder.output
    report = recorder.output
    sent = {gid_a: 605, gid_b: 3010}

    # The bag, read by the mcap library: one channel per publisher, sequences per publisher.
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        channels = {c.id: c for c in summary.channels.values() if c.topic == '/chatter'}
        assert sorted(c.metadata['publisher_gid'] for c in channels.values()) == sorted(sent)
        sequences = {}
        for _, channel, message in reader.iter_messages(topics=['/chatter']):
            gid = channel.metadata['publisher_gid']
            sequences.setdefault(gid, []).append(message.sequence)
            assert message.data[8:8 + len('pub_')] == b'pub_'
    counts = {gid: len(numbers) for gid, numbers in sequences.items()}
    lost = {}
    for gid, numbers in sequences.items():
        assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
        assert numbers[-1] == sent[gid]             # the last one arrived (acknowledged)
        # Before the recorder matched a publisher, its messages are not losses.
        lost[gid] = sent[gid] - (numbers[0] - 1) - counts[gid]
    assert sequences[gid_a][0] == 1 and lost[gid_a] == 0 and counts[gid_a] == 605
    assert lost[gid_b] > 0, 'the burst did not overflow B: the test did not test a loss'
    table = record_table(report)
    row = table['/chatter']
    assert (row['type'], row['messages'], row['lost']) == (
        'std_msgs/msg/String', str(sum(counts.values())), str(sum(lost.values()))), report
    for gid in sent:
        assert re.search(rf'publisher {gid}: {counts[gid]} messages, lost {lost[gid]}$',
                         report, re.M), report
    for topic in ('/rosout', '/parameter_events'):    # several publishers, nothing lost
        assert table[topic]['lost'] == '0', report

    # rosbags (independent reader) opens it and counts per topic over both channels.
    with Reader(bag) as reader:
        assert reader.topics['/chatter'].msgcount == sum(counts.values())
        got = sum(1 for connection, _, _ in reader.messages() if connection.topic == '/chatter')
        assert got == sum(counts.values())
