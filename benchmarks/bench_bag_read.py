"""Reading an intact bag with flapping_ros's salvaging BagReader, against the mcap library.

Writes a bag with BagWriter (5 topics, ``--messages`` messages of 300 random bytes, zstd
chunks; or reads ``--bag``), then measures the CPU time, best of ``--repeat``: opening it
(``BagReader(path)``:
summary, and since the salvaging reader, a decompress + CRC check of every chunk), reading every
message (``messages()``), and as the baseline in the same process the mcap library's seeking
reader reading every message (``make_reader(f).iter_messages()``). Prints the times and ratios.

Then the record parsing alone, at equal behaviour (issue 8 item 9): the reader's own parsing of
the records inside the chunks (``struct.unpack_from`` on a memoryview, bag/mcap_records.py)
against the pinned ``mcap.records`` parsers (``Message.read`` / ``Schema.read`` /
``Channel.read`` on a ``ReadDataStream``, as mcap's ``breakup_chunk`` does), both over the same
decompressed, CRC-checked chunks, and the whole read (the salvaging walk of BagReader, its torn
tail and damage recovery, unchanged) with either parser. The two must yield the same messages
(checked before timing).
Run it once with this checkout and once with another on PYTHONPATH for a before/after:

    python benchmarks/bench_bag_read.py [--messages 200000] [--bag DIR]
    PYTHONPATH=/path/to/other/checkout python benchmarks/bench_bag_read.py
"""
import argparse
import io
import os
import struct
import tempfile
from pathlib import Path

from cpu_timing import best


def bag_classes():
    """(BagReader, BagWriter, TopicInfo) of the flapping_ros on the path.

    A checkout before the split of bag/format.py (issue 8) has them in one module; importing
    that lets this script measure the "before" of a before/after on PYTHONPATH.
    """
    try:
        from flapping_ros.bag.metadata import TopicInfo
        from flapping_ros.bag.reader import BagReader
        from flapping_ros.bag.writer import BagWriter
    except ImportError:
        from flapping_ros.bag.format import BagReader, BagWriter, TopicInfo
    return BagReader, BagWriter, TopicInfo


def write_bag(path, count):
    _, BagWriter, TopicInfo = bag_classes()
    writer = BagWriter(path)
    topics = [f'/t{i}' for i in range(5)]
    for name in topics:
        writer.add_topic(TopicInfo(name, 'std_msgs/msg/String', [], '', 'ros2msg', 'string data'))
    payload = os.urandom(300 * 64)
    for i in range(count):
        start = (i * 300) % (len(payload) - 300)
        writer.write(topics[i % 5], payload[start:start + 300], 1_000_000_000 + i * 1000)
    writer.close()
    return writer.path


def chunk_contents(reader):
    """The decompressed, CRC-checked content of every chunk, by the reader's salvaging walk."""
    from flapping_ros.bag.mcap_records import OP_CHUNK
    return [data for _, opcode, _, data in reader._walk() if opcode == OP_CHUNK]


def parse_ours(chunks):
    """(channel, sequence, log time, publish time, data) of every message, our parsing."""
    from flapping_ros.bag.mcap_records import OP_MESSAGE, inner_records
    unpack = struct.unpack_from
    out = []
    for data in chunks:
        for opcode, body in inner_records(data):
            if opcode == OP_MESSAGE:
                out.append(unpack('<HIQQ', body, 0) + (bytes(body[22:]),))
    return out


def parse_mcap(chunks):
    """The same with ``mcap.records`` (Message/Schema/Channel ``.read``, as breakup_chunk)."""
    from mcap.data_stream import ReadDataStream
    from mcap.opcode import Opcode
    from mcap.records import Channel, Message, Schema
    out = []
    for data in chunks:
        stream = ReadDataStream(io.BytesIO(data))
        size = len(data)
        while stream.count < size:
            opcode = stream.read1()
            length = stream.read8()
            if opcode == Opcode.MESSAGE:
                m = Message.read(stream, length)
                out.append((m.channel_id, m.sequence, m.log_time, m.publish_time, m.data))
            elif opcode == Opcode.SCHEMA:
                Schema.read(stream)
            elif opcode == Opcode.CHANNEL:
                Channel.read(stream)
            else:
                stream.read(length)
    return out


