"""rosbag2-compatible MCAP bags: writing, and reading that survives a torn tail (no ROS import).

A bag is what rosbag2's MCAP storage plugin (ROS 2 Jazzy) writes: a directory holding
``metadata.yaml`` (``rosbag2_bagfile_information``, version 9) and ``<name>_0.mcap`` with

* the ``ros2`` profile in the header; one schema per message type, named like
  ``nav_msgs/msg/Odometry``, encoding ``ros2msg``: the type's ``.msg`` text followed by every
  dependency, each after a line of 80 ``=`` and a line ``MSG: pkg/Type`` (rosbag2's layout);
* one channel per (topic, publisher), message encoding ``cdr``, channel metadata
  ``offered_qos_profiles`` (the publishers' QoS as a YAML list, rosbag2's format, the same on
  every channel of a topic), ``topic_type_hash`` (RIHS01) and ``publisher_gid`` (lower-case hex
  of the publisher's rmw GID; absent on a channel without a known publisher, e.g. in bags of
  other recorders, which have one channel per topic);
* messages with log time = reception time, publish time = the publisher's source time [ns] and
  sequence = the publisher's publication sequence number (low 32 bits);
* chunk compression (zstd or lz4), and at close a metadata record ``rosbag2`` holding the
  serialized bag metadata, then the summary section (statistics, chunk indexes).

:class:`BagReader` reads such bags, plain ``.mcap`` files and bags whose recorder was killed:
it reads record by record and stops cleanly before a record that was only partly written, so
everything in complete chunks is recovered.
"""
import array
import dataclasses
import datetime
import errno
import heapq
import os
import re
import struct
import typing
import zlib
from pathlib import Path

import yaml

from flapping_ros.bag.health import BagHealth, DamagedRange, health_lines
from flapping_ros.util.errors import FlappingInputError

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
STORAGE_IDENTIFIER = 'mcap'
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
METADATA_FILE = 'metadata.yaml'
#: rosbag2's separator before each dependency of a ``ros2msg`` schema.
DEFINITION_DELIMITER = '=' * 80 + '\n'
#: RMW_DURATION_INFINITE as rosbag2 writes it ({sec, nsec}).
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

_MAGIC = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_MESSAGE_INDEX, _OP_CHUNK_INDEX = 0x07, 0x08
_OP_STATISTICS, _OP_METADATA, _OP_DATA_END = 0x0B, 0x0C, 0x0F
#: Opcodes the MCAP specification defines (0x01 header ... 0x10 metadata index).
_KNOWN_OPCODES = frozenset(range(0x01, 0x11))
_COMPRESSIONS = (b'', b'zstd', b'lz4')
#: Larger uncompressed chunk sizes [bytes] are taken as a damaged field.
_MAX_CHUNK = 1 << 32
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
# Field types of a .msg ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"), as rosbag2 matches them.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
             'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


# --- message definitions --------------------------------------------------------------------
def _split_type(type_name):
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise FlappingInputError(f'message type {type_name!r} is not of the form pkg/msg/Type')


def _default_share_directory(package):
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return get_package_share_directory(package)
    except PackageNotFoundError:
        raise FlappingInputError(
            f'package {package!r} is not in the ament index; set AMENT_PREFIX_PATH to the '
            'prefix that has it (for this venv: AMENT_PREFIX_PATH=$VIRTUAL_ENV)') from None


def message_definition(type_name, share_directory=_default_share_directory):
    """The complete definition of ``type_name`` as rosbag2 stores it: ``(encoding, text)``.

    ``ros2msg``: the ``.msg`` text, then each dependency not yet included (depth first, in
    sorted order, as rosbag2's LocalMessageDefinitionSource does) after the delimiter line and
    ``MSG: pkg/Type``. Falls back to ``ros2idl`` when a type has no ``.msg`` file.
    ``share_directory(package) -> path`` locates a package's share directory.
    """
    cache = {}

    def load(name, extension):
        package, namespace, short = _split_type(name)
        path = os.path.join(share_directory(package), namespace, short + extension)
        if (name, extension) not in cache:
            try:
                with open(path, encoding='utf-8') as stream:
                    cache[name, extension] = stream.read()
            except OSError:
                return None, package
        return cache[name, extension], package

    def dependencies(text, package, extension):
        if extension == '.idl':
            return sorted(set(_IDL_INCLUDE.findall(text)))
        found = set()
        for field_type in _MSG_FIELD_TYPE.findall(text):
            if field_type in _PRIMITIVES:
                continue
            found.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return sorted(found)

    def expand(name, extension, tag, seen, depth):
        if depth <= 0:
            raise FlappingInputError(f'definition of {type_name} nests too deeply')
        text, package = load(name, extension)
        if text is None:
            raise FileNotFoundError(name)
        result = text
        for dependency in dependencies(text, package, extension):
            if dependency not in seen:
                seen.add(dependency)
                result += '\n' + DEFINITION_DELIMITER + f'{tag}: {dependency}\n'
                result += expand(dependency, extension, tag, seen, depth - 1)
        return result

    try:
        return SCHEMA_ENCODING, expand(type_name, '.msg', 'MSG', set(), 50)
    except FileNotFoundError:
        pass
    try:
        body = expand(type_name, '.idl', 'IDL', set(), 50)
    except FileNotFoundError as missing:
        raise FlappingInputError(
            f'no .msg or .idl definition of {missing} found for {type_name}') from None
    return 'ros2idl', DEFINITION_DELIMITER + f'IDL: {type_name}\n' + body


def type_description_hash(type_name, share_directory=_default_share_directory):
    """The RIHS01 type hash of ``type_name`` from its generated ``.json`` (``''`` if unknown)."""
    import json
    try:
        package, namespace, short = _split_type(type_name)
        path = os.path.join(share_directory(package), namespace, short + '.json')
        with open(path, encoding='utf-8') as stream:
            hashes = json.load(stream)['type_hashes']
    except (OSError, KeyError, ValueError, FlappingInputError):
        return ''
    for entry in hashes:
        if entry.get('type_name') == type_name:
            return entry.get('hash_string', '')
    return ''


