"""Damaged copies of an intact bag, and its chunks as the `mcap` library reads them.

The chunk layout (offsets, lengths) and each chunk's messages come from the `mcap` library
(its summary's chunk indexes and its own chunk decoder), independently of flapping_ros's reader.
"""
import io
import shutil
import struct

from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.writer import BagWriter


class ChunkInfo:
    """One chunk of the intact file: where it is and the messages in it."""

    def __init__(self, index, start, length, index_length, compressed_at, compressed_size,
                 messages):
        self.index, self.start, self.length = index, start, length
        self.index_length = index_length
        self.compressed_at, self.compressed_size = compressed_at, compressed_size
        self.messages = messages       # [(channel_id, sequence, log_time, publish_time, data)]

    @property
    def end(self):
        return self.start + self.length


def _key(message):
    return (message.channel_id, message.sequence, message.log_time, message.publish_time,
            bytes(message.data))


def chunks(mcap_path):
    """The chunks of a closed MCAP file, in file order (`mcap` library)."""
    data = mcap_path.read_bytes()
    with open(mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    found = []
    for i, index in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)):
        record = data[index.chunk_start_offset:index.chunk_start_offset + index.chunk_length]
        chunk = next(iter(StreamReader(io.BytesIO(record), skip_magic=True,
                                       emit_chunks=True).records))
        assert isinstance(chunk, Chunk)
        messages = [_key(m) for m in breakup_chunk(chunk) if isinstance(m, Message)]
        compressed_at = index.chunk_start_offset + index.chunk_length - index.compressed_size
        found.append(ChunkInfo(i, index.chunk_start_offset, index.chunk_length,
                               index.message_index_length, compressed_at,
                               index.compressed_size, messages))
    return found


def all_messages(mcap_path):
    """Every message of an MCAP file by the `mcap` library's seeking reader (uses the summary)."""
    with open(mcap_path, 'rb') as stream:
        reader = make_reader(stream)
        return [(channel.topic, _key(message))
                for _, channel, message in reader.iter_messages(log_time_order=False)]


def copy_bag(source, target, mutate, keep_metadata=True):
    """Copy bag directory ``source`` to ``target``, passing the .mcap bytes through ``mutate``."""
    target.mkdir()
    (mcap,) = source.glob('*.mcap')
    data = bytearray(mcap.read_bytes())
    data = mutate(data)
    (target / mcap.name).write_bytes(bytes(data))
    if keep_metadata and (source / 'metadata.yaml').exists():
        shutil.copy(source / 'metadata.yaml', target / 'metadata.yaml')
    return target / mcap.name


def flip_bit(chunk, bit=3):
    """A mutation that flips one bit in the middle of ``chunk``'s compressed data."""
    def mutate(data):
        data[chunk.compressed_at + chunk.compressed_size // 2] ^= 1 << bit
        return data
    return mutate


def set_length(chunk, length=2 ** 62):
    """A mutation that sets ``chunk``'s record length field to ``length``."""
    def mutate(data):
        struct.pack_into('<Q', data, chunk.start + 1, length)
        return data
    return mutate


def cut(at):
    """A mutation that truncates the file at byte ``at``."""
    def mutate(data):
        return data[:at]
    return mutate


TOPICS = ('/a', '/b', '/c')


def write_bag(path, compression='zstd', count=600, chunk_size=4096, seed=1):
    """A bag of random payloads on three topics, many small chunks."""
    import random
    rng = random.Random(seed)
    writer = BagWriter(path, compression=compression, chunk_size=chunk_size)
    for name in TOPICS:
        writer.add_topic(TopicInfo(name, 'std_msgs/msg/String', [], '', 'ros2msg',
                                   'string data'))
    for i in range(count):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(40, 200)))
        writer.write(TOPICS[i % 3], data, 10 ** 18 + i * 10 ** 6, 10 ** 18 + i * 10 ** 6 - 5,
                     i)
    writer.close()
    return writer.path
