"""Reading past damage in an MCAP file: finding the next intact record, sizing what was lost.

No ROS import. Used by :class:`flapping_ros.bag.reader.BagReader` when a record is unreadable
(bad CRC, failed decompression, absurd length, or the file ends inside it).
"""
import struct

from flapping_ros.bag.health import DamagedRange
from flapping_ros.bag.mcap_records import (
    COMPRESSIONS,
    KNOWN_OPCODES,
    MAX_CHUNK,
    OP_CHUNK,
    OP_DATA_END,
    OP_MESSAGE_INDEX,
)


def plausible_record(stream, file_size, offset):
    """True if a record that looks valid starts at byte ``offset`` (used to resynchronise).

    Only the records a writer puts between chunks count (chunk, message index, data end), each
    with its own lengths consistent, followed by the end of the file or a record that fits.
    """
    if offset == file_size:
        return True
    stream.seek(offset)
    head = stream.read(9 + 48)
    if len(head) < 9:
        return False
    opcode, length = struct.unpack_from('<BQ', head, 0)
    end = offset + 9 + length
    if end > file_size:
        return False
    if opcode == OP_CHUNK:
        if length < 40 or len(head) < 9 + 40:
            return False
        start, stop, size, _, name_length = struct.unpack_from('<QQQII', head, 9)
        if start > stop or size > MAX_CHUNK or name_length > 8 or \
                len(head) < 9 + 40 + name_length:
            return False
        name = head[9 + 32:9 + 32 + name_length]
        if name not in COMPRESSIONS:
            return False
        (records,) = struct.unpack_from('<Q', head, 9 + 32 + name_length)
        if 40 + name_length + records != length:
            return False
    elif opcode == OP_MESSAGE_INDEX:
        if length < 6 or len(head) < 15:
            return False
        (array,) = struct.unpack_from('<I', head, 11)
        if array != length - 6 or array % 16:
            return False
    elif opcode == OP_DATA_END:
        if length != 4:
            return False
        return True
    else:
        return False
    if end == file_size:
        return True
    stream.seek(end)       # the record after it must at least look like a record
    after = stream.read(9)
    if len(after) < 9:
        return False
    opcode, length = struct.unpack('<BQ', after)
    return opcode in KNOWN_OPCODES and end + 9 + length <= file_size


def chunk_end_inside(stream, offset):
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


def next_plausible_record(stream, file_size, offset, chunk_starts=()):
    """Offset of the next plausible record after ``offset``, or None (nothing follows).

    First the chunk starts the summary's chunk index gives (``chunk_starts``), then a scan for
    the opcode bytes of a chunk, message index or data end record.
    """
    for start in sorted(s for s in chunk_starts if s > offset):
        if plausible_record(stream, file_size, start):
            return start
    position = offset + 1
    block = 1 << 20
    while position < file_size:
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
            if plausible_record(stream, file_size, position + found):
                return position + found
        position += block
    return None


class Damage:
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


__all__ = ['Damage', 'chunk_end_inside', 'next_plausible_record', 'plausible_record']
