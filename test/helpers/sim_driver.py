"""An rclpy node in the test process that follows the sim's time and sets its parameters."""
import time


class Driver:
    """An rclpy node in this process: follows the rig's time, sets the rig's parameters.

    The time comes from the header stamps of the rig's diagnostics (20 Hz here), which costs
    this process nothing next to taking the 1 kHz /clock.
    """

    def __init__(self, domain):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('test_driver', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = -1.0
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)

    def _on_diagnostics(self, message):
        stamp = message.header.stamp
        self.sim_time = max(self.sim_time, stamp.sec + stamp.nanosec * 1e-9)

    def wait_sim_time(self, seconds, timeout=90.0):
        deadline = time.monotonic() + timeout
        while self.sim_time < seconds:
            assert time.monotonic() < deadline, f'sim time stuck at {self.sim_time}'
            self.executor.spin_once(timeout_sec=0.05)

    def connect(self, timeout=30.0):
        """Find the rig's parameter service (discovery takes a while: do it before timing)."""
        from rcl_interfaces.srv import SetParameters

        self.client = self.node.create_client(SetParameters, '/flapping_sim/set_parameters')
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready():
            assert time.monotonic() < deadline, 'no /flapping_sim/set_parameters service'
            self.executor.spin_once(timeout_sec=0.05)

    def set_parameter(self, name, value, timeout=20.0):
        """``ros2 param set /flapping_sim name value``, waiting for the answer."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        future = self.client.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        result = future.result()
        assert result is not None and result.results[0].successful, result

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
