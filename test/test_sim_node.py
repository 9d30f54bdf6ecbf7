"""The live rig ``flapping_sim`` in a separate process, watched and driven over real DDS.

Each test starts the node with the ``launch`` fixture on its own ROS_DOMAIN_ID and listens
with a :class:`RigProbe` (rclpy in this process, its own context on the same domain).
Physics is checked against independent computations: the return-map terminal state (St),
scipy ``solve_ivp`` runs, the closed-form heave and Newton's second law on received messages.
"""
import math
import signal
import threading
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from conftest import REPO, venv_bin

from flapping_ros.integrate import reference_run
from flapping_ros.return_map import terminal_state
from flapping_ros.sim_parameters import SIM_PARAMETERS

SIM = venv_bin('flapping-ros')
CONFIG = f'{REPO}/config/sim.yaml'


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class RigProbe:
    """Subscribes to every topic of one rig and calls its services (rclpy, own context)."""

    def __init__(self, domain_id, namespace=''):
        self.ns = namespace.rstrip('/')
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('sim_test_probe', context=self.context)
        self.odom, self.clock, self.diagnostics, self.parameters = [], [], [], []
        self.wrench = {'lift': [], 'drag': [], 'aero': []}
        stream = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sub = self.node.create_subscription
        sub(Odometry, f'{self.ns}/odom', self._on_odom, stream)
        for part, store in self.wrench.items():
            sub(WrenchStamped, f'{self.ns}/wrench/{part}',
                lambda m, store=store: store.append(
                    (time.monotonic(), ns_of(m.header.stamp), m.header.frame_id,
                     m.wrench.force.x, m.wrench.force.z)), stream)
        sub(Clock, '/clock', lambda m: self.clock.append((time.monotonic(), ns_of(m.clock))),
            stream)
        sub(DiagnosticArray, f'{self.ns}/diagnostics', self._on_diagnostics, 10)
        sub(ParameterEvent, f'{self.ns}/rig/parameters', self._on_parameters, latched)
        self.fqn = f'{self.ns}/flapping_sim'
        self.params = AsyncParameterClient(self.node, self.fqn)
        self._reset = self.node.create_client(Trigger, f'{self.fqn}/reset')
        self._pause = self.node.create_client(SetBool, f'{self.fqn}/pause')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on_odom(self, m):
        p, v = m.pose.pose.position, m.twist.twist.linear
        self.odom.append((time.monotonic(), ns_of(m.header.stamp), p.x, p.z, v.x, v.z,
                          m.header.frame_id, m.child_frame_id))

    def _on_diagnostics(self, m):
        status = m.status[0]
        self.diagnostics.append((ns_of(m.header.stamp), status.level, status.message,
                                 {kv.key: kv.value for kv in status.values}))

    def _on_parameters(self, m):
        values = {p.name: parameter_value_to_python(p.value) for p in m.new_parameters}
        self.parameters.append((ns_of(m.stamp), m.node, values))

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self.context.try_shutdown()
        self._thread.join(5)

    # --- waiting --------------------------------------------------------------------------
    def wait_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                pytest.fail(f'timed out after {timeout} s waiting for {what}')
            time.sleep(0.01)

    def wait_sim_time(self, seconds, timeout=30.0):
        """Wait until an odom message stamped at or after ``seconds`` [sim s] arrived."""
        self.wait_until(lambda: self.odom and self.odom[-1][1] >= seconds * 1e9, timeout,
                        f'odom at sim time {seconds} s')

    def wait_ready(self, timeout=20.0):
        self.wait_until(lambda: self.odom and self.parameters, timeout, 'odom and rig/parameters')
        self.wait_until(self.params.services_are_ready, timeout, 'parameter services')

    # --- services -------------------------------------------------------------------------
    def _call(self, future, timeout=10.0):
        self.wait_until(future.done, timeout, 'a service response')
        return future.result()

    def set(self, **values):
        """Set parameters one by one (like ``ros2 param set``); returns the SetParametersResults."""
        params = [Parameter(name, value=value) for name, value in values.items()]
        return self._call(self.params.set_parameters(params)).results

    def get(self, *names):
        response = self._call(self.params.get_parameters(list(names)))
        return [parameter_value_to_python(v) for v in response.values]

    def reset(self):
        assert self._reset.wait_for_service(10)
        return self._call(self._reset.call_async(Trigger.Request()))

    def pause(self, flag):
        assert self._pause.wait_for_service(10)
        return self._call(self._pause.call_async(SetBool.Request(data=flag)))

    # --- data -----------------------------------------------------------------------------
    def odom_array(self):
        """Received odom as arrays: recv, stamp_ns, x, z, vx, vz (copy)."""
        rows = [r[:6] for r in list(self.odom)]
        return np.array(rows, dtype=float).T


@pytest.fixture
def probe(ros_domain):
    made = []

    def _probe(namespace=''):
        made.append(RigProbe(ros_domain, namespace))
        return made[-1]

    yield _probe
    for item in made:
        item.close()


def start_rig(launch, *params, args=(), config=True, namespace=None):
    """Launch ``flapping-ros sim`` with ``-p name:=value`` overrides."""
    cmd = [SIM, 'sim', *args, '--ros-args']
    if config:
        cmd += ['--params-file', CONFIG]
    for item in params:
        cmd += ['-p', item]
    if namespace:
        cmd += ['-r', f'__ns:={namespace}']
    return launch(cmd)
