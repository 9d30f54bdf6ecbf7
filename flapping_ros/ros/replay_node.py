"""Republish a bag with its original timing and QoS (``ros2 run flapping_ros replay BAG``).

Every selected topic gets a publisher with the QoS its recorded publishers offered, and each
message is published, as the very bytes recorded, at its original reception time relative to
the first one (divided by ``--rate``). The rig's ``/clock`` is in the bag and is replayed like
any topic, so ``use_sim_time`` subscribers follow the rig's own time; ``--clock HZ`` publishes
the bag's time instead (as ``ros2 bag play --clock`` does) for bags without it.
Works on bags whose recorder was killed (everything before the torn tail is replayed) and on
damaged bags: each damaged range is named in one line and skipped; a bag with nothing readable
is refused (exit 2).

``--foxglove`` serves the bag to Foxglove / Lichtblick over WebSocket instead (``--host``,
``--port``, default 127.0.0.1:8765), with the app's playback controls, and no DDS at all
(:mod:`flapping_ros.live_view.bag_playback`).
"""
import sys
import time

from flapping_ros.ros.runtime import StopRequest, init_context, own_arguments, stop_on_signals
from flapping_ros.util.errors import FlappingInputError, require_finite

CLOCK_TOPIC = '/clock'


def build_parser(prog='replay'):
    from flapping_ros.util.command_line import OneLineArgumentParser
    parser = OneLineArgumentParser(
        prog=prog, description=__doc__.strip().splitlines()[0],
        epilog='ROS arguments go after --ros-args (e.g. -r /odom:=/replayed/odom).')
    parser.add_argument('bag', help='bag directory (or .mcap file)')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='playback speed factor (default 1: original timing)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (default: all)')
    parser.add_argument('--clock', type=float, metavar='HZ',
                        help='publish the bag time on /clock at HZ instead of the recorded '
                        '/clock')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S',
                        help='wait S seconds after creating the publishers (discovery)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='before starting, wait until every replayed topic has N '
                        'subscribers')
    parser.add_argument('--foxglove', action='store_true',
                        help='serve the bag to Foxglove / Lichtblick (WebSocket, with playback '
                        'controls) instead of publishing it over DDS')
    parser.add_argument('--host', default='127.0.0.1',
                        help='with --foxglove: address to listen on (default 127.0.0.1)')
    parser.add_argument('--port', type=int, default=8765,
                        help='with --foxglove: TCP port (default 8765; 0: any free port)')
    return parser


def _serve_foxglove(prog, args, bag, topics, stop):
    """``--foxglove``: the bag over WebSocket until a signal (no ROS context)."""
    from flapping_ros.live_view.bag_playback import BagPlayback
    from flapping_ros.util.command_line import report_error

    if args.clock is not None or args.wait_for_subscribers:
        report_error(prog, '--clock and --wait-for-subscribers are for DDS replay, not with '
                     '--foxglove (the bag\'s /clock is served like any topic)')
        return 2
    try:
        if not 0 <= args.port <= 65535:
            raise FlappingInputError(f'--port must be in 0..65535, got {args.port}')
        playback = BagPlayback(bag, topics, args.host, args.port, args.rate, args.loop)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    stop.attach(playback)
    try:
        count = sum(bag.topics[t].message_count for t in topics)
        print(f'{prog}: serving {bag.mcap_path} on {playback.server.url} ({count} messages on '
              f'{len(topics)} topics; Foxglove / Lichtblick: open connection, Foxglove '
              'WebSocket); Ctrl-C to stop', flush=True)
        total = playback.run()
        print(f'{prog}: sent {total} messages (stopped)', flush=True)
        for name, sent in playback.counts.items():
            print(f'  {name}: {sent}', flush=True)
    finally:
        playback.close()
    return 0


def _check(args, bag):
    import math
    require_finite('--rate', args.rate, above=0.0)
    if args.clock is not None and not (math.isfinite(args.clock) and 0 < args.clock <= 1e4):
        raise FlappingInputError(f'--clock must be in (0, 10000] Hz, got {args.clock:g}')
    if args.delay < 0 or args.wait_for_subscribers < 0:
        raise FlappingInputError('--delay and --wait-for-subscribers must be >= 0')
    names = list(bag.topics)
    if args.topics:
        unknown = [t for t in args.topics if t not in bag.topics]
        if unknown:
            raise FlappingInputError(
                f'topic(s) {", ".join(unknown)} not in {bag.path}; it has: {", ".join(names)}')
        names = list(args.topics)
    if args.clock is not None and CLOCK_TOPIC in names:
        names.remove(CLOCK_TOPIC)
    if not any(bag.topics[n].message_count for n in names):
        raise FlappingInputError(f'{bag.path}: no messages to replay on {", ".join(names)}')
    return names


