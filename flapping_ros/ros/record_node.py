"""Record the rig's topics into a rosbag2-compatible MCAP bag (``ros2 run flapping_ros record``).

By default it records, relative to its namespace, what the rig publishes: ``odom``,
``wrench/lift``, ``wrench/drag``, ``wrench/aero``, ``rig/parameters`` (every parameter set in
force, so the bag alone knows M, A, Re_f, the rig's size and the nine constants at every
instant), and the absolute ``/diagnostics`` (every rig's: a status belongs to the rig whose
node full name is its ``hardware_id``) and ``/clock``. Any topics can be given instead, or
``-a`` for all.

Each topic is subscribed as soon as a publisher appears, with the QoS its publishers offer
(rosbag2's rule), taking serialized messages straight from the middleware; the publishers'
QoS go into the bag. Chunks are compressed (zstd by default) and flushed to disk at least every
``--flush-interval`` seconds, so a recorder killed with SIGKILL loses at most that much.
SIGINT or SIGTERM closes the bag properly; at the end a per-topic report is printed, with the
messages lost on the way: the gaps in each publisher's sequence numbers (every publisher, known
by its GID, is one channel of the bag), and each rig's own count of skipped stamps from its
diagnostics. A write error (disk full) closes the bag at its last complete chunk with
metadata.yaml for what is on disk, prints the report and one line naming the error: exit 1.
"""
import errno
import os
import sys
import time

from flapping_ros.rig.diagnostics import MISSING_STAMPS_KEY, rig_of_status, status_name
from flapping_ros.ros.rcl_take import SEQUENCE_UNSUPPORTED, TakeUnavailable
from flapping_ros.ros.runtime import StopRequest, init_context, own_arguments, stop_on_signals
from flapping_ros.util.errors import FlappingInputError, first_line

DEFAULT_TOPICS = ('odom', 'wrench/lift', 'wrench/drag', 'wrench/aero', '/diagnostics',
                  'rig/parameters', '/clock')
WAIT_TIMEOUT_NS = 50_000_000
#: Most messages taken from one topic before looking at the others again.
DRAIN_LIMIT = 1000
#: Longest the recorder goes on taking what has arrived once asked to stop [s].
FINAL_DRAIN_SECONDS = 5.0
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
#: The rig's diagnostics key counting the publish-grid stamps it skipped (sim_node).
RIG_MISSING_KEY = MISSING_STAMPS_KEY


def build_parser(prog='record'):
    from flapping_ros.util.command_line import OneLineArgumentParser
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
    if args.output is not None:
        if not args.output.strip():
            raise FlappingInputError('-o/--output is empty; give the bag directory to create')
        parent = os.path.dirname(os.path.abspath(args.output))
        if not os.path.isdir(parent):
            raise FlappingInputError(
                f'-o {args.output}: the directory {parent} does not exist; create it first '
                '(the recorder does not create parents)')


class _Publisher:
    """One publisher of a recorded topic, known by its GID: its channel and its sequence."""

    __slots__ = ('gid', 'channel', 'count', 'lost', 'first_sequence', 'last_sequence',
                 'disordered', 'unsequenced')

    def __init__(self, gid, channel):
        self.gid, self.channel = gid, channel
        self.count = self.lost = self.disordered = self.unsequenced = 0
        self.first_sequence = self.last_sequence = None

    def received(self, sequence):
        """Count one message with publication sequence number ``sequence``."""
        self.count += 1
        if sequence == SEQUENCE_UNSUPPORTED or sequence == 0:
            self.unsequenced += 1
            return
        last = self.last_sequence
        if last is None:
            self.first_sequence = sequence   # joined late: earlier ones are not losses
        elif sequence > last + 1:
            self.lost += sequence - last - 1
        elif sequence <= last:
            self.disordered += 1
        self.last_sequence = sequence