# --- QoS ------------------------------------------------------------------------------------
class _PlainDumper(yaml.SafeDumper):
    """A YAML dumper that writes repeated values out instead of as anchors and aliases."""

    def ignore_aliases(self, data):
        return True


def _dump_yaml(data, stream=None):
    return yaml.dump(data, stream, Dumper=_PlainDumper, sort_keys=False,
                     default_flow_style=False)


def _ordered_qos(profile):
    return {key: profile[key] for key in _QOS_KEYS if key in profile}


def qos_profiles_to_yaml(profiles):
    """rosbag2's (version 9) text of a list of QoS dicts, for the channel metadata."""
    return _dump_yaml([_ordered_qos(profile) for profile in profiles])


def qos_profiles_from_yaml(text):
    """Parse ``offered_qos_profiles`` (rosbag2 text, any version) into a list of dicts."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text) if isinstance(text, str) else text
    except yaml.YAMLError:
        return []
    if not isinstance(data, list):
        return []
    return [dict(item) for item in data if isinstance(item, dict)]


# --- writing --------------------------------------------------------------------------------
@dataclasses.dataclass
class TopicInfo:
    """One topic of a bag: its type, definition, the publishers' QoS and its message count."""

    name: str
    type: str
    qos_profiles: list
    type_hash: str = ''
    definition_encoding: str = SCHEMA_ENCODING
    definition: str = ''
    message_count: int = 0
    serialization_format: str = MESSAGE_ENCODING

    def metadata_entry(self):
        """This topic's ``topics_with_message_count`` entry of metadata.yaml (version 9)."""
        return {'topic_metadata': {
            'name': self.name, 'type': self.type,
            'serialization_format': self.serialization_format,
            'offered_qos_profiles': [_ordered_qos(p) for p in self.qos_profiles],
            'type_description_hash': self.type_hash},
            'message_count': self.message_count}


def default_bag_name(now=None):
    """``flapping_YYYY_MM_DD-HH_MM_SS`` (rosbag2 names its bags the same way)."""
    now = now or datetime.datetime.now()
    return now.strftime('flapping_%Y_%m_%d-%H_%M_%S')


def bag_metadata(topics, files, ros_distro=ROS_DISTRO, custom_data=None):
    """The ``rosbag2_bagfile_information`` mapping (version 9) for ``topics`` and ``files``.

    ``files``: list of (relative path, start ns, end ns, message count).
    """
    start = min((f[1] for f in files if f[3]), default=0)
    end = max((f[2] for f in files if f[3]), default=0)
    count = sum(f[3] for f in files)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': end - start if count else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [t.metadata_entry() for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': f[0], 'starting_time': {'nanoseconds_since_epoch': f[1]},
                   'duration': {'nanoseconds': f[2] - f[1] if f[3] else 0},
                   'message_count': f[3]} for f in files],
        'custom_data': custom_data,
        'ros_distro': ros_distro,
    }


class _FileSink:
    """The MCAP file as the mcap writer sees it: unbuffered, every write complete or an OSError.

    ``offset`` counts the bytes fully written (what ``tell`` returns to the mcap writer) and
    ``writes`` the completed write calls, so the bag writer can tell when a chunk is on disk.
    """

    def __init__(self, path):
        self.file = open(path, 'wb', buffering=0)
        self.offset = 0
        self.writes = 0

    def write(self, data):
        view = memoryview(data).cast('B')
        while view:
            written = self.file.write(view)
            if not written:
                raise OSError(errno.EIO, 'short write', str(self.file.name))
            view = view[written:]
        self.offset += len(data)
        self.writes += 1
        return len(data)

    def tell(self):
        return self.offset

    def flush(self):
        pass

    def truncate(self, offset):
        """Cut the file back to ``offset`` bytes and continue writing there."""
        self.file.truncate(offset)
        self.file.seek(offset)
        self.offset = offset

    def close(self):
        self.file.close()


class _PackedChunkIndexes(list):
    """The mcap writer's list of chunk indexes, kept as their serialized records.

    mcap's writer keeps one ChunkIndex object (with a dict of message index offsets) per chunk
    until it writes the summary: about 2 kB of Python heap per chunk, 0.26-0.43 MB per minute at
    the rig's 1 kHz with a chunk every 0.5 s (measured, benchmarks/bench_record_rss.py). Here
    each index is serialized as it comes (~130 bytes) and written out verbatim at the end.
    """

    def __init__(self):
        super().__init__()
        self._data = bytearray()
        self._ends = array.array('Q')       # end of each record in _data
        self._offsets = array.array('Q')    # chunk start offset in the file

    def append(self, index):
        from mcap.data_stream import RecordBuilder
        builder = RecordBuilder()
        index.write(builder)
        self._data += builder.end()
        self._ends.append(len(self._data))
        self._offsets.append(index.chunk_start_offset)

    def __len__(self):
        return len(self._ends)

    def __iter__(self):
        yield self

    def write(self, builder):
        """Write every chunk index record (the writer's ``index.write(summary_builder)``)."""
        builder.write(bytes(self._data))

    def keep_before(self, offset):
        """Drop the indexes of chunks starting at or after byte ``offset`` of the file."""
        keep = sum(1 for start in self._offsets if start < offset)
        end = self._ends[keep - 1] if keep else 0
        del self._data[end:]
        del self._ends[keep:]
        del self._offsets[keep:]


class _Channel:
    """One MCAP channel of a bag: a topic and (where known) one publisher of it."""

    __slots__ = ('id', 'topic', 'publisher_gid', 'pending', 'written')

    def __init__(self, channel_id, topic, publisher_gid):
        self.id, self.topic, self.publisher_gid = channel_id, topic, publisher_gid
        self.pending = 0     # in the chunk in progress
        self.written = 0     # in complete chunks on disk


class BagWriteError(Exception):
    """Writing the bag failed (disk full, I/O error): the bag was closed with what is on disk."""

    def __init__(self, path, error):
        self.path, self.error = Path(path), error
        reason = getattr(error, 'strerror', None) or str(error) or type(error).__name__
        super().__init__(f'{path}: {reason}')


