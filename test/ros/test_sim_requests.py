"""The live rig survives every parameter request, and one request is one change.

Raw rcl_interfaces requests (as any process on the domain can send them: unknown type ids, a
type that is not the parameter's, a huge array, empty and undeclared names, NOT_SET) come from
a client node in the test process to the node in its own process. Each must be refused with a
one-line reason naming the parameter, while the rig runs on and keeps publishing.
"""
import math
import time

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from test_sim_stalls import SIM, StampProbe

from flapping_ros.model.integrate import STEP_RULE

pytestmark = [pytest.mark.ros, pytest.mark.live]

T = ParameterType


def value(type_id, **fields):
    return ParameterValue(type=type_id, **fields)


def double(x):
    return value(T.PARAMETER_DOUBLE, double_value=x)


class RequestClient(StampProbe):
    """StampProbe plus raw parameter service clients and the rig's rig/parameters events."""

    def __init__(self, domain_id):
        super().__init__(domain_id)
        self.events = []
        latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(ParameterEvent, '/rig/parameters', self._on_event, latched)
        self.clients = {srv: self.node.create_client(srv, f'/flapping_sim/{name}')
                        for srv, name in ((SetParameters, 'set_parameters'),
                                          (SetParametersAtomically, 'set_parameters_atomically'),
                                          (GetParameters, 'get_parameters'),
                                          (ListParameters, 'list_parameters'),
                                          (DescribeParameters, 'describe_parameters'))}

    def _on_event(self, message):
        self.events.append((message.stamp.sec * 10**9 + message.stamp.nanosec,
                            {p.name: parameter_value_to_python(p.value)
                             for p in message.new_parameters}))

    def call(self, srv, timeout=20.0, **fields):
        client = self.clients[srv]
        self.wait_until(client.service_is_ready, 20, f'{srv.__name__} service')
        future = client.call_async(srv.Request(**fields))
        self.wait_until(future.done, timeout, f'{srv.__name__} response')
        return future.result()

    def get(self, *names):
        response = self.call(GetParameters, names=list(names))
        return [parameter_value_to_python(v) for v in response.values]


@pytest.fixture
def client(ros_domain):
    made = RequestClient(ros_domain)
    yield made
    made.close()


def start_rig(launch):
    return launch([SIM, 'sim', '--ros-args', '-p', 'publish_rate_hz:=200.0',
                   '-p', 'real_time_factor:=5.0'])


MALFORMED = [   # (parameter message, a word the reason must contain)
    (ParameterMsg(name='re_f', value=value(10, double_value=5.0)), 're_f'),
    (ParameterMsg(name='re_f', value=value(255)), 're_f'),
    (ParameterMsg(name='re_f', value=value(T.PARAMETER_NOT_SET)), 're_f'),
    (ParameterMsg(name='re_f', value=value(T.PARAMETER_STRING, string_value='fast')), 're_f'),
    (ParameterMsg(name='re_f', value=value(T.PARAMETER_DOUBLE_ARRAY,
                                           double_array_value=[1.0] * 100_000)), 're_f'),
    (ParameterMsg(name='mass', value=value(T.PARAMETER_BOOL, bool_value=True)), 'mass'),
    (ParameterMsg(name='publish_clock', value=double(1.0)), 'publish_clock'),
    (ParameterMsg(name='re_f', value=double(math.nan)), 're_f'),
    (ParameterMsg(name='dt', value=double(0.002)), 'dt'),
    (ParameterMsg(name='force_noise_std', value=double(-0.1)), 'force_noise_std'),
    (ParameterMsg(name='noise_seed', value=double(1.5)), 'whole number'),
    (ParameterMsg(name='', value=double(1.0)), 'empty name'),
    (ParameterMsg(name='no_such_parameter', value=double(1.0)), 'no_such_parameter'),
]


