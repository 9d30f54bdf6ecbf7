"""The live Foxglove bridge: real ``sim`` and ``foxglove`` processes, a WebSocket client.

One rig and one bridge (port 0: a free port, read from the bridge's log line) on a unique ROS
domain for the module; the test process is also a DDS participant (rclpy: an /odom subscriber
and the rig's parameter services), which is the independent view the bridge is checked
against. The client (test/helpers/foxglove_client.py) speaks the protocol from its spec,
offering the ``foxglove.sdk.v1`` subprotocol.
"""
import os
import random
import re
import socket
import struct
import threading
import time

import psutil
import pytest
from helpers.foxglove_client import FoxgloveClient
from helpers.processes import (
    ManagedProcess,
    next_domain_id,
    venv_bin,
    wait_until,
    with_process_tails,
)
from websockets.exceptions import ConnectionClosed

from flapping_ros.bag.cdr import compile_decoder

pytestmark = [pytest.mark.ros, pytest.mark.live]

RIG_TOPICS = {'/odom': 'nav_msgs/msg/Odometry', '/wrench/lift': 'geometry_msgs/msg/WrenchStamped',
              '/wrench/drag': 'geometry_msgs/msg/WrenchStamped',
              '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
              '/rig/parameters': 'rcl_interfaces/msg/ParameterEvent',
              '/clock': 'rosgraph_msgs/msg/Clock'}


class DdsView:
    """This process on the rig's domain: /odom by stamp, and the rig's parameter services."""

    def __init__(self, domain):
        import rclpy
        from nav_msgs.msg import Odometry
        from rcl_interfaces.srv import GetParameters, SetParameters
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('test_foxglove_view', context=self.context)
        self.odom = {}
        self._lock = threading.Lock()
        self.node.create_subscription(Odometry, '/odom', self._on_odom, 100)
        self.get = self.node.create_client(GetParameters, '/flapping_sim/get_parameters')
        self.set = self.node.create_client(SetParameters, '/flapping_sim/set_parameters')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutdown while spinning
                if not self.context.ok():
                    return
                raise

    def _on_odom(self, message):
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        values = (message.pose.pose.position.x, message.pose.pose.position.z,
                  message.twist.twist.linear.x, message.twist.twist.linear.z,
                  message.header.frame_id, message.child_frame_id)
        with self._lock:
            self.odom[stamp] = values
            if len(self.odom) > 20000:
                for key in sorted(self.odom)[:10000]:
                    del self.odom[key]

    def odom_at(self, stamp):
        with self._lock:
            return self.odom.get(stamp)

    def latest_stamp(self):
        with self._lock:
            return max(self.odom) if self.odom else None

    def _call(self, client, request, timeout=10.0):
        assert client.wait_for_service(timeout_sec=timeout), f'no {client.srv_name}'
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        assert done.wait(timeout), f'no answer from {client.srv_name}'
        return future.result()

    def parameter(self, name):
        from rcl_interfaces.srv import GetParameters
        return self._call(self.get, GetParameters.Request(names=[name])).values[0]

    def set_parameter(self, name, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        return self._call(self.set, SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])).results[0]

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        self._thread.join(timeout=5)


@pytest.fixture(scope='module')
def live():
    domain = next_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
               RCUTILS_LOGGING_BUFFERED_STREAM='0')
    started = []
    view = DdsView(domain)
    try:
        sim = ManagedProcess([venv_bin('sim'), '--ros-args', '-p', 'publish_rate_hz:=200.0',
                              '-p', 'diagnostics_rate_hz:=10.0'], env)
        started.append(sim)
        bridge = ManagedProcess([venv_bin('flapping-ros'), 'foxglove', '--port', '0'], env)
        started.append(bridge)
        url = bridge.wait_for(r'serving /flapping_sim on (ws://127\.0\.0\.1:\d+)',
                              timeout=60).group(1)
        sim.wait_for('rig ready', timeout=60)
        yield {'url': url, 'bridge': bridge, 'sim': sim, 'view': view}
    except AssertionError as error:
        raise with_process_tails(error, started) from None
    finally:
        view.close()
        for process in started:
            process.kill()


def _connect(live):
    client = FoxgloveClient(live['url'])
    client.wait_for_channels(RIG_TOPICS, timeout=20)
    return client


def _decoder(client, topic):
    channel = client.channels[topic]
    assert (channel['encoding'], channel['schemaEncoding']) == ('cdr', 'ros2msg')
    return compile_decoder(channel['schemaName'], channel['schema'])