class BagWriter:
    """Writes one rosbag2 bag directory (``metadata.yaml`` + ``<name>_0.mcap``).

    ``compression``: ``'zstd'``, ``'lz4'`` or ``'none'`` (per chunk). A chunk is closed when it
    exceeds ``chunk_size`` bytes or on :meth:`flush`; completed chunks are on disk, so a killed
    writer loses only the chunk in progress. :meth:`close` writes the summary and metadata.

    Channels: one per (topic, publisher) (:meth:`add_publisher`, channel metadata
    ``publisher_gid``), or one per topic without a GID (:meth:`write` by topic name). Every
    channel of a topic carries the same ``offered_qos_profiles`` and ``topic_type_hash`` as the
    topic's entry in metadata.yaml (rosbags matches channels to topics on them).

    Counts (``message_count``, ``TopicInfo.message_count``, ``channel_counts``) are of messages
    in complete chunks on disk. If a write fails (OSError, e.g. disk full), :meth:`write_to`
    and :meth:`flush` raise :class:`BagWriteError`; from then on nothing more is written, and
    :meth:`close` cuts the file back to the last complete chunk, writes the summary there if
    the disk takes it (else the file ends after that chunk, readable as a torn bag) and
    metadata.yaml for what is on disk. ``error`` keeps that first error.
    """

    def __init__(self, directory, compression='zstd', chunk_size=256 * 1024,
                 library='flapping_ros'):
        from mcap.writer import CompressionType, Writer

        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 'none': CompressionType.NONE}
        if compression not in kinds:
            raise FlappingInputError(
                f'compression {compression!r} unknown; choose one of {", ".join(kinds)}')
        self.directory = Path(directory)
        if not str(directory).strip():
            raise FlappingInputError('output name is empty; give a bag directory with -o DIR')
        if self.directory.exists():
            raise FlappingInputError(
                f'output {self.directory} already exists; choose another name with -o '
                'or remove it')
        parent = self.directory.absolute().parent
        if not parent.is_dir():
            raise FlappingInputError(
                f'cannot create {self.directory}: its parent directory {parent} does not '
                'exist; create it first or choose another -o')
        try:
            self.directory.mkdir()
        except OSError as error:
            raise FlappingInputError(f'cannot create {self.directory}: {error.strerror}') from None
        self.file_name = f'{self.directory.name}_0.mcap'
        self.path = self.directory / self.file_name
        self.topics = {}
        self.channels = []
        self._topic_channel = {}
        self._publisher_channel = {}
        self._channel_metadata = {}
        self._schemas = {}
        self.start_time = None
        self.end_time = 0
        self.message_count = 0
        self._pending_start = None
        self._pending_end = 0
        self.closed = False
        self.error = None
        self.summary_written = False
        self._good_offset = 0
        try:
            self._sink = _FileSink(self.path)
            self._writer = Writer(self._sink, chunk_size=chunk_size,
                                  compression=kinds[compression])
            self._chunk_indexes = _PackedChunkIndexes()
            if isinstance(getattr(self._writer, '_Writer__chunk_indices', None), list):
                self._writer._Writer__chunk_indices = self._chunk_indexes   # mcap 1.6.0
            self._writer.start(profile=PROFILE, library=library)
            self._writer.flush()
        except OSError as error:
            raise FlappingInputError(f'cannot write {self.path}: {error.strerror}') from None
        self._good_offset = self._sink.offset
        self._add = self._writer.add_message

    # -- channels --
    def add_topic(self, info):
        """Register a :class:`TopicInfo` (schema shared per type); channels come per publisher."""
        if info.name in self.topics:
            return
        self._guard()
        schema_id = self._schemas.get(info.type)
        if schema_id is None:
            schema_id = self._call(self._writer.register_schema, name=info.type,
                                   encoding=info.definition_encoding,
                                   data=info.definition.encode('utf-8'))
            self._schemas[info.type] = schema_id
        info.message_count = 0
        self._channel_metadata[info.name] = (schema_id, {
            'offered_qos_profiles': qos_profiles_to_yaml(info.qos_profiles),
            'topic_type_hash': info.type_hash})
        self.topics[info.name] = info

    def _register(self, topic, publisher_gid):
        self._guard()
        info = self.topics[topic]
        schema_id, metadata = self._channel_metadata[topic]
        if publisher_gid is not None:
            metadata = dict(metadata, publisher_gid=publisher_gid)
        channel_id = self._call(self._writer.register_channel, topic=topic,
                                message_encoding=info.serialization_format,
                                schema_id=schema_id, metadata=metadata)
        channel = _Channel(channel_id, info, publisher_gid)
        self.channels.append(channel)
        return channel

    def add_publisher(self, topic, publisher_gid):
        """The channel of ``topic`` for the publisher with GID ``publisher_gid`` (hex text)."""
        key = (topic, publisher_gid)
        channel = self._publisher_channel.get(key)
        if channel is None:
            channel = self._publisher_channel[key] = self._register(topic, publisher_gid)
        return channel

    # -- messages --
    def write_to(self, channel, data, log_time, publish_time, sequence=0):
        """Append one serialized (CDR) message to ``channel``; times in ns since the epoch.

        ``sequence``: the publisher's publication sequence number (MCAP keeps 32 bits).
        """
        if self.error is not None:
            raise BagWriteError(self.path, self.error)
        sink = self._sink
        writes = sink.writes
        try:
            self._add(channel.id, log_time, data, publish_time, sequence & 0xFFFFFFFF)
        except OSError as error:
            self._fail(error)
        channel.pending += 1
        if self._pending_start is None or log_time < self._pending_start:
            self._pending_start = log_time
        if log_time > self._pending_end:
            self._pending_end = log_time
        if sink.writes != writes:   # the chunk (holding this message) went to disk
            self._commit()

    def write(self, topic, data, log_time, publish_time=None, sequence=0):
        """Append one message to ``topic``'s channel without a publisher GID."""
        channel = self._topic_channel.get(topic)
        if channel is None:
            channel = self._topic_channel[topic] = self._register(topic, None)
        self.write_to(channel, data, log_time,
                      log_time if publish_time is None else publish_time, sequence)

    def _commit(self):
        """The chunk in progress is on disk: count its messages as written."""
        for channel in self.channels:
            if channel.pending:
                channel.written += channel.pending
                channel.topic.message_count += channel.pending
                self.message_count += channel.pending
                channel.pending = 0
        if self._pending_start is not None:
            if self.start_time is None or self._pending_start < self.start_time:
                self.start_time = self._pending_start
            self.end_time = max(self.end_time, self._pending_end)
        self._pending_start, self._pending_end = None, 0
        self._good_offset = self._sink.offset

    @property
    def channel_counts(self):
        """{channel id: messages on disk}."""
        return {c.id: c.written for c in self.channels}

    def _guard(self):
        if self.error is not None:
            raise BagWriteError(self.path, self.error)

    def _call(self, function, **kwargs):
        writes = self._sink.writes
        try:
            result = function(**kwargs)
        except OSError as error:
            self._fail(error)
        if self._sink.writes != writes:
            self._commit()
        return result

    def _fail(self, error):
        self.error = error
        raise BagWriteError(self.path, error) from None

    def flush(self):
        """Close the chunk in progress and hand everything to the operating system."""
        if self.closed:
            return
        self._guard()
        self._call(self._writer.flush)

    def metadata(self):
        files = [(self.file_name, self.start_time or 0, self.end_time, self.message_count)]
        return bag_metadata(list(self.topics.values()), files)

    # -- closing --
    def close(self):
        """Write the rosbag2 metadata record and the summary, then ``metadata.yaml``.

        After a write error: see the class description. Raises :class:`BagWriteError` only if
        metadata.yaml cannot be written either (the error of the first failure is kept in
        ``error``).
        """
        if self.closed:
            return
        self.closed = True
        if self.error is None:
            for name in self.topics:   # every recorded topic has a channel, as in rosbag2
                if not any(c.topic.name == name for c in self.channels):
                    try:
                        self._register(name, None)
                    except BagWriteError:
                        break
        if self.error is None:
            try:
                self._writer.flush()
                self._commit()
                self._finish()
                self.summary_written = True
            except OSError as error:
                self.error = error
        if self.error is not None:
            self._close_after_error()
        try:
            self._sink.close()
        except OSError as error:
            self.error = self.error or error
        try:
            write_metadata_yaml(self.directory, self.metadata())
        except OSError as error:
            self.error = self.error or error
            raise BagWriteError(self.directory / METADATA_FILE, error) from None

    def _finish(self):
        self._writer.add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(self.metadata())})
        self._writer.finish()

    def _close_after_error(self):
        """Cut back to the last complete chunk; write the summary there if the disk takes it."""
        for channel in self.channels:
            channel.pending = 0
        try:
            self._sink.truncate(self._good_offset)
        except OSError:
            return
        if not self._restore_writer_state():
            return
        try:
            self._finish()
            self.summary_written = True
        except OSError:
            try:
                self._sink.truncate(self._good_offset)
            except OSError:
                pass

    def _restore_writer_state(self):
        """Make mcap's writer (1.6.0, pinned) describe what is on disk; False if it cannot."""
        writer = self._writer
        try:
            builder = writer._Writer__chunk_builder
            records = writer._Writer__record_builder
            indexes = writer._Writer__chunk_indices
            statistics = writer._Writer__statistics
        except AttributeError:
            return False
        builder.reset()
        records.end()
        if isinstance(indexes, _PackedChunkIndexes):
            indexes.keep_before(self._good_offset)
        else:
            indexes[:] = [i for i in indexes if i.chunk_start_offset < self._good_offset]
        statistics.chunk_count = len(indexes)
        statistics.message_count = self.message_count
        statistics.channel_message_counts.clear()
        statistics.channel_message_counts.update(
            {c.id: c.written for c in self.channels if c.written})
        statistics.message_start_time = self.start_time or 0
        statistics.message_end_time = self.end_time
        return True


