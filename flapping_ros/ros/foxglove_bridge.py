"""``foxglove``: the live rig in Foxglove / Lichtblick over WebSocket (``ros2 run flapping_ros
foxglove``, ``flapping-ros foxglove``).

A thin ROS adapter around :class:`flapping_ros.live_view.server.ViewServer`: it subscribes to
the rig's topics (:data:`flapping_ros.live_view.channels.BRIDGED_TOPICS`, resolved in this
node's namespace: ``--ros-args -r __ns:=/rig2`` bridges ``/rig2/odom`` ...) and passes each
message on as the CDR bytes DDS delivered, with its ``ros2msg`` schema. The rig's parameters
are the app's parameters (read and set through the rig's parameter services; a refusal's
reason comes back as an error status and the value stays); the rig's ``reset`` and ``pause``
services are offered as Foxglove services; a ``strouhal`` channel carries the running St and
the model's St (:mod:`flapping_ros.live_view.strouhal_channel`).

Binds 127.0.0.1:8765 by default: loopback only (``--host 0.0.0.0`` to serve the network).
Streams are taken best effort with a short history, so a slow viewer never slows the rig down.
The 1 kHz streams are taken by a thread of their own (a wait set and rclpy's raw take, many
messages per wake-up, as the recorder does) on a second node, ``foxglove_bridge_streams``,
that no executor spins; the executor serves the rest (parameters, services, low-rate topics).
"""
import argparse
import os
import sys
import threading
import time

from flapping_ros.live_view.channels import (
    BRIDGED_TOPICS,
    resolve,
    ros_channel_schema,
    split_service_definition,
)
from flapping_ros.live_view.parameter_values import KINDS, VALUE_FIELDS
from flapping_ros.live_view.server import DEFAULT_HOST, DEFAULT_PORT, ViewServer, ViewService
from flapping_ros.live_view.strouhal_feed import StrouhalFeed
from flapping_ros.ros.message_definitions import message_definition
from flapping_ros.ros.runtime import describe_exception, init_context, own_arguments
from flapping_ros.util.command_line import OneLineArgumentParser, report_error
from flapping_ros.util.errors import FlappingInputError

NODE_NAME = 'foxglove_bridge'
SIM_NODE = 'flapping_sim'
#: History of the stream subscriptions: 0.2 s at 1 kHz for a stream thread that is not
#: scheduled for a while (a loaded machine); best effort, so the rig is never held back.
STREAM_DEPTH = 200
#: Messages taken from one stream per wake-up before the other streams get their turn.
DRAIN_LIMIT = 1000
#: Longest wait of the stream thread [ns] (how soon it sees a stop).
WAIT_NS = 100_000_000
#: How long a parameter or service call to the rig may take before the app is told [s].
CALL_TIMEOUT = 3.0


def ros_value(kind, value):
    """An rcl_interfaces ParameterValue of ``kind`` holding ``value``."""
    from rcl_interfaces.msg import ParameterValue

    type_id = KINDS.index(kind)
    message = ParameterValue(type=type_id)
    if VALUE_FIELDS[type_id]:
        if kind == 'byte_array':
            value = [bytes([b]) for b in value]
        setattr(message, VALUE_FIELDS[type_id], value)
    return message


def python_value(message):
    """``(kind, value)`` of an rcl_interfaces ParameterValue."""
    from rclpy.parameter import parameter_value_to_python

    kind = KINDS[message.type] if 0 <= message.type < len(KINDS) else 'not_set'
    if kind == 'not_set':
        return kind, None
    value = parameter_value_to_python(message)
    if kind == 'byte_array':
        value = b''.join(value)
    elif kind.endswith('_array'):
        value = list(value)
    return kind, value