class Replayer:
    """Publishes a bag's messages on schedule: wall = start + (log time - first) / rate."""

    def __init__(self, node, bag, topics, rate=1.0, loop=False, clock_hz=None):
        from flapping_ros.ros.qos import message_class, replay_qos

        self.node, self.bag, self.topics = node, bag, topics
        self.rate, self.loop, self.clock_hz = rate, loop, clock_hz
        self.stop_requested = False
        self.publishers = {}
        self.counts = {name: 0 for name in topics}
        for name in topics:
            info = bag.topics[name]
            self.publishers[name] = node.create_publisher(
                message_class(info.type), name, replay_qos(info.qos_profiles))
        self.clock_publisher = None
        if clock_hz:
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rosgraph_msgs.msg import Clock
            self.clock_publisher = node.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def sleep_until(self, wall):
        while not self.stop_requested:
            remaining = wall - time.monotonic()
            if remaining <= 0:
                return True
            time.sleep(min(remaining, 0.05))
        return False

    def wait_for_subscribers(self, count):
        """Block until every publisher has ``count`` matched subscriptions (or a signal)."""
        while not self.stop_requested:
            if all(p.get_subscription_count() >= count for p in self.publishers.values()):
                return True
            time.sleep(0.02)
        return False

    def _publish_clock(self, bag_time):
        from rosgraph_msgs.msg import Clock
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(int(bag_time), 1_000_000_000)
        self.clock_publisher.publish(message)

    def play_once(self):
        """One pass over the bag; returns False if stopped by a signal."""
        start_wall = None
        first = None
        clock_period = 1.0 / self.clock_hz if self.clock_hz else None
        next_clock = None
        for message in self.bag.messages(self.topics):
            if first is None:
                first = message.log_time
                start_wall = time.monotonic()
                next_clock = start_wall
            due = start_wall + (message.log_time - first) / 1e9 / self.rate
            while clock_period is not None and next_clock <= due:
                if not self.sleep_until(next_clock):
                    return False
                bag_time = first + (next_clock - start_wall) * self.rate * 1e9
                self._publish_clock(bag_time)
                next_clock += clock_period
            if not self.sleep_until(due):
                return False
            self.publishers[message.topic].publish(message.data)
            self.counts[message.topic] += 1
        return not self.stop_requested

    def run(self):
        passes = 1
        while self.play_once() and self.loop:
            passes += 1
            self.node.get_logger().info(f'loop: pass {passes}')
        self.finish()

    def finish(self, timeout=2.0):
        """Give reliable subscribers up to ``timeout`` s to acknowledge the last messages."""
        from rclpy.duration import Duration
        deadline = time.monotonic() + timeout
        for publisher in self.publishers.values():
            remaining = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))


def main(argv=None):
    """Entry point of ``replay`` / ``flapping-ros replay`` (takes ``--ros-args``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    stop = StopRequest()
    with stop_on_signals(stop):
        return _main(argv, stop)


def _main(argv, stop):
    import rclpy

    from flapping_ros.bag.reader import BagReader
    from flapping_ros.util.command_line import report_error

    prog = 'replay'
    try:
        args = build_parser(prog).parse_args(own_arguments(prog, argv))
        bag = BagReader(args.bag)
        for warning in bag.warnings:     # damaged ranges, truncation: one line each
            print(f'{prog}: warning: {warning}', file=sys.stderr, flush=True)
        topics = _check(args, bag)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    if args.foxglove:
        return _serve_foxglove(prog, args, bag, topics, stop)
    try:
        context = init_context(prog, argv)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    node = None
    try:
        node = rclpy.create_node('flapping_replay', context=context,
                                 start_parameter_services=False)
        replayer = Replayer(node, bag, topics, args.rate, args.loop, args.clock)
        stop.attach(replayer)
        count = sum(bag.topics[t].message_count for t in topics)
        node.get_logger().info(
            f'replaying {bag.mcap_path}: {count} messages on {len(topics)} topics at rate '
            f'{args.rate:g}{" in a loop" if args.loop else ""}')
        if args.wait_for_subscribers:
            replayer.wait_for_subscribers(args.wait_for_subscribers)
        if args.delay:
            replayer.sleep_until(time.monotonic() + args.delay)
        started = time.monotonic()
        replayer.run()
        elapsed = time.monotonic() - started
        total = sum(replayer.counts.values())
        print(f'replay: published {total} messages in {elapsed:.2f} s'
              + ('' if not replayer.stop_requested else ' (stopped)'), flush=True)
        for name, published in replayer.counts.items():
            print(f'  {name}: {published}', flush=True)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