class _Topic:
    """A recorded topic: its subscription, its publishers and what it received."""

    __slots__ = ('name', 'type', 'subscription', 'pointer', 'msg_type', 'count', 'publishers',
                 'graph_publishers', 'first_time', 'last_time', 'diagnostics')

    def __init__(self, name, type_name, subscription, publishers):
        self.name, self.type, self.subscription = name, type_name, subscription
        self.pointer = subscription.handle.pointer
        self.msg_type = subscription.msg_type
        self.publishers = {}                 # GID bytes (None: not known) -> _Publisher
        self.graph_publishers = publishers   # most publishers seen in the graph at once
        self.count = 0
        self.first_time = self.last_time = None
        self.diagnostics = type_name == DIAGNOSTICS_TYPE

    def lost_text(self):
        """The exact loss summed over the publishers, or 'n/a' when it cannot be exact."""
        publishers = list(self.publishers.values())
        if any(p.unsequenced or p.disordered for p in publishers):
            return 'n/a'
        if None in self.publishers and self.graph_publishers > 1:
            return 'n/a'      # no GIDs (fallback take) and several publishers
        return str(sum(p.lost for p in publishers))


class Recorder:
    """Discovers topics, subscribes to them and writes every message to a BagWriter.

    It does not use an executor: one wait set over its subscriptions, and each ready
    subscription is drained with rcl's take of serialized messages (through ctypes, see
    rcl_take: it gives the publisher's GID, which rclpy's take does not), which keeps up with
    the rig's 1 kHz on every topic on this 2-core machine. Each (topic, publisher GID) is one
    channel of the bag; losses are gaps in each publisher's publication sequence numbers.
    """

    def __init__(self, node, writer, topics, record_all=False, flush_interval=0.5,
                 duration=None, taker=None):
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
        self.write_error = None
        self.rigs = {}                  # rig (hardware_id: node full name) -> {key: value}
        self._wait_set = None
        self._wait_size = -1
        self._definitions = {}
        self._taker = taker
        self._diagnostics_class = None

    # -- discovery --
    def discover(self):
        """Subscribe to every wanted topic that has a publisher; returns True if all found."""
        from flapping_ros.bag.metadata import TopicInfo
        from flapping_ros.ros.message_definitions import message_definition, type_description_hash
        from flapping_ros.ros.qos import message_class, qos_to_dict, subscription_qos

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
    def _new_publisher(self, topic, gid):
        """A publisher seen for the first time (also one that appeared after subscribing)."""
        from flapping_ros.ros.rcl_take import gid_hex

        if gid is None:
            channel = self.writer.add_publisher(topic.name, None)
        else:
            channel = self.writer.add_publisher(topic.name, gid_hex(gid))
        publisher = topic.publishers[gid] = _Publisher(gid, channel)
        topic.graph_publishers = max(topic.graph_publishers, len(topic.publishers))
        return publisher

    def _drain(self, topic):
        if self._taker is None:
            return self._drain_rclpy(topic)
        take = self._taker
        pointer = topic.pointer
        publishers = topic.publishers
        write = self.writer.write_to
        for _ in range(DRAIN_LIMIT):  # then the other topics get their turn
            try:
                taken = take(pointer)
            except TakeUnavailable as error:
                self._give_up_ctypes(error)
                return
            if taken is None:
                return
            data, source, received, sequence, gid = taken
            publisher = publishers.get(gid)
            if publisher is None:
                publisher = self._new_publisher(topic, gid)
            write(publisher.channel, data, received, source, sequence)
            publisher.received(sequence)
            self._received(topic, data, received)

    def _drain_rclpy(self, topic):
        """rclpy's take: no publisher GID (one channel per topic)."""
        take = topic.subscription.handle.take_message
        msg_type = topic.msg_type
        publisher = topic.publishers.get(None)
        if publisher is None:
            publisher = self._new_publisher(topic, None)
        write = self.writer.write_to
        for _ in range(DRAIN_LIMIT):
            taken = take(msg_type, True)
            if taken is None:
                return
            data, info = taken
            received = info['received_timestamp']
            sequence = info.get('publication_sequence_number')
            sequence = SEQUENCE_UNSUPPORTED if sequence is None else sequence
            write(publisher.channel, data, received, info['source_timestamp'], sequence)
            publisher.received(sequence)
            self._received(topic, data, received)

    def _give_up_ctypes(self, error):
        self.node.get_logger().error(
            f'taking messages with their publisher GID failed ({error}); going on with '
            'rclpy\'s take: one channel per topic, and no loss count for topics with several '
            'publishers; one message was taken and dropped')
        self._taker = None

    def _received(self, topic, data, received):
        topic.count += 1
        if topic.first_time is None:
            topic.first_time = received
            if self.first_message is None:
                self.first_message = time.monotonic()
        topic.last_time = received
        if topic.diagnostics:
            self._read_diagnostics(data)

    def _read_diagnostics(self, data):
        """Keep each rig's latest skipped-stamp counters (diagnostics come at a low rate)."""
        from rclpy.serialization import deserialize_message

        if self._diagnostics_class is None:
            from diagnostic_msgs.msg import DiagnosticArray
            self._diagnostics_class = DiagnosticArray
        try:
            message = deserialize_message(data, self._diagnostics_class)
        except Exception:  # noqa: BLE001 - a malformed message is recorded, just not read
            return
        for status in message.status:
            rig = rig_of_status(status.name, status.hardware_id)
            values = {kv.key: kv.value for kv in status.values}
            if rig is not None and RIG_MISSING_KEY in values:
                self.rigs[rig] = values

    def poll(self, timeout_ns=WAIT_TIMEOUT_NS):
        """Wait up to ``timeout_ns`` for messages and write those that have arrived (at most
        DRAIN_LIMIT per topic); returns True if any topic had messages.

        Kept over an executor: 0.39-0.43x the CPU of an executor subscriber (bench_record.py).
        """
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        topics = list(self.topics.values())
        if not topics:
            time.sleep(timeout_ns / 1e9)
            return False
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
            if topic.pointer in ready:
                self._drain(topic)
        return bool(ready)

    def run(self):
        """Record until a signal, ``duration`` after the first message, or a write error.

        A write error (disk full, I/O error) stops the recording: ``write_error`` holds it.
        """
        from flapping_ros.bag.writer import BagWriteError

        try:
            self._run()
        except BagWriteError as error:
            self.write_error = error

    def _run(self):
        next_discovery = next_flush = time.monotonic()
        discovery_period = 0.1
        while not self.stop_requested:
            now = time.monotonic()
            if now >= next_discovery:
                if self.discover():
                    discovery_period = 1.0
                for topic in self.topics.values():
                    topic.graph_publishers = max(topic.graph_publishers,
                                                 topic.subscription.get_publisher_count())
                next_discovery = now + discovery_period
            if now >= next_flush:
                self.writer.flush()
                next_flush = now + self.flush_interval
            if (self.duration is not None and self.first_message is not None
                    and now - self.first_message >= self.duration):
                break
            self.poll()
        # What has already arrived, all of it (a drain takes at most DRAIN_LIMIT per topic).
        deadline = time.monotonic() + FINAL_DRAIN_SECONDS
        while self.topics and self.poll(0) and time.monotonic() < deadline:
            pass

    # -- report --
    def report_lines(self):
        """The per-topic report: messages in the bag, rate, messages lost per publisher."""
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
            info = writer.topics.get(topic.name)
            stored = info.message_count if info is not None else 0
            lines.append(f'  {topic.name:<{width}}  {topic.type:<{type_width}}  '
                         f'{stored:>9}  {rate:>9}  {topic.lost_text():>5}')
            if len(topic.publishers) > 1:
                for publisher in topic.publishers.values():
                    gid = publisher.channel.publisher_gid or 'unknown'
                    lost = 'n/a' if publisher.unsequenced or publisher.disordered \
                        else publisher.lost
                    lines.append(f'    publisher {gid}: {publisher.channel.written} messages, '
                                 f'lost {lost}')
        missing = [n for n in self.requested if n not in self.topics] if not self.record_all \
            else []
        if missing:
            lines.append('  never published (not recorded): ' + ', '.join(missing))
        received = sum(t.count for t in self.topics.values())
        if received > writer.message_count:
            lines.append(f'  received but not in the bag (write error): '
                         f'{received - writer.message_count} messages')
        for name, values in sorted(self.rigs.items()):
            line = (f'  {status_name(name)}: missing stamps (counted by the rig): '
                    f'{values[RIG_MISSING_KEY]}')
            gap_from, gap_to = values.get('last_gap_from'), values.get('last_gap_to')
            if gap_from not in (None, 'none') and gap_to not in (None, 'none'):
                line += f' (last gap after t = {gap_from} s, up to t = {gap_to} s)'
            lines.append(line)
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