def _call(client, request, what):
    """Call a service from a non-executor thread and wait (bounded) for the answer."""
    if not client.wait_for_service(timeout_sec=CALL_TIMEOUT):
        raise RuntimeError(f'{what}: {client.srv_name} does not answer; is the rig running '
                           'in this namespace?')
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: done.set())
    if not done.wait(CALL_TIMEOUT):
        future.cancel()
        raise RuntimeError(f'{what}: no answer from {client.srv_name} within {CALL_TIMEOUT:g} s')
    if future.exception() is not None:
        raise RuntimeError(f'{what}: {describe_exception(future.exception(), where=False)}')
    return future.result()


class RigParameters:
    """The rig's parameters for the app (:class:`~flapping_ros.live_view.server.
    ParameterBackend`), through the rig's own parameter services."""

    def __init__(self, node, sim_name):
        from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters

        self.sim_name = sim_name
        self._list = node.create_client(ListParameters, f'{sim_name}/list_parameters')
        self._get = node.create_client(GetParameters, f'{sim_name}/get_parameters')
        self._set = node.create_client(SetParameters, f'{sim_name}/set_parameters')
        self._names = None

    def names(self):
        from rcl_interfaces.srv import ListParameters
        if self._names is None:
            result = _call(self._list, ListParameters.Request(), 'list parameters')
            self._names = sorted(result.result.names)
        return self._names

    def get(self, names):
        from rcl_interfaces.srv import GetParameters

        from flapping_ros.live_view.parameter_values import to_foxglove
        names = list(names) or self.names()
        result = _call(self._get, GetParameters.Request(names=names), 'get parameters')
        return [to_foxglove(name, *python_value(value))
                for name, value in zip(names, result.values)]

    def set(self, parameters):
        from rcl_interfaces.msg import Parameter
        from rcl_interfaces.srv import SetParameters

        from flapping_ros.live_view.parameter_values import from_foxglove
        refusals, messages = [], []
        for parameter in parameters:
            try:
                kind, value = from_foxglove(parameter)
            except ValueError as error:
                refusals.append(f'set {error} (refused by the bridge, not sent to the rig)')
                continue
            messages.append(Parameter(name=parameter.name, value=ros_value(kind, value)))
        if messages:
            result = _call(self._set, SetParameters.Request(parameters=messages),
                           'set parameters')
            for message, outcome in zip(messages, result.results):
                if not outcome.successful:
                    refusals.append(f'set {message.name} refused by {self.sim_name}: '
                                    f'{outcome.reason}')
        return self.get([p.name for p in parameters]), refusals


def rig_services(node, sim_name):
    """``reset`` (std_srvs/Trigger) and ``pause`` (std_srvs/SetBool) of the rig, for the app."""
    from ament_index_python.packages import get_package_share_directory
    from rclpy.serialization import deserialize_message, serialize_message
    from std_srvs.srv import SetBool, Trigger

    offered = []
    for short, service_type, type_name in (('reset', Trigger, 'std_srvs/srv/Trigger'),
                                           ('pause', SetBool, 'std_srvs/srv/SetBool')):
        path = os.path.join(get_package_share_directory('std_srvs'), 'srv',
                            type_name.rsplit('/', 1)[1] + '.srv')
        with open(path, encoding='utf-8') as stream:
            request_text, response_text = split_service_definition(stream.read())
        client = node.create_client(service_type, f'{sim_name}/{short}')

        def handler(payload, client=client, service_type=service_type, short=short):
            request = deserialize_message(payload, service_type.Request)
            return serialize_message(_call(client, request, short))

        offered.append(ViewService(f'{sim_name}/{short}', type_name, request_text,
                                   response_text, handler))
    return offered


