"""Record the rig's topics into a rosbag2-compatible MCAP bag (``ros2 run flapping_ros record``).

By default it records, relative to its namespace, what the rig publishes: ``odom``,
``wrench/lift``, ``wrench/drag``, ``wrench/aero``, ``diagnostics``, ``rig/parameters`` (every
parameter set in force, so the bag alone knows M, A, Re_f, the rig's size and the nine
constants at every instant) and ``/clock``. Any topics can be given instead, or ``-a`` for all.

Each topic is subscribed as soon as a publisher appears, with the QoS its publishers offer
(rosbag2's rule), taking serialized messages straight from the middleware; the publishers'
QoS go into the bag. Chunks are compressed (zstd by default) and flushed to disk at least every
``--flush-interval`` seconds, so a recorder killed with SIGKILL loses at most that much.
SIGINT or SIGTERM closes the bag properly; at the end a per-topic report is printed, with the
messages lost on the way when the publisher's sequence numbers show gaps.
"""
import sys
import time

from .errors import FlappingInputError
from .node_runtime import StopRequest, init_context, own_arguments, stop_on_signals

DEFAULT_TOPICS = ('odom', 'wrench/lift', 'wrench/drag', 'wrench/aero', 'diagnostics',
                  'rig/parameters', '/clock')
WAIT_TIMEOUT_NS = 50_000_000
#: Most messages taken from one topic before looking at the others again.
DRAIN_LIMIT = 1000