def test_malformed_requests_are_refused_by_name_while_the_rig_runs_on(launch, client):
    rig = start_rig(launch)
    client.wait_until(lambda: len(client.stamps) > 10 and client.events, 30, 'odom')
    # One by one (type 10 alone ended the node on main), then all in one request.
    for message, word in MALFORMED:
        result, = client.call(SetParameters, parameters=[message]).results
        assert not result.successful and word in result.reason, (message.name, result.reason)
        assert '\n' not in result.reason and len(result.reason) <= 300
    results = client.call(SetParameters, parameters=[m for m, _ in MALFORMED]).results
    assert [r.successful for r in results] == [False] * len(MALFORMED)
    assert [w in r.reason for r, (_, w) in zip(results, MALFORMED)] == [True] * len(MALFORMED)
    # Atomically: one bad parameter refuses the whole request, naming it.
    result = client.call(SetParametersAtomically, parameters=[
        ParameterMsg(name='re_f', value=double(300.0)),
        ParameterMsg(name='mass', value=value(10))]).result
    assert not result.successful and 'mass' in result.reason
    # A request too long to apply while the rig waits is refused as a whole.
    results = client.call(SetParameters, parameters=[
        ParameterMsg(name='re_f', value=double(300.0))] * 5000).results
    assert len(results) == 5000 and not any(r.successful for r in results)
    assert 'at most 100' in results[0].reason
    # Nothing changed, nothing was declared or undeclared, and the rig still publishes.
    assert client.get('re_f', 'mass', 'dt', 'publish_clock') == [1e4, 1.0, 1e-3, True]
    names = client.call(ListParameters).result.names
    assert '' not in names and 'no_such_parameter' not in names and 're_f' in names
    assert client.get('') == [] and client.get('no_such_parameter') == []
    assert len(client.events) == 1
    count = len(client.stamps)
    client.wait_until(lambda: len(client.stamps) > count + 50, 10, 'odom after the requests')
    assert rig.proc.poll() is None
    assert 'Traceback' not in rig.output and 'ValueError' not in rig.output


def test_one_set_parameters_call_is_one_rig_parameters_event(launch, client):
    rig = start_rig(launch)
    client.wait_until(lambda: len(client.stamps) > 10 and client.events, 30, 'odom')
    # Two parameters, one of them an integer (as `ros2 param set` sends whole numbers).
    results = client.call(SetParameters, parameters=[
        ParameterMsg(name='re_f', value=double(300.0)),
        ParameterMsg(name='mass', value=value(T.PARAMETER_INTEGER, integer_value=2))]).results
    assert [r.successful for r in results] == [True, True], results
    client.wait_until(lambda: len(client.events) >= 2, 10, 'the rig/parameters event')
    time.sleep(0.3)   # (a second event, the bug, would come within a tick or two)
    assert len(client.events) == 2
    stamp, values = client.events[1]
    assert (values['re_f'], values['mass']) == (300.0, 2.0)
    rig.wait_for(r'set re_f=300\.0, mass=2\.0 at t = ')
    # One good and one refused parameter: the good one is one event, the bad one refused.
    results = client.call(SetParameters, parameters=[
        ParameterMsg(name='initial_speed', value=double(0.2)),
        ParameterMsg(name='re_f', value=value(10))]).results
    assert [r.successful for r in results] == [True, False]
    # Atomically, three at once: one event.
    result = client.call(SetParametersAtomically, parameters=[
        ParameterMsg(name='re_f', value=double(500.0)),
        ParameterMsg(name='mass', value=double(3.0)),
        ParameterMsg(name='c_l_i', value=double(0.5))]).result
    assert result.successful, result.reason
    client.wait_until(lambda: len(client.events) >= 4, 10, 'rig/parameters events')
    time.sleep(0.3)
    assert len(client.events) == 4
    assert client.events[2][1]['initial_speed'] == 0.2 and client.events[2][1]['re_f'] == 300.0
    last = client.events[3][1]
    assert (last['re_f'], last['mass'], last['c_l_i'], last['initial_speed']) == (
        500.0, 3.0, 0.5, 0.2)
    assert client.events[1][0] <= client.events[2][0] <= client.events[3][0]
    # The dt descriptor states the rule the step obeys (integrate.check_step's).
    descriptor, = client.call(DescribeParameters, names=['dt']).descriptors
    assert descriptor.additional_constraints == STEP_RULE and STEP_RULE in descriptor.description
    assert descriptor.read_only
    assert rig.proc.poll() is None