def test_server_info_channels_and_services_are_advertised_on_loopback(live):
    client = _connect(live)
    try:
        info = client.server_info
        assert info is not None and info['op'] == 'serverInfo'
        assert {'parameters', 'services'} <= set(info['capabilities'])
        for topic, type_name in RIG_TOPICS.items():
            assert client.channels[topic]['schemaName'] == type_name
        assert client.channels['/strouhal']['encoding'] == 'json'
        client.wait_for(lambda _: {'/flapping_sim/reset', '/flapping_sim/pause'}
                        <= set(client.services), 10, 'the reset and pause services')
        assert client.services['/flapping_sim/pause']['type'] == 'std_srvs/srv/SetBool'
    finally:
        client.close()
    port = int(live['url'].rsplit(':', 1)[1])
    listening = [c.laddr for c in psutil.Process(live['bridge'].pid).net_connections('tcp')
                 if c.status == psutil.CONN_LISTEN]
    assert listening and all(addr.ip == '127.0.0.1' for addr in listening), listening
    assert port in {addr.port for addr in listening}


def test_odom_over_websocket_decodes_to_what_dds_delivers(live):
    client = _connect(live)
    view = live['view']
    try:
        decode = _decoder(client, '/odom')
        wait_until(lambda: view.latest_stamp() is not None, 30, 'odom over DDS in this process')
        client.subscribe(['/odom', '/rig/parameters'])
        matched, seen = 0, 0
        deadline = time.monotonic() + 30
        while matched < 20:
            assert time.monotonic() < deadline, f'{matched} of {seen} odom matched DDS'
            item = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x01
                                   and i[2][0] == '/odom', 20, '/odom data')
            fields = decode(item[2][2])
            seen += 1
            stamp = fields['header.stamp.sec'] * 1_000_000_000 + fields['header.stamp.nanosec']
            # the DDS copy may arrive a little later: wait until DDS has reached this stamp
            wait_until(lambda: (view.latest_stamp() or -1) >= stamp, 10,
                       f'stamp {stamp} over DDS in this process')
            dds = view.odom_at(stamp)
            if dds is None:
                continue
            assert (fields['pose.pose.position.x'], fields['pose.pose.position.z'],
                    fields['twist.twist.linear.x'], fields['twist.twist.linear.z'],
                    fields['header.frame_id'], fields['child_frame_id']) == dds
            matched += 1
        assert seen - matched <= seen // 2, f'only {matched} of {seen} found over DDS'
    finally:
        client.close()


def _parameter_values(client, request_id):
    return client.wait_for(lambda i: i[0] == 'json' and i[1].get('op') == 'parameterValues'
                           and i[1].get('id') == request_id, 20, f'parameterValues {request_id}')


def test_parameter_set_is_applied_and_a_refusal_comes_back_with_the_rigs_reason(live):
    view = live['view']
    client = _connect(live)
    try:
        client.send_json({'op': 'getParameters', 'parameterNames': [], 'id': 'all'})
        names = {p['name'] for p in _parameter_values(client, 'all')[1]['parameters']}
        assert {'re_f', 'amplitude', 'mass', 'real_time_factor'} <= names
        client.send_json({'op': 'setParameters', 'id': 'ok',
                          'parameters': [{'name': 'mass', 'value': 2.5, 'type': 'float64'}]})
        answer = _parameter_values(client, 'ok')[1]['parameters']
        assert answer == [{'name': 'mass', 'type': 'float64', 'value': 2.5}]
        assert view.parameter('mass').double_value == 2.5        # over DDS, from the rig
        # The rig's own reason for a bad value, asked over DDS (independent of the bridge).
        rig_reason = view.set_parameter('mass', -1.0).reason
        assert rig_reason
        client.send_json({'op': 'setParameters', 'id': 'bad',
                          'parameters': [{'name': 'mass', 'value': -1.0, 'type': 'float64'}]})
        status = client.wait_for(lambda i: i[0] == 'json' and i[1].get('op') == 'status',
                                 20, 'a status for the refused set')[1]
        assert status['level'] == 2 and rig_reason in status['message'], status
        assert 'mass' in status['message']
        answer = _parameter_values(client, 'bad')[1]['parameters']
        assert answer == [{'name': 'mass', 'type': 'float64', 'value': 2.5}]
        assert view.parameter('mass').double_value == 2.5
    finally:
        view.set_parameter('mass', 1.0)
        client.close()


def test_pause_service_is_relayed_to_the_rig(live):
    from rclpy.serialization import deserialize_message, serialize_message
    from std_srvs.srv import SetBool

    client = _connect(live)
    try:
        client.wait_for(lambda _: '/flapping_sim/pause' in client.services, 10, 'pause')
        for call_id, pause in ((1, True), (2, False)):
            client.call_service('/flapping_sim/pause',
                                serialize_message(SetBool.Request(data=pause)), call_id)
            item = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x03
                                   and i[2][1] == call_id, 20, f'service response {call_id}')
            response = deserialize_message(item[2][3], SetBool.Response)
            assert response.success
            assert re.match(r'(paused|resumed) at t = ', response.message), response.message
            assert response.message.startswith('paused' if pause else 'resumed')
        live['sim'].wait_for(r'resumed at t = ', timeout=10)
    finally:
        client.close()


