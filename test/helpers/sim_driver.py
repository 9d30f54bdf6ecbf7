"""The tests' driver: the package's operator (flapping_ros.ros.operator, also the demo's).

An rclpy node in the test process that follows the rig's time from the header stamps of its
diagnostics (cheap next to the 1 kHz /clock) and sets its parameters.
"""
from flapping_ros.ros.operator import OperatorTimeout, ParameterRefused, RigOperator

Driver = RigOperator
#: What the driver raises when the rig does not get there (re-raised with the processes' tails).
DRIVER_ERRORS = (AssertionError, OperatorTimeout, ParameterRefused)