def read_with_mcap_records(path):
    """Every RawMessage of the bag: BagReader's walk and recovery, records by mcap.records."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Schema

    from flapping_ros.bag.mcap_records import OP_CHANNEL, OP_CHUNK, OP_MESSAGE, OP_SCHEMA
    from flapping_ros.bag.reader import BagReader, RawMessage
    reader = BagReader(path)
    selected = {}
    for _, opcode, body, data in reader._walk():
        if opcode != OP_CHUNK:
            continue
        stream = ReadDataStream(io.BytesIO(data))
        size = len(data)
        while stream.count < size:
            inner = stream.read1()
            length = stream.read8()
            if inner == OP_MESSAGE:
                m = Message.read(stream, length)
                target = selected.get(m.channel_id)
                if target is None:
                    target = selected[m.channel_id] = (
                        reader._channels[m.channel_id].name,
                        reader.channels[m.channel_id].metadata.get('publisher_gid'))
                yield RawMessage(target[0], m.log_time, m.publish_time, m.sequence, m.data,
                                 m.channel_id, target[1])
            elif inner == OP_SCHEMA:
                Schema.read(stream)
            elif inner == OP_CHANNEL:
                Channel.read(stream)
            else:
                stream.read(length)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=200_000)
    parser.add_argument('--bag', help='an existing bag instead of a generated one')
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from mcap.reader import make_reader

    import flapping_ros
    BagReader = bag_classes()[0]
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(args.bag) if args.bag else write_bag(Path(scratch) / 'bench', args.messages)
        reader = BagReader(path)
        mcap_path = reader.mcap_path
        print(f'flapping_ros from {os.path.dirname(flapping_ros.__file__)}')
        print(f'bag {mcap_path}: {reader.message_count} messages, '
              f'{mcap_path.stat().st_size / 2 ** 20:.1f} MiB')

        def baseline():
            with open(mcap_path, 'rb') as stream:
                for _ in make_reader(stream).iter_messages(log_time_order=False):
                    pass

        def ours():
            for _ in BagReader(path).messages():
                pass

        t_open = best(lambda: BagReader(path), args.repeat)
        t_ours = best(ours, args.repeat)
        t_base = best(baseline, args.repeat)
        print(f'open:                      {t_open * 1e3:8.1f} ms')
        print(f'open + every message:      {t_ours * 1e3:8.1f} ms')
        print(f'mcap library seeking read: {t_base * 1e3:8.1f} ms (baseline)')
        print(f'ratio ours / baseline:     {t_ours / t_base:8.3f}')
        print(f'ratio open / baseline:     {t_open / t_base:8.3f}')
        try:
            import flapping_ros.bag.mcap_records  # noqa: F401
        except ImportError:
            print('(no flapping_ros.bag.mcap_records here: no parser comparison)')
            return

        chunks = chunk_contents(reader)
        if parse_ours(chunks) != parse_mcap(chunks):
            raise SystemExit('the two parsers disagree; no timing')
        ours_all = [(m.topic, m.log_time, m.publish_time, m.sequence, m.data)
                    for m in BagReader(path).messages(in_log_time_order=False)]
        theirs_all = [(m.topic, m.log_time, m.publish_time, m.sequence, m.data)
                      for m in read_with_mcap_records(path)]
        if ours_all != theirs_all:
            raise SystemExit('BagReader and the mcap.records variant disagree; no timing')

        def ours_unordered():
            for _ in BagReader(path).messages(in_log_time_order=False):
                pass

        def theirs_unordered():
            for _ in read_with_mcap_records(path):
                pass

        t_parse_ours = best(lambda: parse_ours(chunks), args.repeat)
        t_parse_mcap = best(lambda: parse_mcap(chunks), args.repeat)
        t_read_ours = best(ours_unordered, args.repeat)
        t_read_mcap = best(theirs_unordered, args.repeat)
        print(f'record parsing, ours (struct):            {t_parse_ours * 1e3:8.1f} ms')
        print(f'record parsing, mcap.records (baseline):  {t_parse_mcap * 1e3:8.1f} ms')
        print(f'ratio ours / mcap.records, parsing:       {t_parse_ours / t_parse_mcap:8.3f}')
        print(f'open + read (file order), ours:           {t_read_ours * 1e3:8.1f} ms')
        print(f'open + read (file order), mcap.records:   {t_read_mcap * 1e3:8.1f} ms')
        print(f'ratio ours / mcap.records, whole read:    {t_read_ours / t_read_mcap:8.3f}')


if __name__ == '__main__':
    main()
