"""Reading rosbag2 MCAP bags, also torn or damaged ones: topics, counts and messages (no ROS).

:class:`BagReader` reads bags written by rosbag2's MCAP storage plugin (ROS 2 Jazzy) or
:class:`~flapping_ros.bag.writer.BagWriter`, plain ``.mcap`` files and bags whose recorder was
killed: it reads record by record and stops cleanly before a record that was only partly
written, so everything in complete chunks is recovered; damaged chunks are skipped
(:mod:`flapping_ros.bag.salvage`) and reported in :attr:`BagReader.health`.
"""
import dataclasses
import heapq
import struct
import typing
import zlib
from pathlib import Path

import yaml

from flapping_ros.bag.health import BagHealth, health_lines
from flapping_ros.bag.mcap_records import (
    KNOWN_OPCODES,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_SCHEMA,
    OP_STATISTICS,
    inner_records,
    open_chunk,
    read_map,
    read_string,
)
from flapping_ros.bag.metadata import (
    MESSAGE_ENCODING,
    METADATA_FILE,
    PROFILE,
    STORAGE_IDENTIFIER,
    TopicInfo,
    qos_profiles_from_yaml,
)
from flapping_ros.bag.salvage import (
    Damage,
    chunk_end_inside,
    next_plausible_record,
    plausible_record,
)
from flapping_ros.util.errors import FlappingInputError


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
        if magic != MAGIC:
            if len(magic) < 8 and MAGIC.startswith(magic):
                raise FlappingInputError(
                    f'{where}: truncated to {self.size} bytes before the MCAP header; '
                    'nothing was recorded, record again')
            raise FlappingInputError(
                f'{where}: not an MCAP file (bad magic bytes); give a bag written by '
                '`flapping-ros record` or `ros2 bag record -s mcap`')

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
                if opcode not in KNOWN_OPCODES:
                    problem = f'unknown record opcode 0x{opcode:02x}'
                elif end > size:
                    problem = f'record length {length} runs past the end of the file'
                if problem is None:
                    body = stream.read(length)
                    if opcode == OP_CHUNK:
                        data, problem = open_chunk(body)
                if problem is not None and data_ended:
                    break      # in a summary section that could not be used: no data lost
                if problem is not None:
                    indexed = self._chunk_index.get(offset)
                    # Where the record ends by the chunk index, its length field, and (for a
                    # chunk) the lengths inside its header; else resynchronise by scanning.
                    ends = [offset + indexed[0]] if indexed is not None else []
                    ends.append(end)
                    if opcode == OP_CHUNK:
                        ends.append(chunk_end_inside(stream, offset))
                    after = next((e for e in ends if e is not None and e <= size
                                  and plausible_record(stream, self.size, e)), None)
                    known_end = after is not None
                    if after is None:
                        after = next_plausible_record(stream, self.size, offset, self._chunk_index)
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
                        elif opcode == OP_CHUNK and end <= size and length >= 16:
                            times = struct.unpack_from('<QQ', body, 0)
                        damage = Damage(offset, after, problem,
                                         None if indexed is None else indexed[1], times)
                        # Only a chunk's own index records, right after its end, count its
                        # messages (a scan may have skipped some of them).
                        damage.unknown = not known_end or (
                            opcode != OP_CHUNK and indexed is None)
                    offset = after
                    continue
                offset = end
                if opcode == OP_MESSAGE_INDEX:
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
                if opcode == OP_DATA_END:
                    data_ended = True
                    if self._summary_ok:
                        return
                if opcode == OP_FOOTER:
                    self.complete = stream.read(8) == MAGIC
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
        if opcode == OP_SCHEMA:
            (schema_id,) = struct.unpack_from('<H', body, 0)
            name, position = read_string(body, 2)
            encoding, position = read_string(body, position)
            (length,) = struct.unpack_from('<I', body, position)
            text = bytes(body[position + 4:position + 4 + length]).decode('utf-8', 'replace')
            self.schemas.setdefault(schema_id, (name, encoding, text))
        elif opcode == OP_CHANNEL:
            (channel_id, schema_id) = struct.unpack_from('<HH', body, 0)
            topic, position = read_string(body, 4)
            encoding, position = read_string(body, position)
            metadata, _ = read_map(body, position)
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

        Each chunk is announced by ``(OP_CHUNK, None, its earliest log time)`` before the
        records inside it; records outside chunks have chunk start time None.
        """
        in_summary = False
        for _, opcode, body, data in self._walk(found):
            if in_summary:
                # The summary repeats schemas and channels (also those without messages).
                if opcode in (OP_SCHEMA, OP_CHANNEL):
                    yield opcode, body, None
                continue
            if opcode == OP_CHUNK:
                (start_time,) = struct.unpack_from('<Q', body, 0)
                yield OP_CHUNK, None, start_time
                for inner, record in inner_records(data):
                    yield inner, record, start_time
            elif opcode == OP_HEADER:
                try:
                    self.profile, position = read_string(body, 0)
                    self.library, _ = read_string(body, position)
                except (struct.error, UnicodeDecodeError):
                    self.profile = self.library = None
            elif opcode == OP_DATA_END:
                in_summary = True
            else:
                yield opcode, body, None

    def _read_summary(self):
        """Topics and counts from the summary section of a closed file; None if unusable."""
        if self.size < 8 + 9 + 20 + 8:
            return None
        with open(self.mcap_path, 'rb') as stream:
            if stream.read(8) != MAGIC:
                return None
            head = stream.read(9)
            opcode, length = struct.unpack('<BQ', head)
            if opcode != OP_HEADER or 17 + length > self.size:
                return None
            body = stream.read(length)
            stream.seek(self.size - 8 - 29)
            footer = stream.read(29 + 8)
            if footer[-8:] != MAGIC or footer[0] != OP_FOOTER:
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
            self.profile, position = read_string(body, 0)
            self.library, _ = read_string(body, position)
            statistics, position = None, 0
            while position + 9 <= len(summary):
                opcode, length = struct.unpack_from('<BQ', summary, position)
                record = memoryview(summary)[position + 9:position + 9 + length]
                position += 9 + length
                if opcode in (OP_SCHEMA, OP_CHANNEL):
                    self._handle_definition(opcode, record)
                elif opcode == OP_STATISTICS:
                    (first_log, last_log) = struct.unpack_from('<QQ', record, 26)
                    (size,) = struct.unpack_from('<I', record, 42)
                    statistics = (dict(struct.iter_unpack('<HQ', bytes(record[46:46 + size]))),
                                  first_log, last_log)
                elif opcode == OP_CHUNK_INDEX:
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
                if opcode == OP_MESSAGE:
                    (channel_id, _, log_time) = struct.unpack_from('<HIQ', body, 0)
                    if channel_id in self._channels:
                        counts[channel_id] = counts.get(channel_id, 0) + 1
                    else:
                        undecodable[channel_id] = undecodable.get(channel_id, 0) + 1
                    last = max(last, log_time)
                    first = log_time if first is None else min(first, log_time)
                elif opcode in (OP_SCHEMA, OP_CHANNEL):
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
            if opcode == OP_MESSAGE:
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
            elif opcode == OP_CHUNK:
                while pending and pending[0][0] < chunk_start:
                    yield heapq.heappop(pending)[2]
            elif opcode in (OP_SCHEMA, OP_CHANNEL):
                self._handle_definition(opcode, body)
        while pending:
            yield heapq.heappop(pending)[2]

    def metadata_records(self):
        """Yield (name, dict) of every MCAP metadata record (e.g. rosbag2's)."""
        for opcode, body, _ in self._all_records():
            if opcode == OP_METADATA:
                try:
                    name, position = read_string(body, 0)
                    data, _ = read_map(body, position)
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


__all__ = ['BagReader', 'ChannelRecord', 'RawMessage', 'open_bag']
