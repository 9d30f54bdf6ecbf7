"""The bag format alone (no ROS graph): schemas, CDR decoding, rosbag2 layout, rosbags read-back.

Independent references: the rosbags library (its own MCAP reader, .msg parser and built-in
Jazzy type store), mcap_ros2's CDR decoder, the mcap library's seeking reader, and the .msg
files installed by the message packages.
"""
import os
import random

import pytest
import yaml

from flapping_ros.bag import cdr as cdr_reader
from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.reader import BagReader
from flapping_ros.bag.writer import BagWriter
from flapping_ros.ros.message_definitions import message_definition, type_description_hash
from flapping_ros.util.errors import FlappingInputError

TYPES = ['nav_msgs/msg/Odometry', 'geometry_msgs/msg/WrenchStamped',
         'diagnostic_msgs/msg/DiagnosticArray', 'rcl_interfaces/msg/ParameterEvent',
         'rosgraph_msgs/msg/Clock']


def _share(package):
    from ament_index_python.packages import get_package_share_directory
    return get_package_share_directory(package)


def test_definition_is_rosbag2_layout_with_every_dependency():
    encoding, text = message_definition('nav_msgs/msg/Odometry')
    assert encoding == 'ros2msg'
    blocks = text.split('\n' + '=' * 80 + '\n')
    with open(os.path.join(_share('nav_msgs'), 'msg', 'Odometry.msg')) as stream:
        assert blocks[0] == stream.read()
    names = []
    for block in blocks[1:]:
        first, body = block.split('\n', 1)
        assert first.startswith('MSG: ')
        package, short = first[5:].split('/')          # pkg/Type, as rosbag2 writes it
        with open(os.path.join(_share(package), 'msg', short + '.msg')) as stream:
            assert body == stream.read()
        names.append(first[5:])
    assert sorted(names) == sorted(
        ['std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/PoseWithCovariance',
         'geometry_msgs/Pose', 'geometry_msgs/Point', 'geometry_msgs/Quaternion',
         'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist', 'geometry_msgs/Vector3'])
    assert len(set(names)) == len(names)


@pytest.mark.parametrize('type_name', TYPES)
def test_definition_parses_like_the_jazzy_type_store(type_name):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    parsed = get_types_from_msg(message_definition(type_name)[1], type_name)
    assert type_name in parsed
    for name, definition in parsed.items():
        assert definition == store.fielddefs[name], name


def _random_messages(rng):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rosgraph_msgs.msg import Clock

    odom = Odometry()
    odom.header.stamp.sec = rng.randrange(10 ** 6)
    odom.header.stamp.nanosec = rng.randrange(10 ** 9)
    odom.header.frame_id = 'odom' * rng.randrange(1, 4)
    odom.child_frame_id = 'plate' + 'x' * rng.randrange(4)
    odom.pose.pose.position.x, odom.pose.pose.position.z = rng.uniform(-9, 9), rng.uniform(-1, 1)
    odom.pose.pose.orientation.w = rng.random()
    odom.pose.covariance = [rng.random() for _ in range(36)]
    odom.twist.twist.linear.x, odom.twist.twist.angular.y = rng.uniform(-5, 5), rng.random()
    wrench = WrenchStamped()
    wrench.header.frame_id = 'plate'
    wrench.wrench.force.x, wrench.wrench.force.z = rng.uniform(-1, 1), rng.uniform(-1, 1)
    diagnostics = DiagnosticArray()
    diagnostics.status = [DiagnosticStatus(level=bytes([rng.randrange(3)]), name=f'rig{i}',
                                           message='ok', hardware_id='sim', values=[
                                               KeyValue(key=f'k{j}', value=str(rng.random()))
                                               for j in range(rng.randrange(4))])
                          for i in range(rng.randrange(1, 3))]
    event = ParameterEvent(node='/flapping_sim')
    event.new_parameters = [
        Parameter(name='re_f', value=ParameterValue(type=3, double_value=rng.uniform(1, 1e5))),
        Parameter(name='flag', value=ParameterValue(type=1, bool_value=True)),
        Parameter(name='n', value=ParameterValue(type=2, integer_value=rng.randrange(-99, 99))),
        Parameter(name='list', value=ParameterValue(type=8, double_array_value=[
            rng.random() for _ in range(rng.randrange(5))])),
        Parameter(name='s', value=ParameterValue(type=4, string_value='text'))]
    clock = Clock()
    clock.clock.sec = rng.randrange(10 ** 6)
    return {'nav_msgs/msg/Odometry': odom, 'geometry_msgs/msg/WrenchStamped': wrench,
            'diagnostic_msgs/msg/DiagnosticArray': diagnostics,
            'rcl_interfaces/msg/ParameterEvent': event, 'rosgraph_msgs/msg/Clock': clock}


