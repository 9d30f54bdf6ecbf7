"""Inspect and repair bags: ``flapping-ros bag info BAG``, ``flapping-ros bag repair BAG``.

``info`` prints what ``ros2 bag info`` prints (files, size, storage, duration, start, end,
messages per topic with type and serialization format) and the bag's health: complete,
recovered (not closed), damaged ranges, truncation. ``repair`` writes a closed, indexed copy
with metadata.yaml (default ``<BAG>_repaired`` next to the input) from a killed, disk-full,
truncated or damaged bag; the input is never modified.
"""
import sys


def add_arguments(parser):
    commands = parser.add_subparsers(dest='action', metavar='{info,repair}', required=True,
                                     parser_class=type(parser))
    info = commands.add_parser('info', help='what ros2 bag info prints, and the health')
    info.add_argument('bag', help='bag directory or .mcap file')
    repair = commands.add_parser('repair', help='write a closed, indexed copy of a bag')
    repair.add_argument('bag', help='bag directory or .mcap file (killed, damaged, ...)')
    repair.add_argument('-o', '--output', metavar='OUT',
                        help='new bag directory (default: BAG_repaired next to BAG)')
    repair.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='chunk compression of the copy (default zstd)')


def run(args):
    from flapping_ros.bag.reader import BagReader

    if args.action == 'info':
        from flapping_ros.bag.info import info_lines
        reader = BagReader(args.bag)
        print('\n'.join(info_lines(reader)), flush=True)
        return 0
    from flapping_ros.bag.repair import repair_bag
    result = repair_bag(args.bag, args.output, args.compression)
    for warning in result.warnings:
        print(f'bag repair: {warning}', file=sys.stderr, flush=True)
    topics = ', '.join(f'{name} {count}' for name, count in result.topic_counts.items())
    print(f'bag repair: wrote {result.output} ({result.message_count} messages: {topics})',
          flush=True)
    return 0


def main(argv=None):
    """Entry point (``python -m flapping_ros.cli.bag``)."""
    from flapping_ros.cli.main import run_command
    return run_command('bag', sys.modules[__name__], argv)


if __name__ == '__main__':
    sys.exit(main())