def _main(argv, stop):
    import rclpy

    from flapping_ros import __version__
    from flapping_ros.bag.writer import BagWriter, default_bag_name
    from flapping_ros.util.command_line import report_error

    prog = 'record'
    try:
        args = build_parser(prog).parse_args(own_arguments(prog, argv))
        _check(args)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    from flapping_ros.ros.heap_limits import serve_large_blocks_by_mmap
    serve_large_blocks_by_mmap()    # chunk-sized buffers must not fragment the heap
    try:
        context = init_context(prog, argv)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    node = writer = recorder = taker = None
    status = 0
    try:
        node = rclpy.create_node('flapping_recorder', context=context,
                                 start_parameter_services=False)
        try:
            topics = [node.resolve_topic_name(t) for t in (args.topics or DEFAULT_TOPICS)]
        except Exception as error:  # rclpy's InvalidTopicNameException and kin
            raise FlappingInputError(f'invalid topic name ({first_line(error)})') from None
        import mcap
        library = f'flapping_ros record {__version__} (mcap-python {mcap.__version__})'
        writer = BagWriter(default_bag_name() if args.output is None else args.output,
                           compression=args.compression, chunk_size=args.chunk_size,
                           library=library)
        taker = _make_taker(node)
        recorder = Recorder(node, writer, topics, args.all, args.flush_interval, args.duration,
                            taker=taker)
        stop.attach(recorder)
        node.get_logger().info(
            f'recording to {writer.directory} '
            f'({"all topics" if args.all else ", ".join(recorder.requested)})')
        recorder.run()
    except FlappingInputError as error:
        report_error(prog, error)
        status = 2
    finally:
        if writer is not None:
            status = _close(prog, writer, recorder) or status
        if node is not None:
            node.destroy_node()
        if taker is not None:
            taker.close()
        context.try_shutdown()
    return status


