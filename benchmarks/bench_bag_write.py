"""Writing bags with flapping_ros's BagWriter, against the mcap library's own writers.

Writes ``--messages`` std_msgs/msg/String messages (300 bytes of CDR each, 5 topics, zstd chunks
of 256 KiB) three ways and measures the CPU time of this process, best of ``--repeat``:

* ``BagWriter`` (bag/writer.py) as the recorder uses it: one channel per (topic, publisher),
  ``write_to`` with log time, publish time and sequence, counts of what is on disk, then
  ``close`` (summary, the ``rosbag2`` metadata record, metadata.yaml);
* the baseline in the same process: ``mcap.writer.Writer`` (pinned; BagWriter builds on it)
  with ``add_message`` of the same bytes to a buffered file, then ``finish``;
* ``mcap_ros2.writer.Writer`` (mcap-ros2-support, pinned): it takes a message object, not
  serialized bytes, so it serializes each one (``{'data': text}``) before writing.

Prints us per message and the ratios.

    python benchmarks/bench_bag_write.py [--messages 100000] [--repeat 5]
"""
import argparse
import os
import random
import shutil
import string
import tempfile
from pathlib import Path

from cpu_timing import best

TYPE = 'std_msgs/msg/String'
DEFINITION = 'string data\n'
CHUNK_SIZE = 256 * 1024


def cdr_string(text):
    """The CDR (little endian) of a std_msgs/String holding ``text``."""
    raw = text.encode()
    return b'\x00\x01\x00\x00' + (len(raw) + 1).to_bytes(4, 'little') + raw + b'\x00'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=100_000)
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    from mcap_ros2.writer import Writer as Ros2Writer

    import flapping_ros
    try:
        from flapping_ros.bag.metadata import TopicInfo
        from flapping_ros.bag.reader import BagReader
        from flapping_ros.bag.writer import BagWriter
    except ImportError:    # a checkout before the split of bag/format.py (issue 8)
        from flapping_ros.bag.format import BagReader, BagWriter, TopicInfo

    rng = random.Random(8)
    texts = [''.join(rng.choices(string.ascii_letters, k=288)) for _ in range(64)]
    payloads = [cdr_string(text) for text in texts]
    topics = [f'/t{i}' for i in range(5)]
    count = args.messages
    print(f'flapping_ros from {os.path.dirname(flapping_ros.__file__)}')
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)

        def ours():
            path = scratch / 'ours'
            shutil.rmtree(path, ignore_errors=True)
            writer = BagWriter(path, chunk_size=CHUNK_SIZE)
            channels = []
            for name in topics:
                writer.add_topic(TopicInfo(name, TYPE, [], '', 'ros2msg', DEFINITION))
                channels.append(writer.add_publisher(name, f'{len(channels):032x}'))
            for i in range(count):
                stamp = 1_000_000_000 + i * 1000
                writer.write_to(channels[i % 5], payloads[i % 64], stamp, stamp, i // 5)
            writer.close()
            return writer

        def mcap_writer():
            with open(scratch / 'plain.mcap', 'wb') as stream:
                writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
                writer.start(profile='ros2', library='bench')
                schema = writer.register_schema(TYPE, 'ros2msg', DEFINITION.encode())
                channels = [writer.register_channel(name, 'cdr', schema) for name in topics]
                for i in range(count):
                    stamp = 1_000_000_000 + i * 1000
                    writer.add_message(channels[i % 5], stamp, payloads[i % 64], stamp, i // 5)
                writer.finish()

        def mcap_ros2_writer():
            with open(scratch / 'ros2.mcap', 'wb') as stream:
                writer = Ros2Writer(stream, chunk_size=CHUNK_SIZE)
                schema = writer.register_msgdef(TYPE, DEFINITION)
                for i in range(count):
                    stamp = 1_000_000_000 + i * 1000
                    writer.write_message(topics[i % 5], schema, {'data': texts[i % 64]},
                                         stamp, stamp, i // 5)
                writer.finish()

        written = ours()
        mcap_writer()
        mcap_ros2_writer()
        reader = BagReader(written.directory)
        if reader.message_count != count or not reader.complete:
            raise SystemExit('BagWriter bag does not read back complete; no timing')
        with open(scratch / 'ros2.mcap', 'rb') as stream:
            first = next(make_reader(stream).iter_messages())[2].data
        if first != payloads[0]:
            raise SystemExit('mcap_ros2 did not write the same CDR; no timing')
        per = 1e6 / count
        t_ours = best(ours, args.repeat) * per
        t_mcap = best(mcap_writer, args.repeat) * per
        t_ros2 = best(mcap_ros2_writer, args.repeat) * per
        print(f'{count} messages of {len(payloads[0])} bytes, CPU us per message, best of '
              f'{args.repeat}')
        print(f'  BagWriter (write_to, close):          {t_ours:7.2f} us')
        print(f'  mcap Writer (add_message, finish):    {t_mcap:7.2f} us (baseline)')
        print(f'  mcap_ros2 Writer (serializes each):   {t_ros2:7.2f} us')
        print(f'  ratio BagWriter / mcap Writer:        {t_ours / t_mcap:7.3f}')
        print(f'  ratio BagWriter / mcap_ros2 Writer:   {t_ours / t_ros2:7.3f}')


if __name__ == '__main__':
    main()