def build_parser(prog='record'):
    from .cli import OneLineArgumentParser
    parser = OneLineArgumentParser(
        prog=prog, description=__doc__.strip().splitlines()[0],
        epilog='ROS arguments go after --ros-args (e.g. -r __ns:=/rig1 to record that rig).')
    parser.add_argument('topics', nargs='*',
                        help='topics to record (default: the rig\'s, relative to the '
                        'namespace: ' + ' '.join(DEFAULT_TOPICS) + ')')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic')
    parser.add_argument('-o', '--output', help='bag directory to create '
                        '(default: flapping_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='chunk compression (default zstd)')
    parser.add_argument('--chunk-size', type=int, default=256 * 1024, metavar='BYTES',
                        help='close a chunk once it holds this many bytes (default 262144)')
    parser.add_argument('--flush-interval', type=float, default=0.5, metavar='S',
                        help='write the chunk in progress to disk at least this often, the most '
                        'a SIGKILL can lose (default 0.5 s)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='stop by itself S seconds (wall time) after the first message')
    return parser


def _check(args):
    if args.all and args.topics:
        raise FlappingInputError('give topics or -a/--all, not both')
    if args.chunk_size < 1024:
        raise FlappingInputError(f'--chunk-size must be >= 1024 bytes, got {args.chunk_size}')
    if not 0.01 <= args.flush_interval <= 60:
        raise FlappingInputError(
            f'--flush-interval must be in [0.01, 60] s, got {args.flush_interval:g}')
    if args.duration is not None and not args.duration > 0:
        raise FlappingInputError(f'--duration must be > 0 s, got {args.duration:g}')


class _Topic:
    """A recorded topic: its subscription and what it received."""

    __slots__ = ('name', 'type', 'subscription', 'msg_type', 'count', 'lost', 'last_sequence',
                 'publishers', 'first_time', 'last_time')

    def __init__(self, name, type_name, subscription, publishers):
        self.name, self.type, self.subscription = name, type_name, subscription
        self.msg_type = subscription.msg_type
        self.publishers = publishers
        self.count = self.lost = 0
        self.last_sequence = None
        self.first_time = self.last_time = None


class Recorder:
    """Discovers topics, subscribes to them and writes every message to a BagWriter.

    It does not use an executor: one wait set over its subscriptions, and each ready
    subscription is drained with ``take`` (the cheapest way rclpy offers to receive), which
    keeps up with the rig's 1 kHz on every topic on this 2-core machine.
    """

    def __init__(self, node, writer, topics, record_all=False, flush_interval=0.5,
                 duration=None):
        self.node = node
        self.writer = writer
        self.requested = list(topics)   # fully qualified (node.resolve_topic_name)
        self.record_all = record_all
        self.flush_interval = flush_interval
        self.duration = duration
        self.topics = {}
        self.skipped = set()
        self.stop_requested = False
        self.first_message = None
        self._wait_set = None
        self._wait_size = -1
        self._definitions = {}

    # -- discovery --
    def discover(self):
        """Subscribe to every wanted topic that has a publisher; returns True if all found."""
        from .bag_format import TopicInfo, message_definition, type_description_hash
        from .bag_qos import message_class, qos_to_dict, subscription_qos

        if self.record_all:
            names = [name for name, _ in self.node.get_topic_names_and_types()]
        else:
            names = self.requested
        for name in names:
            if name in self.topics or name in self.skipped:
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue
            type_name = infos[0].topic_type
            others = {i.topic_type for i in infos} - {type_name}
            if others:
                self.node.get_logger().warning(
                    f'{name}: publishers of several types {sorted(others | {type_name})}; '
                    f'recording {type_name}')
                infos = [i for i in infos if i.topic_type == type_name]
            try:
                msg_type = message_class(type_name)
                if type_name not in self._definitions:
                    self._definitions[type_name] = message_definition(type_name)
                encoding, definition = self._definitions[type_name]
            except FlappingInputError as error:
                self.node.get_logger().error(f'not recording {name}: {error}')
                self.skipped.add(name)
                continue
            offered = [qos_to_dict(i.qos_profile) for i in infos]
            type_hash = str(infos[0].topic_type_hash)
            if type_hash == 'INVALID':
                type_hash = type_description_hash(type_name)
            self.writer.add_topic(TopicInfo(name, type_name, offered, type_hash, encoding,
                                            definition))
            qos = subscription_qos(offered)
            subscription = self.node.create_subscription(
                msg_type, name, lambda _: None, qos, raw=True)
            self.topics[name] = _Topic(name, type_name, subscription, len(infos))
            self.node.get_logger().info(
                f'subscribed to {name} [{type_name}] ({qos.reliability.short_key}, '
                f'{qos.durability.short_key}, {len(infos)} publisher(s))')
            self.poll(0)  # keep the topics already recorded flowing while discovering
        return not self.record_all and all(n in self.topics or n in self.skipped
                                           for n in self.requested)

    # -- receiving --
    def _drain(self, topic):
        take = topic.subscription.handle.take_message
        msg_type = topic.msg_type
        write = self.writer.write
        name = topic.name
        for _ in range(DRAIN_LIMIT):  # then the other topics get their turn
            taken = take(msg_type, True)
            if taken is None:
                return
            data, info = taken
            received = info['received_timestamp']
            sequence = info.get('publication_sequence_number') or 0
            write(name, data, received, info['source_timestamp'], sequence)
            if topic.last_sequence is not None and sequence > topic.last_sequence + 1:
                topic.lost += sequence - topic.last_sequence - 1
            topic.last_sequence = sequence
            topic.count += 1
            if topic.first_time is None:
                topic.first_time = received
                if self.first_message is None:
                    self.first_message = time.monotonic()
            topic.last_time = received

    def poll(self, timeout_ns=WAIT_TIMEOUT_NS):
        """Wait up to ``timeout_ns`` for messages and write all that have arrived."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        topics = list(self.topics.values())
        if not topics:
            time.sleep(timeout_ns / 1e9)
            return
        if self._wait_size != len(topics):
            self._wait_set = _rclpy.WaitSet(len(topics), 0, 0, 0, 0, 0,
                                            self.node.context.handle)
            self._wait_size = len(topics)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for topic in topics:
            wait_set.add_subscription(topic.subscription.handle)
        wait_set.wait(timeout_ns)
        ready = set(wait_set.get_ready_entities('subscription'))
        for topic in topics:
            if topic.subscription.handle.pointer in ready:
                self._drain(topic)

    def run(self):
        """Record until a signal, or ``duration`` after the first message."""
        next_discovery = next_flush = time.monotonic()
        discovery_period = 0.1
        while not self.stop_requested:
            now = time.monotonic()
            if now >= next_discovery:
                if self.discover():
                    discovery_period = 1.0
                next_discovery = now + discovery_period
            if now >= next_flush:
                self.writer.flush()
                next_flush = now + self.flush_interval
            if (self.duration is not None and self.first_message is not None
                    and now - self.first_message >= self.duration):
                break
            self.poll()
        if self.topics:
            self.poll(0)  # what has already arrived

    # -- report --
    def report_lines(self):
        writer = self.writer
        lines = [f'record: wrote {writer.directory} ({writer.message_count} messages'
                 f'{self._size_text()})']
        width = max([len(t.name) for t in self.topics.values()] + [5])
        type_width = max([len(t.type) for t in self.topics.values()] + [4])
        lines.append(f'  {"topic":<{width}}  {"type":<{type_width}}  {"messages":>9}  '
                     f'{"rate [Hz]":>9}  {"lost":>5}')
        for topic in self.topics.values():
            rate = ''
            if topic.count > 1 and topic.last_time > topic.first_time:
                rate = f'{(topic.count - 1) / ((topic.last_time - topic.first_time) / 1e9):.1f}'
            lost = str(topic.lost) if topic.publishers == 1 else 'n/a'
            lines.append(f'  {topic.name:<{width}}  {topic.type:<{type_width}}  '
                         f'{topic.count:>9}  {rate:>9}  {lost:>5}')
        missing = [n for n in self.requested if n not in self.topics] if not self.record_all \
            else []
        if missing:
            lines.append('  never published (not recorded): ' + ', '.join(missing))
        return lines

    def _size_text(self):
        try:
            size = self.writer.path.stat().st_size
        except OSError:
            return ''
        return f', {size / 1e6:.2f} MB'


def main(argv=None):
    """Entry point of ``record`` / ``flapping-ros record`` (takes ``--ros-args``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    stop = StopRequest()
    with stop_on_signals(stop):
        return _main(argv, stop)


def _first_line(error):
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


def _main(argv, stop):
    import rclpy

    from . import __version__
    from .bag_format import BagWriter, default_bag_name
    from .cli import report_error

    prog = 'record'
    try:
        args = build_parser(prog).parse_args(own_arguments(prog, argv))
        _check(args)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    try:
        context = init_context(prog, argv)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    node = writer = recorder = None
    try:
        node = rclpy.create_node('flapping_recorder', context=context,
                                 start_parameter_services=False)
        try:
            topics = [node.resolve_topic_name(t) for t in (args.topics or DEFAULT_TOPICS)]
        except Exception as error:  # rclpy's InvalidTopicNameException and kin
            raise FlappingInputError(f'invalid topic name ({_first_line(error)})') from None
        import mcap
        library = f'flapping_ros record {__version__} (mcap-python {mcap.__version__})'
        writer = BagWriter(args.output or default_bag_name(), compression=args.compression,
                           chunk_size=args.chunk_size, library=library)
        recorder = Recorder(node, writer, topics, args.all, args.flush_interval, args.duration)
        stop.attach(recorder)
        node.get_logger().info(
            f'recording to {writer.directory} '
            f'({"all topics" if args.all else ", ".join(recorder.requested)})')
        recorder.run()
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    finally:
        if writer is not None:
            writer.close()
            if recorder is not None:
                print('\n'.join(recorder.report_lines()), flush=True)
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
