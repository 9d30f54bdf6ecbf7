"""Writing a rosbag2 bag: ``metadata.yaml`` plus one MCAP file, safe against kills and full disks.

No ROS import. The MCAP records are written by the ``mcap`` library's Writer (pinned); this
module adds what rosbag2 puts around them (schemas per type, channels per publisher with their
QoS metadata, the ``rosbag2`` metadata record, metadata.yaml), counts only what is on disk, and
on a write error cuts the file back to its last complete chunk.
"""
import array
import datetime
import errno
from pathlib import Path

from flapping_ros.bag.metadata import (
    METADATA_FILE,
    PROFILE,
    bag_metadata,
    dump_yaml,
    qos_profiles_to_yaml,
    write_metadata_yaml,
)
from flapping_ros.util.errors import FlappingInputError


def default_bag_name(now=None):
    """``flapping_YYYY_MM_DD-HH_MM_SS`` (rosbag2 names its bags the same way)."""
    now = now or datetime.datetime.now()
    return now.strftime('flapping_%Y_%m_%d-%H_%M_%S')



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

    Kept: 1.01-1.05x the CPU of mcap's Writer (it wraps it); 0.6x mcap_ros2's (bench_bag_write.py).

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
        self._writer.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(self.metadata())})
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


__all__ = ['BagWriteError', 'BagWriter', 'default_bag_name']
