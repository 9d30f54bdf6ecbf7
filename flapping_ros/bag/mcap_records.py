"""MCAP records at the byte level: opcodes, strings and maps, and chunks (no ROS import).

The layout is the MCAP specification's (https://mcap.dev/spec): a record is an opcode byte, a
uint64 length and that many bytes; strings are a uint32 length and UTF-8 bytes; maps a uint32
byte length and key/value strings. A chunk holds records, compressed (zstd or lz4) and checked
by a CRC-32 of the uncompressed bytes. :class:`flapping_ros.bag.reader.BagReader` walks the
file with these helpers and parses the few fields it needs with ``struct`` in place rather than
building one ``mcap.records`` object per record (measured: :func:`inner_records`).
"""
import struct
import zlib

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F
#: Opcodes the MCAP specification defines (0x01 header ... 0x10 metadata index).
KNOWN_OPCODES = frozenset(range(0x01, 0x11))
#: Chunk compressions a bag may use (as stored in the chunk record).
COMPRESSIONS = (b'', b'zstd', b'lz4')
#: Larger uncompressed chunk sizes [bytes] are taken as a damaged field.
MAX_CHUNK = 1 << 32


def read_string(buffer, offset):
    """The MCAP string at byte ``offset`` of ``buffer`` and the offset after it."""
    (length,) = struct.unpack_from('<I', buffer, offset)
    start = offset + 4
    return bytes(buffer[start:start + length]).decode('utf-8'), start + length


def read_map(buffer, offset):
    """The MCAP ``map<string, string>`` at byte ``offset`` as a dict, and the offset after it."""
    (length,) = struct.unpack_from('<I', buffer, offset)
    end = offset + 4 + length
    offset += 4
    result = {}
    while offset < end:
        key, offset = read_string(buffer, offset)
        value, offset = read_string(buffer, offset)
        result[key] = value
    return result, end


def decompress(compression, data, size):
    """The uncompressed bytes of a chunk (``''``, ``'zstd'`` or ``'lz4'``; ``size`` in bytes)."""
    if compression == '':
        return bytes(data)
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


def open_chunk(body):
    """Decompress and check one chunk record body: ``(data, None)`` or ``(None, reason)``."""
    try:
        (_, _, size, crc) = struct.unpack_from('<QQQI', body, 0)
        compression, position = read_string(body, 28)
        (length,) = struct.unpack_from('<Q', body, position)
    except (struct.error, UnicodeDecodeError):
        return None, 'chunk header unreadable'
    if position + 8 + length != len(body):
        return None, 'chunk records length disagrees with the record length'
    if size > MAX_CHUNK:
        return None, f'absurd uncompressed chunk size {size}'
    try:
        data = decompress(compression, body[position + 8:], size)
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


def inner_records(data):
    """The records of a checked chunk: yields (opcode, record bytes view).

    Kept over mcap.records: 0.36x its parse time, 0.56-0.58x whole read (bench_bag_read.py).
    """
    view = memoryview(data)
    position, end = 0, len(data)
    unpack = struct.unpack_from
    while position + 9 <= end:
        opcode, length = unpack('<BQ', data, position)
        start = position + 9
        position = start + length
        yield opcode, view[start:position]


__all__ = ['COMPRESSIONS', 'KNOWN_OPCODES', 'MAGIC', 'MAX_CHUNK', 'decompress', 'inner_records',
           'open_chunk', 'read_map', 'read_string']
