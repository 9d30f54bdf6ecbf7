"""Reading an intact bag with flapping_ros's salvaging BagReader, against the mcap library.

Writes a bag with BagWriter (5 topics, ``--messages`` messages of 300 random bytes, zstd
chunks; or reads ``--bag``), then measures the CPU time, best of ``--repeat``: opening it
(``BagReader(path)``:
summary, and since the salvaging reader, a decompress + CRC check of every chunk), reading every
message (``messages()``), and as the baseline in the same process the mcap library's seeking
reader reading every message (``make_reader(f).iter_messages()``). Prints the times and ratios.
Run it once with this checkout and once with another on PYTHONPATH for a before/after:

    python benchmarks/bench_bag_read.py [--messages 200000] [--bag DIR]
    PYTHONPATH=/path/to/other/checkout python benchmarks/bench_bag_read.py
"""
import argparse
import os
import tempfile
import time
from pathlib import Path


def write_bag(path, count):
    from flapping_ros.bag.metadata import TopicInfo
    from flapping_ros.bag.writer import BagWriter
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


def best(function, repeat):
    """Least CPU time [s] of this process over ``repeat`` calls (robust on a shared machine)."""
    times = []
    for _ in range(repeat):
        started = time.process_time()
        function()
        times.append(time.process_time() - started)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=200_000)
    parser.add_argument('--bag', help='an existing bag instead of a generated one')
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from mcap.reader import make_reader

    import flapping_ros
    from flapping_ros.bag.reader import BagReader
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


if __name__ == '__main__':
    main()