def write_metadata_yaml(directory, metadata):
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(directory) / METADATA_FILE
    temporary = path.with_suffix('.yaml.tmp')
    with open(temporary, 'w', encoding='utf-8') as stream:
        _dump_yaml({'rosbag2_bagfile_information': metadata}, stream)
    os.replace(temporary, path)


# --- reading --------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, slots=True)
class RawMessage:
    """One recorded message: topic, log (reception) and publish time [ns], CDR bytes.

    ``sequence``: the publisher's sequence number (low 32 bits); ``channel_id``: its MCAP
    channel; ``publisher_gid``: the publisher's GID (hex) if the recorder stored it, else None.
    """

    topic: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    channel_id: int = 0
    publisher_gid: typing.Optional[str] = None


@dataclasses.dataclass(frozen=True)
class ChannelRecord:
    """An MCAP channel as stored: id, topic, message encoding, schema id, metadata."""

    id: int
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict


def _read_string(buffer, offset):
    (length,) = struct.unpack_from('<I', buffer, offset)
    start = offset + 4
    return bytes(buffer[start:start + length]).decode('utf-8'), start + length


def _read_map(buffer, offset):
    (length,) = struct.unpack_from('<I', buffer, offset)
    end = offset + 4 + length
    offset += 4
    result = {}
    while offset < end:
        key, offset = _read_string(buffer, offset)
        value, offset = _read_string(buffer, offset)
        result[key] = value
    return result, end


def _decompress(compression, data, size):
    if compression == '':
        return bytes(data)
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