def _make_taker(node):
    """rcl's take with the publisher GID (rcl_take), or None (then rclpy's take) with a WARN."""
    from flapping_ros.ros.rcl_take import SerializedTaker

    try:
        return SerializedTaker()
    except (TakeUnavailable, OSError, AttributeError) as error:
        node.get_logger().warning(
            f'cannot take messages with their publisher GID ({error}); recording one channel '
            'per topic, with no loss count for topics with several publishers')
        return None


def _close(prog, writer, recorder):
    """Close the bag, print the report; after a write error one line naming it, status 1."""
    from flapping_ros.bag.writer import BagWriteError
    from flapping_ros.util.command_line import report_error

    failure = recorder.write_error if recorder is not None else None
    try:
        writer.close()
    except BagWriteError as error:
        failure = failure or error
        metadata_error = error
    else:
        metadata_error = None
    if failure is None and writer.error is not None:
        failure = BagWriteError(writer.path, writer.error)
    if recorder is not None:
        print('\n'.join(recorder.report_lines()), flush=True)
    if failure is None:
        return 0
    kept = ('the bag was closed at its last complete chunk' if writer.summary_written else
            'the bag ends at its last complete chunk, without a summary')
    if metadata_error is not None:
        kept += f'; metadata.yaml could not be written ({metadata_error})'
    code = getattr(failure.error, 'errno', None)
    code_text = f' [{errno.errorcode.get(code, code)}]' if code else ''
    report_error(prog, f'writing stopped: {failure}{code_text}; {kept} '
                 f'({writer.message_count} messages on disk)')
    return 1


if __name__ == '__main__':
    sys.exit(main())
