"""``flapping-ros bag info`` and ``bag repair``, checked with rosbags and the mcap library.

``info`` is compared with what rosbags reads from the same bag (start, end, counts, types);
``repair`` output is opened with rosbags (needs metadata.yaml) and with the mcap library's
seeking reader (needs the summary), and its messages, channels and schemas are compared with
the intact original as the `mcap` library reads it. The input is hashed before and after.
"""
import hashlib
import re

import pytest
import yaml
from helpers import bag_damage
from helpers.synthetic_bags import RELIABLE

from flapping_ros.bag.metadata import dump_yaml
from flapping_ros.bag.reader import BagReader
from flapping_ros.cli import main as cli


@pytest.fixture(scope='module')
def intact(tmp_path_factory):
    path = tmp_path_factory.mktemp('intact') / 'bag'
    mcap_path = bag_damage.write_bag(path)
    return path, bag_damage.chunks(mcap_path)


def _run(capsys, *argv):
    code = cli.main(['bag', *map(str, argv)])
    out = capsys.readouterr()
    assert 'Traceback' not in out.err
    return code, out.out, out.err


def _field(text, name):
    (value,) = re.findall(rf'^{name}:\s+(.*)$', text, re.MULTILINE)
    return value


def test_info_says_what_rosbags_reads(intact, capsys):
    from rosbags.rosbag2 import Reader

    path, _ = intact
    code, out, _ = _run(capsys, 'info', path)
    assert code == 0
    with Reader(path) as reader:
        start, end = reader.start_time, reader.end_time - 1     # rosbags: end is last + 1
        assert int(_field(out, 'Messages')) == reader.message_count
        assert _field(out, 'Start').endswith(f'({start // 10**9}.{start % 10**9:09d})')
        assert _field(out, 'End').endswith(f'({end // 10**9}.{end % 10**9:09d})')
        duration = end - start
        assert _field(out, 'Duration') == f'{duration // 10**9}.{duration % 10**9:09d}s'
        listed = re.findall(r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| '
                            r'Serialization Format: (\S+)', out)
        assert sorted(listed) == sorted((c.topic, c.msgtype, str(c.msgcount), 'cdr')
                                        for c in reader.connections)
    assert _field(out, 'Storage id') == 'mcap' and _field(out, 'Files') == 'bag_0.mcap'
    assert _field(out, 'Health') == 'complete'


def test_info_tells_killed_damaged_and_truncated(intact, tmp_path, capsys):
    path, chunks = intact
    last, middle = chunks[-1], chunks[len(chunks) // 2]
    killed = bag_damage.cut(last.end + last.index_length)
    bag_damage.copy_bag(path, tmp_path / 'killed', killed, keep_metadata=False)
    code, out, _ = _run(capsys, 'info', tmp_path / 'killed')
    assert code == 0 and _field(out, 'Health') == 'recovered'
    assert 'not closed' in out and 'no metadata.yaml' in out
    assert int(_field(out, 'Messages')) == sum(len(c.messages) for c in chunks)
    bag_damage.copy_bag(path, tmp_path / 'flipped', bag_damage.flip_bit(middle))
    code, out, _ = _run(capsys, 'info', tmp_path / 'flipped')
    assert code == 0 and _field(out, 'Health') == 'damaged'
    assert (f'bytes {middle.start}-{middle.end + middle.index_length}' in out
            and f'{len(middle.messages)} messages lost' in out)
    assert 'metadata.yaml says' in out       # its counts include the lost chunk
    bag_damage.copy_bag(path, tmp_path / 'cut', bag_damage.cut(middle.start + 100))
    code, out, _ = _run(capsys, 'info', tmp_path / 'cut')
    assert code == 0 and f'truncated at byte {middle.start}' in out


def _digest(directory):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in directory.iterdir()}


def _channels(mcap_path):
    from mcap.reader import make_reader
    with open(mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    return sorted((c.topic, c.message_encoding, tuple(sorted(c.metadata.items())),
                   summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].encoding,
                   bytes(summary.schemas[c.schema_id].data))
                  for c in summary.channels.values())