def _open_chunk(body):
    """Decompress and check one chunk record body: ``(data, None)`` or ``(None, reason)``."""
    try:
        (_, _, size, crc) = struct.unpack_from('<QQQI', body, 0)
        compression, position = _read_string(body, 28)
        (length,) = struct.unpack_from('<Q', body, position)
    except (struct.error, UnicodeDecodeError):
        return None, 'chunk header unreadable'
    if position + 8 + length != len(body):
        return None, 'chunk records length disagrees with the record length'
    if size > _MAX_CHUNK:
        return None, f'absurd uncompressed chunk size {size}'
    try:
        data = _decompress(compression, body[position + 8:], size)
    except Exception as error:  # noqa: BLE001 - any decoding failure means a damaged chunk
        return None, f'{compression or "chunk"} decompression failed ({type(error).__name__})'
    if len(data) != size:
        return None, f'decompressed to {len(data)} bytes, chunk says {size}'
    if crc:
        if zlib.crc32(data) != crc:
            return None, 'chunk CRC mismatch'
        return data, None
    position = 0                  # no CRC: at least every record must fit
    while position + 9 <= size:
        (length,) = struct.unpack_from('<Q', data, position + 1)
        position += 9 + length
    if position != size:
        return None, 'a record overruns the chunk'
    return data, None


def _inner_records(data):
    """The records of a checked chunk: yields (opcode, record bytes view)."""
    view = memoryview(data)
    position, end = 0, len(data)
    unpack = struct.unpack_from
    while position + 9 <= end:
        opcode, length = unpack('<BQ', data, position)
        start = position + 9
        position = start + length
        yield opcode, view[start:position]


class _Damage:
    """A damaged range being read past: grows until an intact record other than an index."""

    def __init__(self, start, end, reason, expected_channels=None, log_times=None):
        self.start, self.end, self.reasons = start, end, [reason]
        self.log_times = log_times
        self.counts = {}
        self.indexes_seen = False
        self.unknown = False
        self.expected_channels = expected_channels

    def extend(self, end, reason):
        if self.indexes_seen:      # an index record of this range may itself be lost
            self.unknown = True
        self.end = end
        if reason not in self.reasons:
            self.reasons.append(reason)

    def close(self):
        lost = None
        if self.indexes_seen and not self.unknown and (
                self.expected_channels is None or set(self.counts) == self.expected_channels):
            lost = sum(self.counts.values())
        damaged = DamagedRange(self.start, self.end, lost, '; '.join(self.reasons),
                               self.log_times)
        damaged.by_channel = dict(self.counts) if lost is not None else None
        return damaged