def _flatten(obj, prefix=''):
    """mcap_ros2's decoded object as our flat dict (the independent reference)."""
    out = {}
    for name in getattr(obj, '__slots__', []):
        value = getattr(obj, name)
        key = prefix + name
        if hasattr(value, '__slots__'):
            out.update(_flatten(value, key + '.'))
        elif isinstance(value, list) and value and hasattr(value[0], '__slots__'):
            out[key] = [_flatten(item) for item in value]
        elif isinstance(value, (list, tuple, bytes)):
            out[key] = list(value)
        else:
            out[key] = value
    return out


def test_cdr_reader_agrees_with_mcap_ros2():
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import serialize_message

    rng = random.Random(7)
    for _ in range(20):
        for type_name, message in _random_messages(rng).items():
            text = message_definition(type_name)[1]
            data = serialize_message(message)
            ours = cdr_reader.compile_decoder(type_name, text)(data)
            reference = DecoderFactory().decoder_for('cdr', Schema(
                id=1, name=type_name, encoding='ros2msg', data=text.encode()))(data)
            expected = _flatten(reference)
            normalised = {k: (list(v) if isinstance(v, tuple) else v) for k, v in ours.items()}
            for key, value in list(normalised.items()):
                if isinstance(value, list) and value and isinstance(value[0], dict):
                    normalised[key] = [{k: (list(v) if isinstance(v, tuple) else v)
                                        for k, v in item.items()} for item in value]
            if type_name == 'diagnostic_msgs/msg/DiagnosticArray':
                for status in expected['status']:   # mcap_ros2 gives a byte field as bytes
                    level = status['level']
                    status['level'] = level[0] if isinstance(level, list) else level
            assert normalised == expected, type_name


def test_cdr_reader_rejects_bytes_that_do_not_fit():
    decode = cdr_reader.compile_decoder('nav_msgs/msg/Odometry',
                                        message_definition('nav_msgs/msg/Odometry')[1])
    with pytest.raises(ValueError):
        decode(b'\x00\x01\x00\x00\x05\x00')
    with pytest.raises(ValueError):
        decode(b'not cdr at all')


QOS = [{'history': 'keep_last', 'depth': 7, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 1, 'nsec': 5}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}]


def _write_bag(path, rng, count=300, chunk_size=4096, compression='zstd'):
    from rclpy.serialization import serialize_message

    writer = BagWriter(path, compression=compression, chunk_size=chunk_size)
    for index, type_name in enumerate(TYPES):
        writer.add_topic(TopicInfo(f'/t{index}', type_name, QOS,
                                   type_description_hash(type_name),
                                   *message_definition(type_name)))
    written = []
    for i in range(count):
        messages = _random_messages(rng)
        for index, type_name in enumerate(TYPES):
            data = serialize_message(messages[type_name])
            log_time = 1_700_000_000_000_000_000 + i * 1_000_000 + index
            writer.write(f'/t{index}', data, log_time, log_time - 17, i + 1)
            written.append((f'/t{index}', log_time, data))
    writer.close()
    return writer, written


def _rosbags_decode(store, raw, type_name):
    """rosbags' CDR decoding, without its check that nothing follows the message.

    rclpy's serialize_message (used to make these test messages) sizes its buffer with Fast
    CDR's estimate, which counts alignment before empty 8-byte sequences that is not written:
    a ParameterEvent comes out 8 bytes longer per parameter than its content (messages
    received from DDS are exact, and the live tests decode them with the strict check).
    """
    definition = store.get_msgdef(type_name)
    decoded, position = definition.deserialize_cdr_le(raw[4:], 0, definition.cls, store)
    assert position <= len(raw) - 4
    return decoded


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_rosbags_reads_back_every_message(tmp_path, compression):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    writer, written = _write_bag(tmp_path / 'bag', random.Random(3), compression=compression)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == len(written)
        assert {c.topic: c.msgtype for c in reader.connections} == {
            f'/t{i}': t for i, t in enumerate(TYPES)}
        for connection in reader.connections:
            qos = connection.ext.offered_qos_profiles[0]
            assert (qos.depth, qos.reliability.name, qos.durability.name) == (
                7, 'RELIABLE', 'TRANSIENT_LOCAL')
            assert connection.digest.startswith('RIHS01_')
        got = []
        for connection, timestamp, raw in reader.messages():
            _rosbags_decode(store, raw, connection.msgtype)  # decodes with its own types
            got.append((connection.topic, timestamp, bytes(raw)))
    assert sorted(got) == sorted(written)
    # The definitions stored in the MCAP file are what rosbags reads from it.
    from rosbags.rosbag2.storage_mcap import McapReader
    mcap = McapReader(writer.path)
    mcap.open()
    try:
        definitions = {c.topic: c.msgdef.data for c in mcap.connections}
    finally:
        mcap.close()
    assert definitions == {f'/t{i}': message_definition(t)[1] for i, t in enumerate(TYPES)}