def _by_topic(messages):
    return sorted((topic, key[1:]) for topic, key in messages)


def _damages(chunks):
    last, middle = chunks[-1], chunks[len(chunks) // 2]
    return {
        'killed': (bag_damage.cut(last.end + last.index_length), False, set()),
        'flipped bit': (bag_damage.flip_bit(middle), True, {middle.index}),
        'absurd length': (bag_damage.set_length(chunks[0]), True, {0}),
        'truncated': (bag_damage.cut(middle.start + middle.length // 2), False,
                      set(range(middle.index, len(chunks)))),
    }


@pytest.mark.parametrize('damage', ['killed', 'flipped bit', 'absurd length', 'truncated'])
def test_repair_writes_a_closed_indexed_copy(intact, damage, tmp_path, capsys):
    from rosbags.rosbag2 import Reader

    path, chunks = intact
    mutate, keep_metadata, lost = _damages(chunks)[damage]
    bad = bag_damage.copy_bag(path, tmp_path / 'bad', mutate, keep_metadata).parent
    before = _digest(bad)
    code, out, err = _run(capsys, 'repair', bad)
    assert code == 0, err
    assert _digest(bad) == before                      # the input is untouched
    output = tmp_path / 'bad_repaired'
    assert f'wrote {output}' in out
    with open(path / 'metadata.yaml') as stream:
        topic_of = {i + 1: e['topic_metadata']['name'] for i, e in enumerate(
            yaml.safe_load(stream)['rosbag2_bagfile_information']['topics_with_message_count'])}
    expected = sorted((topic_of[m[0]], m[1:]) for c in chunks if c.index not in lost
                      for m in c.messages)
    (copy,) = output.glob('*.mcap')
    assert copy.name == 'bad_repaired_0.mcap'
    assert _by_topic(bag_damage.all_messages(copy)) == expected     # mcap's seeking reader
    with Reader(output) as reader:                                   # rosbags (metadata.yaml)
        assert reader.message_count == len(expected)
        got = sorted((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())
    assert got == sorted((topic, key[1], key[3]) for topic, key in expected)
    assert _channels(copy) == _channels(next(path.glob('*.mcap')))
    assert BagReader(output).health.complete
    code, out, _ = _run(capsys, 'info', output)
    assert _field(out, 'Health') == 'complete'


def test_repair_keeps_one_channel_per_publisher(tmp_path, capsys):
    # What the recorder writes with two publishers on one topic: two channels, publisher_gid.
    from mcap.writer import Writer
    from rosbags.rosbag2 import Reader

    gids = ['01' * 16, 'ab' * 16]
    source = tmp_path / 'two'
    source.mkdir()
    with open(source / 'two_0.mcap', 'wb') as stream:
        writer = Writer(stream, chunk_size=2048)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        channels = [writer.register_channel('/odom', 'cdr', schema, metadata={
            'offered_qos_profiles': dump_yaml([dict(RELIABLE, depth=i + 1)]),
            'topic_type_hash': '',
            'publisher_gid': gid}) for i, gid in enumerate(gids)]
        for i in range(300):
            writer.add_message(channels[i % 2], 1000 + i, b'\x00\x01\x00\x00' + bytes([i % 256]),
                               900 + i, i // 2)
        writer.finish()
    chunks = bag_damage.chunks(source / 'two_0.mcap')
    killed = tmp_path / 'killed'
    bag_damage.copy_bag(source, killed, bag_damage.cut(chunks[-1].end + chunks[-1].index_length))
    code, _, err = _run(capsys, 'repair', killed, '-o', tmp_path / 'fixed')
    assert code == 0, err
    (copy,) = (tmp_path / 'fixed').glob('*.mcap')
    assert _channels(copy) == _channels(source / 'two_0.mcap')
    assert _by_topic(bag_damage.all_messages(copy)) == _by_topic(
        bag_damage.all_messages(source / 'two_0.mcap'))
    read = list(BagReader(tmp_path / 'fixed').messages())
    assert [m.publisher_gid for m in read[:4]] == gids * 2
    assert [m.sequence for m in read[:4]] == [0, 0, 1, 1]
    with open(tmp_path / 'fixed' / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert [(e['topic_metadata']['name'], e['message_count'])
            for e in info['topics_with_message_count']] == [('/odom', 300)]
    with Reader(tmp_path / 'fixed') as reader:
        assert reader.message_count == 300


def test_repair_refuses_an_existing_or_inner_output(intact, tmp_path, capsys):
    path, _ = intact
    (tmp_path / 'taken').mkdir()
    for output, words in ((tmp_path / 'taken', 'already exists'),
                          (path / 'inside', 'inside the input bag'),
                          (tmp_path / 'no' / 'parent', 'does not exist')):
        before = _digest(path)
        code, out, err = _run(capsys, 'repair', path, '-o', output)
        assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
        assert _digest(path) == before and not (path / 'inside').exists()
    assert list((tmp_path / 'taken').iterdir()) == []


@pytest.mark.parametrize('case', ['missing', 'empty file', 'not a bag', 'directory without mcap'])
@pytest.mark.parametrize('action', ['info', 'repair'])
def test_bad_input_is_one_line(case, action, tmp_path, capsys):
    paths = {'missing': tmp_path / 'nothing', 'empty file': tmp_path / 'empty.mcap',
             'not a bag': tmp_path / 'text.mcap', 'directory without mcap': tmp_path / 'dir'}
    (tmp_path / 'empty.mcap').write_bytes(b'')
    (tmp_path / 'text.mcap').write_text('hello\n')
    (tmp_path / 'dir').mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = _run(capsys, action, paths[case])
    assert code == 2
    (line,) = err.strip().splitlines()
    assert line.startswith('flapping-ros bag: error:')
    assert sorted(p.name for p in tmp_path.iterdir()) == before     # nothing written


def test_usage_errors_are_one_line(capsys):
    for argv in (['bag'], ['bag', 'fix', 'x'], ['bag', 'repair']):
        with pytest.raises(SystemExit) as stop:
            cli.main(argv)
        err = capsys.readouterr().err
        assert stop.value.code == 2 and len(err.strip().splitlines()) == 1, err


def test_repair_on_a_full_disk_leaves_nothing_half_written(intact, tmp_path, capsys,
                                                           monkeypatch):
    import errno

    from flapping_ros.bag import repair as bag_repair

    def full(*_):
        raise OSError(errno.ENOSPC, 'No space left on device')
    monkeypatch.setattr(bag_repair, 'write_metadata_yaml', full)
    path, _ = intact
    before = _digest(path)
    code, out, err = _run(capsys, 'repair', path, '-o', tmp_path / 'copy')
    assert code == 2
    (line,) = err.strip().splitlines()
    assert 'No space left on device' in line and str(tmp_path / 'copy') in line
    assert list(tmp_path.iterdir()) == [] and _digest(path) == before


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
def test_repair_of_the_live_recorder_killed_by_sigkill_opens_in_rosbags(tmp_path, capsys,
                                                                        live_run):
    # The acceptance case: the recorder SIGKILLed half way through the live rig run.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    killed = live_run['killed']
    assert not (killed / 'metadata.yaml').exists()
    before = _digest(killed)
    code, out, err = _run(capsys, 'repair', killed, '-o', tmp_path / 'fixed')
    assert code == 0, err
    assert _digest(killed) == before
    expected = sorted((m.topic, m.log_time, m.data) for m in BagReader(killed).messages())
    assert len(expected) > 1000
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'fixed') as reader:
        got = []
        for connection, timestamp, raw in reader.messages():
            store.deserialize_cdr(raw, connection.msgtype)    # strict: the whole message
            got.append((connection.topic, timestamp, bytes(raw)))
    assert sorted(got) == expected
    (copy,) = (tmp_path / 'fixed').glob('*.mcap')
    assert sorted((t, k[2], k[4]) for t, k in bag_damage.all_messages(copy)) == expected