class FoxgloveBridge:
    """The bridge's ROS side: subscriptions feeding a :class:`ViewServer`."""

    def __init__(self, node, host, port, sim_node=SIM_NODE):
        import importlib

        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.node = node
        namespace = node.get_namespace()
        self.sim_name = resolve(namespace, sim_node)
        self.parameters = RigParameters(node, self.sim_name)
        self.server = ViewServer(f'flapping_ros {self.sim_name}', host, port,
                                 parameters=self.parameters,
                                 services=rig_services(node, self.sim_name))
        self.counts = {}
        qos = {
            'stream': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                                 reliability=ReliabilityPolicy.BEST_EFFORT),
            'latched': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL),
            'other': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                reliability=ReliabilityPolicy.RELIABLE),
        }
        self._strouhal = StrouhalFeed(self.server, namespace, self.sim_name,
                                      node.get_logger().info)
        import rclpy
        self._streams_node = rclpy.create_node(f'{node.get_name()}_streams',
                                               context=node.context,
                                               start_parameter_services=False)
        self._streams = []     # (subscription, message class, channel, name)
        self._stop_streams = threading.Event()
        for topic in BRIDGED_TOPICS:
            name = resolve(namespace, topic.name)
            package, _, short = topic.type.split('/')
            try:
                message_class = getattr(importlib.import_module(f'{package}.msg'), short)
                encoding, definition = message_definition(topic.type)
                schema = ros_channel_schema(name, topic.type, definition, encoding)
            except (ImportError, AttributeError, FlappingInputError) as error:
                node.get_logger().info(f'{name} not bridged: {topic.type} is not installed '
                                       f'({error})')
                continue
            channel = self.server.ros_channel(schema)
            if topic.latched:
                self.server.latch(channel)
            self.counts[name] = 0
            if topic.stream:
                subscription = self._streams_node.create_subscription(
                    message_class, name, lambda _: None, qos['stream'], raw=True)
                self._streams.append((subscription, message_class, channel, name))
                continue
            kind = 'latched' if topic.latched else 'other'
            extra = {'/diagnostics': self._on_diagnostics,
                     'rig/parameters': self._on_parameters}.get(topic.name)
            node.create_subscription(message_class, name, self._forward(name, channel, extra),
                                     qos[kind], raw=True)
        self._pump = threading.Thread(target=self._pump_streams, name='foxglove_streams',
                                      daemon=True)
        self._pump.start()

    def _forward(self, name, channel, extra=None):
        counts, log = self.counts, self.server.log

        def callback(data):
            counts[name] += 1
            log(channel, data)
            if extra is not None:
                extra(data)
        return callback

    def _pump_streams(self):
        """The stream thread: wait on every stream, drain each ready one, forward the bytes
        (to the SDK only when a client is subscribed to that channel)."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        if not self._streams:
            return
        context = self._streams_node.context
        wait_set = _rclpy.WaitSet(len(self._streams), 0, 0, 0, 0, 0, context.handle)
        streams = [(s.handle, s.handle.pointer, cls, ch.base, name)
                   for s, cls, ch, name in self._streams]
        counts = self.counts
        try:
            while not self._stop_streams.is_set() and context.ok():
                wait_set.clear_entities()
                for handle, _, _, _, _ in streams:
                    wait_set.add_subscription(handle)
                wait_set.wait(WAIT_NS)
                ready = set(wait_set.get_ready_entities('subscription'))
                for handle, pointer, message_class, base, name in streams:
                    if pointer not in ready:
                        continue
                    take = handle.take_message
                    wanted = base.has_sinks()
                    for _ in range(DRAIN_LIMIT):
                        taken = take(message_class, True)
                        if taken is None:
                            break
                        counts[name] += 1
                        if wanted:
                            base.log(taken[0])
        except Exception as error:  # noqa: BLE001 - at shutdown (context gone) or a bug: one line
            if not self._stop_streams.is_set() and context.ok():
                self.node.get_logger().error(
                    f'the stream thread stopped: {describe_exception(error)}; the streams are '
                    'no longer bridged (parameters and services still are)')

    def _on_parameters(self, data):
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.serialization import deserialize_message

        from flapping_ros.live_view.parameter_values import to_foxglove
        event = deserialize_message(data, ParameterEvent)
        if event.node != self.sim_name:
            return
        values = {p.name: python_value(p.value) for p in event.new_parameters
                  + event.changed_parameters}
        self.server.publish_parameters([to_foxglove(n, *kv) for n, kv in values.items()])
        self._strouhal.on_parameters({n: v for n, (_, v) in values.items()})

    def _on_diagnostics(self, data):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message

        if not self._strouhal.wants_diagnostics():
            return
        array = deserialize_message(data, DiagnosticArray)
        stamp = array.header.stamp.sec * 1_000_000_000 + array.header.stamp.nanosec
        self._strouhal.on_diagnostics(stamp, [(s.hardware_id, {kv.key: kv.value for kv in s.values})
                                              for s in array.status])

    def close(self):
        self._stop_streams.set()
        self._pump.join(timeout=2.0)
        self._strouhal.close()
        self.server.stop()
        self._streams_node.destroy_node()


def build_parser(prog='foxglove'):
    parser = OneLineArgumentParser(
        prog=prog, description=__doc__.strip().splitlines()[0].rstrip(' ('),
        epilog='ROS arguments go after --ros-args (e.g. -r __ns:=/rig2 for a namespaced rig).')
    parser.add_argument('--host', default=DEFAULT_HOST,
                        help=f'address to listen on (default {DEFAULT_HOST}: this machine only)')
    parser.add_argument('--port', type=int, default=DEFAULT_PORT,
                        help=f'TCP port (default {DEFAULT_PORT}; 0: any free port)')
    parser.add_argument('--sim-node', default=SIM_NODE,
                        help=f"the rig node's name in this namespace (default {SIM_NODE})")
    parser.add_argument('--duration', type=float, default=0.0, help=argparse.SUPPRESS)
    return parser


def main(argv=None):
    """Entry point of ``ros2 run flapping_ros foxglove`` and ``flapping-ros foxglove``."""
    from flapping_ros.ros.runtime import stop_on_signals
    stop = threading.Event()
    with stop_on_signals(stop.set):
        return _main(argv, stop)


def _main(argv, stop):
    if argv is None:
        prog, argv = os.path.basename(sys.argv[0]) or 'foxglove', sys.argv[1:]
    else:
        prog, argv = 'flapping-ros foxglove', list(argv)
    try:
        args = build_parser(prog).parse_args(own_arguments(prog, argv))
        if not 0 <= args.port <= 65535:
            raise FlappingInputError(f'--port must be in 0..65535, got {args.port}')
        context = init_context(prog, argv)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = bridge = None
    try:
        node = rclpy.create_node(NODE_NAME, context=context)
        try:
            bridge = FoxgloveBridge(node, args.host, args.port, args.sim_node)
        except FlappingInputError as error:
            report_error(prog, error)
            return 2
        node.get_logger().info(
            f'serving {bridge.sim_name} on {bridge.server.url} (Foxglove / Lichtblick: open '
            f'connection, Foxglove WebSocket, {bridge.server.url}); topics: '
            + ', '.join(bridge.counts))
        if args.host not in ('127.0.0.1', 'localhost', '::1'):
            node.get_logger().warning(
                f'listening on {args.host}: anyone who can reach this address can read the rig '
                'and set its parameters (the protocol has no authentication)')
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        started = time.monotonic()
        failures, next_report = 0, 0.0
        while not stop.is_set() and context.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception as error:  # noqa: BLE001 - one bad message: the bridge runs on
                if not context.ok():
                    break
                failures += 1
                if time.monotonic() >= next_report:   # (repeating: one line per 5 s)
                    next_report = time.monotonic() + 5.0
                    node.get_logger().error(
                        f'a message or request failed and was dropped: '
                        f'{describe_exception(error)} ({failures} so far); the bridge runs on')
            if args.duration and time.monotonic() - started >= args.duration:
                break
        node.get_logger().info('stopped; messages taken: ' + ', '.join(
            f'{name} {count}' for name, count in bridge.counts.items()))
        return 0
    finally:
        if bridge is not None:
            bridge.close()
        if node is not None:
            node.destroy_node()
        context.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
