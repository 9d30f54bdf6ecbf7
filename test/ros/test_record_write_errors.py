"""Write errors end cleanly: the bag is closed at its last complete chunk, metadata.yaml
counts what is on disk, the report is printed, one line names the error, exit status 1.

In process: an OSError (ENOSPC) injected into the bag file's writes, once (the disk then has
room for the summary) or for good (it has not). In real processes: the recorder writing into a
3 MiB tmpfs until it is full, while a publisher goes on. Independent references: the `mcap`
library (its seeking reader, and its record-by-record stream reader) and rosbags.
"""
import errno
import os
import re
import subprocess
import sys

import pytest
import yaml
from helpers.processes import venv_bin
from helpers.tables import record_table

from flapping_ros.bag import writer as bag_writer
from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.reader import BagReader
from flapping_ros.bag.writer import BagWriteError, BagWriter
from flapping_ros.ros.message_definitions import message_definition

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # test/
PUBLISHER = os.path.join(HERE, 'helpers', 'publisher_process.py')
TYPE = 'std_msgs/msg/String'


def _string(text):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    return serialize_message(String(data=text))


class _DiskFull:
    """Replaces _FileSink.write: fails with ENOSPC once ``limit`` bytes are in the file."""

    def __init__(self, monkeypatch, limit, forever):
        self.limit, self.forever, self.failures = limit, forever, 0
        original = bag_writer._FileSink.write
        injector = self

        def write(sink, data):
            if sink.offset + len(data) > injector.limit and (injector.forever or
                                                            not injector.failures):
                injector.failures += 1
                half = len(data) // 2                   # a torn write, as on a full disk
                sink.file.write(memoryview(data)[:half])
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return original(sink, data)

        monkeypatch.setattr(bag_writer._FileSink, 'write', write)


def _fill(path, chunk_size=4096):
    writer = BagWriter(path, chunk_size=chunk_size)
    writer.add_topic(TopicInfo('/a', TYPE, [], '', *message_definition(TYPE)))
    writer.add_topic(TopicInfo('/b', TYPE, [], '', *message_definition(TYPE)))
    channels = [writer.add_publisher('/a', '01' * 16), writer.add_publisher('/a', '02' * 16),
                writer.add_publisher('/b', None)]
    sent = []
    with pytest.raises(BagWriteError) as failure:
        for i in range(100_000):
            channel = channels[i % 3]
            data = _string(f'message {i} ' + 'x' * (i % 50))
            writer.write_to(channel, data, 10 ** 18 + i, 10 ** 18 + i, i // 3 + 1)
            sent.append((channel.id, i))
    assert failure.value.error.errno == errno.ENOSPC
    with pytest.raises(BagWriteError):                 # nothing more is written
        writer.write_to(channels[0], b'x', 1, 1, 1)
    writer.close()
    return writer, sent


def _on_disk(path):
    """(channel id, sequence) of every message in the file, by the mcap stream reader."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    found = []
    with open(path, 'rb') as stream:
        try:
            for _, channel, message in NonSeekingReader(stream, validate_crcs=True) \
                    .iter_messages(log_time_order=False):
                found.append((channel.id, message.sequence))
        except (McapError, EOFError, ValueError):  # the torn tail (no summary case)
            pass
    return found


@pytest.mark.parametrize('forever', [False, True])
def test_disk_full_keeps_a_readable_bag_counted_as_it_is(tmp_path, monkeypatch, forever):
    from mcap.reader import make_reader

    _DiskFull(monkeypatch, 200_000, forever)
    writer, sent = _fill(tmp_path / 'bag')
    monkeypatch.undo()
    on_disk = _on_disk(writer.path)
    assert 0 < len(on_disk) < len(sent)
    # What is on disk is exactly the first messages written, with nothing torn in between.
    assert on_disk == [(channel, i // 3 + 1) for channel, i in sent[:len(on_disk)]]
    with open(tmp_path / 'bag' / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert info['message_count'] == len(on_disk) == writer.message_count
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    assert counts == {'/a': sum(1 for c, _ in on_disk if c != 3),
                      '/b': sum(1 for c, _ in on_disk if c == 3)}
    assert writer.summary_written == (not forever)
    if not forever:   # room after cutting the torn chunk: closed and indexed
        from rosbags.rosbag2 import Reader
        with open(writer.path, 'rb') as stream:
            reader = make_reader(stream)
            assert reader.get_summary().statistics.message_count == len(on_disk)
            assert sum(1 for _ in reader.iter_messages()) == len(on_disk)
        with Reader(tmp_path / 'bag') as reader:
            assert {t: i.msgcount for t, i in reader.topics.items()} == counts
            assert sum(1 for _ in reader.messages()) == len(on_disk)
    else:             # still full: the file ends after the last complete chunk
        assert BagReader(tmp_path / 'bag').message_count == len(on_disk)
        size = os.path.getsize(writer.path)
        assert size <= 200_000


@pytest.mark.ros
def test_record_on_a_full_tmpfs_reports_and_exits_1(tmp_path, launch, ros_env):
    """The CLI on a real full disk: 3 MiB tmpfs, a publisher of 30 kB messages."""
    mount = tmp_path / 'small'
    mount.mkdir()
    result = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=3m', 'tmpfs', str(mount)],
                            capture_output=True, text=True)
    if result.returncode:
        pytest.skip(f'cannot mount a tmpfs here ({result.stderr.strip()})')
    try:
        _record_until_full(mount, launch, ros_env)
    finally:
        subprocess.run(['umount', str(mount)], check=False)


def _record_until_full(mount, launch, ros_env):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    bag = mount / 'bag'
    recorder = launch([venv_bin('record'), '-o', bag, '--compression', 'none', '/chatter'])
    publisher = subprocess.Popen(
        [sys.executable, PUBLISHER, 'filler', '/chatter', '1000'], env=ros_env,
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert publisher.stdout.readline().startswith('ready ')
        publisher.stdin.write('send 200 30000\n')       # 6 MB: more than the disk holds
        publisher.stdin.flush()
        assert publisher.stdout.readline().strip() == 'sent 200'
        code = recorder.wait(60)
        publisher.stdin.write('send 5 100\n')            # the publisher is unaffected
        publisher.stdin.flush()
        assert publisher.stdout.readline().strip() == 'sent 205'
    finally:
        publisher.kill()
        publisher.wait()
    output = recorder.output
    assert code == 1, output
    assert 'Traceback' not in output
    last = output.strip().splitlines()[-1]
    assert re.search(r'record: error: writing stopped: .*bag_0\.mcap: No space left on device '
                     r'\[ENOSPC\]', last), last
    row = record_table(output)['/chatter']
    with open(bag / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    with Reader(bag) as reader:
        counted = sum(1 for _ in reader.messages())
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        seeking = sum(1 for _ in make_reader(stream).iter_messages())
    assert 0 < counted == seeking == info['message_count'] == int(row['messages']) < 200
    assert 'received but not in the bag (write error)' in output