def test_mcap_file_and_metadata_are_what_rosbag2_writes(tmp_path):
    from mcap.reader import make_reader

    writer, written = _write_bag(tmp_path / 'bag', random.Random(4), count=100)
    with open(writer.path, 'rb') as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        assert header.profile == 'ros2'
        assert header.library.startswith('flapping_ros')
        assert summary.statistics.message_count == len(written)
        assert len(summary.chunk_indexes) > 1
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert {s.name for s in summary.schemas.values()} == set(TYPES)
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == QOS
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    serialized = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    with open(tmp_path / 'bag' / 'metadata.yaml') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert serialized == info
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['message_count'] == len(written)
    times = [t for _, t, _ in written]
    assert info['starting_time']['nanoseconds_since_epoch'] == min(times)
    assert info['duration']['nanoseconds'] == max(times) - min(times)
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    assert counts == {f'/t{i}': 100 for i in range(len(TYPES))}
    assert info['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'] == QOS
    assert info['files'][0]['message_count'] == len(written)


def test_own_reader_orders_by_log_time_and_reads_a_torn_tail(tmp_path):
    writer, written = _write_bag(tmp_path / 'bag', random.Random(5), count=200)
    closed = BagReader(tmp_path / 'bag')            # topics and counts from the summary
    assert closed.complete and not closed.warnings
    assert {t.name: t.message_count for t in closed.topics.values()} == {
        f'/t{i}': 200 for i in range(len(TYPES))}
    assert closed.last_log_time == max(w[1] for w in written)
    messages = list(closed.messages())
    assert [(m.topic, m.log_time, m.data) for m in messages] == sorted(
        written, key=lambda w: w[1])
    assert all(m.publish_time == m.log_time - 17 for m in messages)
    # Cut the file inside its last chunks: what is in complete chunks is still read.
    data = writer.path.read_bytes()
    torn = tmp_path / 'torn.mcap'
    torn.write_bytes(data[:len(data) * 2 // 3])
    reader = BagReader(torn)
    assert not reader.complete
    assert 'not closed' in reader.warnings[0]
    recovered = [(m.topic, m.log_time, m.data) for m in reader.messages()]
    assert 0 < len(recovered) < len(written)
    assert recovered == sorted(written, key=lambda w: w[1])[:len(recovered)]


def test_output_that_exists_is_refused(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(FlappingInputError, match='already exists'):
        BagWriter(tmp_path / 'bag')
    with pytest.raises(FlappingInputError, match='compression'):
        BagWriter(tmp_path / 'other', compression='gzip')


def test_channels_per_publisher_read_back_by_every_reader(tmp_path):
    """One channel per (topic, publisher): rosbags, mcap's seeking reader and our reader agree,
    and the summary's chunk indexes (kept packed by the writer) point at the chunks."""
    import struct

    from mcap.reader import make_reader
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import String

    writer = BagWriter(tmp_path / 'bag', chunk_size=2048)
    type_name = 'std_msgs/msg/String'
    writer.add_topic(TopicInfo('/s', type_name, QOS, type_description_hash(type_name),
                               *message_definition(type_name)))
    gids = ['0a' * 16, '0b' * 16, '0c' * 16]
    channels = [writer.add_publisher('/s', gid) for gid in gids]
    assert writer.add_publisher('/s', gids[0]) is channels[0]
    written = []
    for i in range(900):
        k = i % 3 if i < 600 else 2          # the third publisher sends more
        data = serialize_message(String(data=f'{k} {i}'))
        writer.write_to(channels[k], data, 1_700_000_000_000_000_000 + i, 17 + i, i + 1)
        written.append((gids[k], i + 1, data))
    writer.close()
    per_gid = {gid: sum(1 for g, _, _ in written if g == gid) for gid in gids}
    with Reader(tmp_path / 'bag') as reader:
        assert reader.topics['/s'].msgcount == 900
        assert sorted(bytes(raw) for _, _, raw in reader.messages()) == sorted(
            d for _, _, d in written)
    with open(writer.path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        got = [(c.metadata['publisher_gid'], m.sequence, m.data)
               for _, c, m in reader.iter_messages()]
        assert {c.metadata['publisher_gid']: summary.statistics.channel_message_counts[c.id]
                for c in summary.channels.values()} == per_gid
        assert len(summary.chunk_indexes) > 10
        data = writer.path.read_bytes()
        for index in summary.chunk_indexes:
            opcode, length = struct.unpack_from('<BQ', data, index.chunk_start_offset)
            assert opcode == 0x06 and 9 + length == index.chunk_length
            for offset in index.message_index_offsets.values():
                assert data[offset] == 0x07
    assert sorted(got) == sorted(written)
    ours = BagReader(tmp_path / 'bag')
    assert ours.topics['/s'].message_count == 900
    assert sorted((m.publisher_gid, m.sequence, m.data) for m in ours.messages()) == sorted(
        written)