def test_bridge_survives_disconnects_and_garbage_and_serves_a_new_client(live):
    rng = random.Random(9)
    # A client that subscribes to everything and drops the TCP connection mid-stream.
    for _ in range(3):
        client = _connect(live)
        client.subscribe(sorted(RIG_TOPICS))
        client.wait_for(lambda i: i[0] == 'binary', 20, 'data')
        client.ws.socket.shutdown(socket.SHUT_RDWR)
        client.ws.socket.close()
    # A client that sends garbage: binary junk, bad JSON, unknown ops, bad ids, wrong types.
    client = _connect(live)
    junk = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200))) for _ in range(40)]
    junk += [struct.pack('<BIII', 0x02, 999, 1, 3) + b'cdr', b'\x03\x00', b'\x02' + b'\xff' * 12]
    texts = ['{', 'null', '[]', '"op"', '{"op": 5}', '{"op": "nope"}',
             '{"op": "subscribe", "subscriptions": [{"id": "x", "channelId": -1}]}',
             '{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 987654}]}',
             '{"op": "unsubscribe", "subscriptionIds": [42]}',
             '{"op": "setParameters", "parameters": [{"name": "re_f", "value": {"a": 1}}]}',
             '{"op": "setParameters", "parameters": [{"name": "no_such", "value": 1.0}]}',
             '{"op": "getParameters", "parameterNames": ["no_such"]}',
             '\udcff'.encode('utf-8', 'surrogatepass').decode('latin-1')]
    started = time.monotonic()
    for frame in junk:
        client.ws.send(frame)
    for text in texts:
        client.ws.send(text)
    # The server answers bad input with error statuses: wait until it has read the garbage
    # (or closed the connection), so the checks below come after it was processed.
    statuses, closed = 0, False
    deadline = time.monotonic() + 15
    while statuses < 20 and time.monotonic() < deadline:
        try:
            item = client.next(1.0)
        except TimeoutError:
            continue
        except ConnectionClosed:
            closed = True
            break
        if item[0] == 'json' and item[1].get('op') == 'status' and item[1]['level'] == 2:
            statuses += 1
    assert statuses >= 20 or closed, f'{statuses} error statuses and still open'
    client.close()
    assert time.monotonic() - started < 30
    assert live['bridge'].proc.poll() is None, live['bridge'].output[-2000:]
    # A new client is served as before.
    client = _connect(live)
    try:
        client.subscribe(['/odom'])
        decode = _decoder(client, '/odom')
        item = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x01, 20, 'odom')
        assert decode(item[2][2])['child_frame_id'] == 'plate'
    finally:
        client.close()
    assert live['sim'].proc.poll() is None
    assert 'Traceback' not in live['bridge'].output


def test_bad_port_and_a_port_in_use_are_one_line_and_exit_2(ros_env):
    import subprocess

    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        for args, expected in ((['--port', '70000'], '--port must be in 0..65535'),
                               (['--port', str(taken.getsockname()[1])], 'cannot serve Foxglove')):
            result = subprocess.run([venv_bin('flapping-ros'), 'foxglove', *args], env=ros_env,
                                    capture_output=True, text=True, timeout=60)
            assert result.returncode == 2, result.stderr
            lines = result.stderr.strip().splitlines()
            assert len(lines) == 1 and expected in lines[0], result.stderr
            assert 'Traceback' not in result.stderr


def test_a_namespaced_rig_is_bridged_under_its_namespace(launch):
    launch([venv_bin('sim'), '--ros-args', '-r', '__ns:=/rig2', '-p', 'publish_rate_hz:=100.0'])
    bridge = launch([venv_bin('foxglove'), '--port', '0', '--ros-args', '-r', '__ns:=/rig2'])
    url = bridge.wait_for(r'serving /rig2/flapping_sim on (ws://127\.0\.0\.1:\d+)',
                          timeout=60).group(1)
    client = FoxgloveClient(url)
    try:
        client.wait_for_channels(['/rig2/odom', '/rig2/wrench/lift', '/rig2/rig/parameters',
                                  '/rig2/strouhal', '/diagnostics', '/clock'], timeout=20)
        assert not any(topic.startswith('/odom') for topic in client.channels)
        client.wait_for(lambda _: '/rig2/flapping_sim/pause' in client.services, 10, 'pause')
        decode = _decoder(client, '/rig2/odom')
        client.subscribe(['/rig2/odom'])
        item = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x01, 30, '/rig2/odom')
        fields = decode(item[2][2])
        assert (fields['header.frame_id'], fields['child_frame_id']) == ('rig2/odom',
                                                                         'rig2/plate')
        client.send_json({'op': 'getParameters', 'parameterNames': ['re_f'], 'id': 'ns'})
        values = _parameter_values(client, 'ns')[1]['parameters']
        from flapping_ros.rig.settings import SIM_PARAMETERS
        assert values == [{'name': 're_f', 'type': 'float64',
                           'value': SIM_PARAMETERS['re_f'].default}]
    finally:
        client.close()
