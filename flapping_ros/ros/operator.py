"""What a user does from another terminal: follow the rig's time, ``ros2 param set`` (demo and
tests).

:class:`RigOperator` is an rclpy node in its own context. It follows the rig's simulation time
from the header stamps of the rig's diagnostics on ``/diagnostics`` (the statuses whose
``hardware_id`` is the rig node's full name; a few per second, cheap next to taking the 1 kHz
``/clock``), and sets the rig's parameters through its ``set_parameters`` service as
``ros2 param set`` does.
"""
import time

from flapping_ros.rig.diagnostics import DIAGNOSTICS_TOPIC


class OperatorTimeout(RuntimeError):
    """The rig did not get there in time (the message says what was awaited)."""


class ParameterRefused(RuntimeError):
    """The rig answered a parameter set with a refusal, or did not answer."""


class RigOperator:
    """Follows one rig's time and sets its parameters (see module docstring).

    Parameters
    ----------
    domain : int
        ROS_DOMAIN_ID of the rig.
    rig_node : str
        The rig node's full name (default ``/flapping_sim``).
    name : str
        This node's name.
    """

    def __init__(self, domain, rig_node='/flapping_sim', name='rig_operator'):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        self.rig_node = rig_node
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = -1.0     # [s] the latest stamp of the rig's diagnostics; -1: none yet
        self.client = None
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics,
                                      10)

    def _on_diagnostics(self, message):
        if any(status.hardware_id == self.rig_node for status in message.status):
            stamp = message.header.stamp
            self.sim_time = max(self.sim_time, stamp.sec + stamp.nanosec * 1e-9)

    def _spin_until(self, done, timeout, what):
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise OperatorTimeout(f'{what} (after {timeout:g} s; the rig is at t = '
                                      f'{self.sim_time:.2f} s)')
            self.executor.spin_once(timeout_sec=0.05)

    def wait_sim_time(self, seconds, timeout=90.0):
        """Spin until the rig's simulation time reaches ``seconds`` [s]."""
        self._spin_until(lambda: self.sim_time >= seconds, timeout,
                         f'the rig did not reach t = {seconds:g} s')

    def connect(self, timeout=30.0):
        """Find the rig's parameter service (discovery takes a while: do it before timing)."""
        from rcl_interfaces.srv import SetParameters

        if self.client is None:
            self.client = self.node.create_client(SetParameters,
                                                  f'{self.rig_node}/set_parameters')
        self._spin_until(self.client.service_is_ready, timeout,
                         f'no {self.rig_node}/set_parameters service')

    def set_parameter(self, name, value, timeout=20.0):
        """``ros2 param set <rig> name value``, waiting for the answer; returns the result.

        Raises
        ------
        ParameterRefused
            No answer within ``timeout`` s, or the rig refused (its reason in the message).
        """
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        if self.client is None:
            self.connect()
        future = self.client.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        result = future.result()
        if result is None:
            raise ParameterRefused(f'setting {name} = {value}: no answer within {timeout:g} s')
        if not result.results[0].successful:
            raise ParameterRefused(f'setting {name} = {value} refused: '
                                   f'{result.results[0].reason}')
        return result.results[0]

    def close(self):
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