class BagReader:
    """Read a bag directory, or one ``.mcap`` file, record by record, salvaging damage.

    Opening checks the input, lists the topics and checks every chunk (from the summary of a
    closed file, or by reading the file once if it has no summary, e.g. after the recorder was
    killed). A chunk with a bad CRC, that does not decompress, or a record with an absurd
    length is skipped: the reader resynchronises on the next valid record (at the offset the
    summary's chunk index gives, or the next plausible record start) and goes on. What it
    found is in :attr:`health` (:class:`~flapping_ros.bag.health.BagHealth`), one line per
    problem in ``warnings``. Every problem that leaves nothing to read is a one-line
    FlappingInputError that says which problem and what to do.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.warnings = []
        self.metadata = None
        self.mcap_path = self._locate()
        try:
            self.size = self.mcap_path.stat().st_size
            with open(self.mcap_path, 'rb'):
                pass
        except OSError as error:
            raise FlappingInputError(
                f'{self.mcap_path}: cannot be read ({error.strerror}); check its permissions') \
                from None
        self.profile = None
        self.library = None
        self.complete = False
        self.torn_at = None
        self.topics = {}
        self.schemas = {}           # id -> (name, encoding, text)
        self.channels = {}          # id -> ChannelRecord
        self._channels = {}         # id -> TopicInfo
        self._chunk_index = {}      # chunk offset -> (record length, channel ids indexed)
        self._summary_ok = False
        self.summary_problem = None
        self.unreadable_definitions = 0
        self.health = BagHealth(size=self.size)
        self.first_log_time = 0
        self.last_log_time = 0
        self._scan_topics()

    # -- locating and checking the input --
    def _locate(self):
        path = self.path
        if not path.exists():
            raise FlappingInputError(
                f'{path}: no such file or directory; give a bag directory written by '
                '`flapping-ros record` (or its .mcap file)')
        if path.is_file():
            if path.name == METADATA_FILE:
                return self._locate_in(path.parent)
            return path
        if not path.is_dir():
            raise FlappingInputError(f'{path}: not a file or directory; give a bag directory')
        return self._locate_in(path)

    def _locate_in(self, directory):
        meta_path = directory / METADATA_FILE
        if meta_path.exists():
            try:
                with open(meta_path, encoding='utf-8') as stream:
                    info = yaml.safe_load(stream)['rosbag2_bagfile_information']
                files = [directory / Path(p).name for p in info['relative_file_paths']]
                self.metadata = info
            except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
                self.warnings.append(f'{meta_path} is unreadable ({type(error).__name__}); '
                                     'reading the .mcap file instead')
                files = []
            if len(files) > 1:
                raise FlappingInputError(
                    f'{directory}: split bags ({len(files)} files) are not supported; '
                    'record without splitting')
            if files and files[0].exists():
                if info.get('storage_identifier', STORAGE_IDENTIFIER) != STORAGE_IDENTIFIER:
                    raise FlappingInputError(
                        f'{directory}: storage {info.get("storage_identifier")!r} is not MCAP; '
                        'convert it with `ros2 bag convert` to mcap')
                return files[0]
        candidates = sorted(directory.glob('*.mcap'))
        if not candidates:
            raise FlappingInputError(
                f'{directory}: no .mcap file in this directory, so it is not an MCAP bag; '
                'give the directory written by `flapping-ros record`')
        if len(candidates) > 1:
            raise FlappingInputError(
                f'{directory}: {len(candidates)} .mcap files and no usable metadata.yaml; '
                'give one of the .mcap files directly')
        return candidates[0]

    # -- record level --
    def _check_magic(self, stream):
        where = self.mcap_path
        if self.size == 0:
            raise FlappingInputError(
                f'{where}: empty file (0 bytes); the recorder wrote nothing, record again')
        magic = stream.read(8)
        if magic != _MAGIC:
            if len(magic) < 8 and _MAGIC.startswith(magic):
                raise FlappingInputError(
                    f'{where}: truncated to {self.size} bytes before the MCAP header; '
                    'nothing was recorded, record again')
            raise FlappingInputError(
                f'{where}: not an MCAP file (bad magic bytes); give a bag written by '
                '`flapping-ros record` or `ros2 bag record -s mcap`')

    def _plausible(self, stream, offset):
        """True if a record that looks valid starts at ``offset`` (used to resynchronise)."""
        if offset == self.size:
            return True
        stream.seek(offset)
        head = stream.read(9 + 48)
        if len(head) < 9:
            return False
        opcode, length = struct.unpack_from('<BQ', head, 0)
        end = offset + 9 + length
        if end > self.size:
            return False
        if opcode == _OP_CHUNK:
            if length < 40 or len(head) < 9 + 40:
                return False
            start, stop, size, _, name_length = struct.unpack_from('<QQQII', head, 9)
            if start > stop or size > _MAX_CHUNK or name_length > 8 or \
                    len(head) < 9 + 40 + name_length:
                return False
            name = head[9 + 32:9 + 32 + name_length]
            if name not in _COMPRESSIONS:
                return False
            (records,) = struct.unpack_from('<Q', head, 9 + 32 + name_length)
            if 40 + name_length + records != length:
                return False
        elif opcode == _OP_MESSAGE_INDEX:
            if length < 6 or len(head) < 15:
                return False
            (array,) = struct.unpack_from('<I', head, 11)
            if array != length - 6 or array % 16:
                return False
        elif opcode == _OP_DATA_END:
            if length != 4:
                return False
            return True
        else:
            return False
        if end == self.size:
            return True
        stream.seek(end)       # the record after it must at least look like a record
        after = stream.read(9)
        if len(after) < 9:
            return False
        opcode, length = struct.unpack('<BQ', after)
        return opcode in _KNOWN_OPCODES and end + 9 + length <= self.size

    def _chunk_end_inside(self, stream, offset):
        """End of the chunk at ``offset`` by the lengths in its header (None if unreadable)."""
        stream.seek(offset + 9)
        head = stream.read(40 + 8)
        if len(head) < 40:
            return None
        (name_length,) = struct.unpack_from('<I', head, 28)
        if name_length > 8 or len(head) < 40 + name_length:
            return None
        (records,) = struct.unpack_from('<Q', head, 32 + name_length)
        return offset + 9 + 40 + name_length + records

    def _resync(self, stream, offset):
        """Offset of the next plausible record after ``offset``, or None (nothing follows)."""
        for start in sorted(s for s in self._chunk_index if s > offset):
            if self._plausible(stream, start):
                return start
        position = offset + 1
        block = 1 << 20
        while position < self.size:
            stream.seek(position)
            data = stream.read(block + 8)
            if not data:
                break
            candidates = []
            for byte in (b'\x06', b'\x07', b'\x0f'):
                found = data.find(byte)
                while 0 <= found < block:
                    candidates.append(found)
                    found = data.find(byte, found + 1)
            for found in sorted(candidates):
                if self._plausible(stream, position + found):
                    return position + found
            position += block
        return None

    def _walk(self, found=None):
        """Yield (offset, opcode, body, chunk data) of every intact top-level record.

        A chunk's data is its decompressed, checked content (None for other records). Damaged
        ranges are skipped (and appended to ``found`` if given). Message index records are
        not yielded: they count the messages of a damaged chunk before them. Sets
        ``torn_at`` and ``complete``; stops after the footer, or at the data end of a file
        whose summary was read.
        """
        size = self.size
        damage = None
        data_ended = False
        with open(self.mcap_path, 'rb') as stream:
            self._check_magic(stream)
            offset = 8
            seek = False
            while True:
                if seek:
                    stream.seek(offset)
                    seek = False
                head = stream.read(9)
                if len(head) < 9:
                    self.torn_at = offset
                    if head and found is not None:
                        self.health.truncated_at = offset
                    break
                opcode, length = struct.unpack('<BQ', head)
                end = offset + 9 + length
                problem = data = None
                if opcode not in _KNOWN_OPCODES:
                    problem = f'unknown record opcode 0x{opcode:02x}'
                elif end > size:
                    problem = f'record length {length} runs past the end of the file'
                if problem is None:
                    body = stream.read(length)
                    if opcode == _OP_CHUNK:
                        data, problem = _open_chunk(body)
                if problem is not None and data_ended:
                    break      # in a summary section that could not be used: no data lost
                if problem is not None:
                    indexed = self._chunk_index.get(offset)
                    # Where the record ends by the chunk index, its length field, and (for a
                    # chunk) the lengths inside its header; else resynchronise by scanning.
                    ends = [offset + indexed[0]] if indexed is not None else []
                    ends.append(end)
                    if opcode == _OP_CHUNK:
                        ends.append(self._chunk_end_inside(stream, offset))
                    after = next((e for e in ends if e is not None and e <= size
                                  and self._plausible(stream, e)), None)
                    known_end = after is not None
                    if after is None:
                        after = self._resync(stream, offset)
                    seek = True
                    if after is None:
                        if damage is not None and found is not None:
                            found.append(damage.close())
                        damage = None
                        self.torn_at = offset
                        if found is not None:
                            self.health.truncated_at = offset
                        break
                    if damage is not None and damage.end == offset:
                        damage.extend(after, problem)
                    else:
                        if damage is not None and found is not None:
                            found.append(damage.close())
                        times = None
                        if indexed is not None:
                            times = indexed[2]
                        elif opcode == _OP_CHUNK and end <= size and length >= 16:
                            times = struct.unpack_from('<QQ', body, 0)
                        damage = _Damage(offset, after, problem,
                                         None if indexed is None else indexed[1], times)
                        # Only a chunk's own index records, right after its end, count its
                        # messages (a scan may have skipped some of them).
                        damage.unknown = not known_end or (
                            opcode != _OP_CHUNK and indexed is None)
                    offset = after
                    continue
                offset = end
                if opcode == _OP_MESSAGE_INDEX:
                    if damage is not None and damage.end == offset - 9 - length \
                            and length >= 6:
                        (channel_id, array) = struct.unpack_from('<HI', body, 0)
                        damage.counts[channel_id] = damage.counts.get(channel_id, 0) + array // 16
                        damage.indexes_seen = True
                        damage.end = offset
                    continue
                if damage is not None:
                    if found is not None:
                        found.append(damage.close())
                    damage = None
                yield offset - 9 - length, opcode, body, data
                if opcode == _OP_DATA_END:
                    data_ended = True
                    if self._summary_ok:
                        return
                if opcode == _OP_FOOTER:
                    self.complete = stream.read(8) == _MAGIC
                    if not self.complete:
                        self.torn_at = offset
                    return
        if damage is not None and found is not None:
            found.append(damage.close())

    def _handle_definition(self, opcode, body):
        try:
            self._parse_definition(opcode, body)
        except (struct.error, UnicodeDecodeError):
            self.unreadable_definitions += 1   # only outside a CRC-checked chunk

    def _parse_definition(self, opcode, body):
        if opcode == _OP_SCHEMA:
            (schema_id,) = struct.unpack_from('<H', body, 0)
            name, position = _read_string(body, 2)
            encoding, position = _read_string(body, position)
            (length,) = struct.unpack_from('<I', body, position)
            text = bytes(body[position + 4:position + 4 + length]).decode('utf-8', 'replace')
            self.schemas.setdefault(schema_id, (name, encoding, text))
        elif opcode == _OP_CHANNEL:
            (channel_id, schema_id) = struct.unpack_from('<HH', body, 0)
            topic, position = _read_string(body, 4)
            encoding, position = _read_string(body, position)
            metadata, _ = _read_map(body, position)
            if channel_id in self._channels:
                return
            self.channels[channel_id] = ChannelRecord(channel_id, topic, encoding, schema_id,
                                                      metadata)
            name, schema_encoding, text = self.schemas.get(schema_id, ('', '', ''))
            info = self.topics.get(topic)
            if info is None:
                info = TopicInfo(
                    name=topic, type=name,
                    qos_profiles=qos_profiles_from_yaml(metadata.get('offered_qos_profiles')),
                    type_hash=metadata.get('topic_type_hash', ''),
                    definition_encoding=schema_encoding, definition=text,
                    serialization_format=encoding)
                self.topics[topic] = info
            self._channels[channel_id] = info

    def _all_records(self, found=None):
        """Yield (opcode, body, chunk start time) of the records, chunks opened.

        Each chunk is announced by ``(_OP_CHUNK, None, its earliest log time)`` before the
        records inside it; records outside chunks have chunk start time None.
        """
        in_summary = False
        for _, opcode, body, data in self._walk(found):
            if in_summary:
                # The summary repeats schemas and channels (also those without messages).
                if opcode in (_OP_SCHEMA, _OP_CHANNEL):
                    yield opcode, body, None
                continue
            if opcode == _OP_CHUNK:
                (start_time,) = struct.unpack_from('<Q', body, 0)
                yield _OP_CHUNK, None, start_time
                for inner, record in _inner_records(data):
                    yield inner, record, start_time
            elif opcode == _OP_HEADER:
                try:
                    self.profile, position = _read_string(body, 0)
                    self.library, _ = _read_string(body, position)
                except (struct.error, UnicodeDecodeError):
                    self.profile = self.library = None
            elif opcode == _OP_DATA_END:
                in_summary = True
            else:
                yield opcode, body, None

    def _read_summary(self):
        """Topics and counts from the summary section of a closed file; None if unusable."""
        if self.size < 8 + 9 + 20 + 8:
            return None
        with open(self.mcap_path, 'rb') as stream:
            if stream.read(8) != _MAGIC:
                return None
            head = stream.read(9)
            opcode, length = struct.unpack('<BQ', head)
            if opcode != _OP_HEADER or 17 + length > self.size:
                return None
            body = stream.read(length)
            stream.seek(self.size - 8 - 29)
            footer = stream.read(29 + 8)
            if footer[-8:] != _MAGIC or footer[0] != _OP_FOOTER:
                return None
            (summary_start,) = struct.unpack_from('<Q', footer, 9)
            if not 8 < summary_start < self.size - 37:
                return None
            stream.seek(summary_start)
            summary = stream.read(self.size - 37 - summary_start)
        (crc,) = struct.unpack_from('<I', footer, 25)
        if crc and zlib.crc32(footer[:25], zlib.crc32(summary)) != crc:
            self.summary_problem = 'the summary section is damaged (CRC mismatch)'
            return None
        try:
            self.profile, position = _read_string(body, 0)
            self.library, _ = _read_string(body, position)
            statistics, position = None, 0
            while position + 9 <= len(summary):
                opcode, length = struct.unpack_from('<BQ', summary, position)
                record = memoryview(summary)[position + 9:position + 9 + length]
                position += 9 + length
                if opcode in (_OP_SCHEMA, _OP_CHANNEL):
                    self._handle_definition(opcode, record)
                elif opcode == _OP_STATISTICS:
                    (first_log, last_log) = struct.unpack_from('<QQ', record, 26)
                    (size,) = struct.unpack_from('<I', record, 42)
                    statistics = (dict(struct.iter_unpack('<HQ', bytes(record[46:46 + size]))),
                                  first_log, last_log)
                elif opcode == _OP_CHUNK_INDEX:
                    (first, last, start, length) = struct.unpack_from('<QQQQ', record, 0)
                    (size,) = struct.unpack_from('<I', record, 32)
                    channels = {c for c, _ in struct.iter_unpack(
                        '<HQ', bytes(record[36:36 + size]))}
                    self._chunk_index[start] = (length, channels, (first, last))
            usable = statistics is not None and position == len(summary)
        except (struct.error, UnicodeDecodeError):
            usable = False
        if not usable:
            self.profile = None
            self.unreadable_definitions = 0
            self.schemas.clear()
            self.channels.clear()
            self._channels.clear()
            self.topics.clear()
            self._chunk_index.clear()
            return None
        self._summary_ok = True
        return statistics

    def _scan_topics(self):
        summary = self._read_summary()
        found = []
        counts = None
        if summary is not None:
            for _ in self._walk(found):    # check every chunk (decompress and CRC)
                pass
            if not found:
                counts, self.first_log_time, self.last_log_time = summary
                self.complete = True
        if counts is None:                 # no summary, or damage: count what can be read
            found.clear()
            self.complete = False
            counts, undecodable, first, last = {}, {}, None, 0
            for opcode, body, _ in self._all_records(found):
                if opcode == _OP_MESSAGE:
                    (channel_id, _, log_time) = struct.unpack_from('<HIQ', body, 0)
                    if channel_id in self._channels:
                        counts[channel_id] = counts.get(channel_id, 0) + 1
                    else:
                        undecodable[channel_id] = undecodable.get(channel_id, 0) + 1
                    last = max(last, log_time)
                    first = log_time if first is None else min(first, log_time)
                elif opcode in (_OP_SCHEMA, _OP_CHANNEL):
                    self._handle_definition(opcode, body)
            self.first_log_time, self.last_log_time = first or 0, last
            self.health.undecodable = {c: n for c, n in undecodable.items()
                                       if c not in self._channels}
        for damaged in found:          # per topic, now that every channel is known
            if damaged.by_channel is not None:
                by_topic = {}
                for channel_id, count in damaged.by_channel.items():
                    channel = self.channels.get(channel_id)
                    topic = channel.topic if channel else f'channel {channel_id}'
                    by_topic[topic] = by_topic.get(topic, 0) + count
                damaged.lost_by_topic = by_topic
        self.health.damaged = found
        self.health.closed = self._summary_ok
        self.health.summary_problem = self.summary_problem
        self.health.complete = self.complete
        for info in self.topics.values():
            info.message_count = 0
        for channel_id, info in self._channels.items():
            info.message_count += counts.get(channel_id, 0)
        if self.profile is None:
            raise FlappingInputError(
                f'{self.mcap_path}: truncated before the end of the MCAP header; nothing was '
                'recorded, record again')
        if self.profile != PROFILE or any(
                t.serialization_format != MESSAGE_ENCODING for t in self.topics.values()):
            raise FlappingInputError(
                f'{self.mcap_path}: not a ROS 2 bag (profile {self.profile!r}, encodings '
                f'{sorted({t.serialization_format for t in self.topics.values()})}); give a '
                'bag recorded from ROS 2 (cdr messages)')
        self.message_count = sum(counts.get(c, 0) for c in self._channels)
        problems = health_lines(self.health, self.mcap_path, self.message_count)
        if self.unreadable_definitions:
            problems.append(f'{self.mcap_path}: {self.unreadable_definitions} schema or channel '
                            'record(s) outside the chunks are unreadable and were ignored')
        if self.message_count == 0 and (found or self.health.truncated_at is not None
                                        or self.health.undecodable):
            what = [d.describe() for d in found]
            if self.health.undecodable:
                what.append(f'{sum(self.health.undecodable.values())} messages whose channel '
                            'definitions were in a damaged range')
            if self.health.truncated_at is not None:
                what.append(f'truncated at byte {self.health.truncated_at} of {self.size}')
            raise FlappingInputError(
                f'{self.mcap_path}: no message can be read: {"; ".join(what)}; nothing to '
                'salvage, record again')
        self.warnings.extend(problems)

    # -- messages --
    def messages(self, topics=None, in_log_time_order=True):
        """Yield :class:`RawMessage` of the given topics (all by default), by log time.

        Lazy, chunk by chunk: a message is held back only until the next chunk starts later
        than it (chunks carry their earliest log time), so memory stays about one chunk.
        Damaged ranges found when the bag was opened are skipped again.
        """
        wanted = None if topics is None else set(topics)
        pending = []
        counter = 0
        selected = {}            # channel id -> (topic, publisher gid), or None: not wanted
        unpack = struct.unpack_from
        push = heapq.heappush
        for opcode, body, chunk_start in self._all_records():
            if opcode == _OP_MESSAGE:
                (channel_id, sequence, log_time, publish_time) = unpack('<HIQQ', body, 0)
                try:
                    target = selected[channel_id]
                except KeyError:
                    info = self._channels.get(channel_id)
                    target = None
                    if info is not None and (wanted is None or info.name in wanted):
                        target = (info.name,
                                  self.channels[channel_id].metadata.get('publisher_gid'))
                    if info is not None:
                        selected[channel_id] = target
                if target is None:
                    continue
                message = RawMessage(target[0], log_time, publish_time, sequence,
                                     bytes(body[22:]), channel_id, target[1])
                if in_log_time_order:
                    counter += 1
                    push(pending, (log_time, counter, message))
                else:
                    yield message
            elif opcode == _OP_CHUNK:
                while pending and pending[0][0] < chunk_start:
                    yield heapq.heappop(pending)[2]
            elif opcode in (_OP_SCHEMA, _OP_CHANNEL):
                self._handle_definition(opcode, body)
        while pending:
            yield heapq.heappop(pending)[2]

    def metadata_records(self):
        """Yield (name, dict) of every MCAP metadata record (e.g. rosbag2's)."""
        for opcode, body, _ in self._all_records():
            if opcode == _OP_METADATA:
                try:
                    name, position = _read_string(body, 0)
                    data, _ = _read_map(body, position)
                except (struct.error, UnicodeDecodeError):
                    continue           # a damaged metadata record outside any chunk
                yield name, data

    def summary(self):
        """A short dict for people: path, complete, message counts per topic, health."""
        return {'path': str(self.mcap_path), 'complete': self.complete,
                'messages': self.message_count,
                'topics': {t.name: {'type': t.type, 'count': t.message_count}
                           for t in self.topics.values()},
                'health': self.health.as_dict()}


def open_bag(path):
    """Open ``path`` (bag directory or .mcap) as a :class:`BagReader`."""
    return BagReader(path)


__all__ = ['BagReader', 'BagWriteError', 'BagWriter', 'ChannelRecord', 'RawMessage', 'TopicInfo',
           'bag_metadata',
           'default_bag_name', 'message_definition', 'open_bag', 'qos_profiles_from_yaml',
           'qos_profiles_to_yaml', 'type_description_hash', 'write_metadata_yaml']
