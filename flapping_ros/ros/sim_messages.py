"""The sim node's messages, built from the rig's state: Odometry, WrenchStamped, Clock,
DiagnosticArray and the rig/parameters ParameterEvent.

Odometry: frame ``<prefix>odom``, child ``<prefix>plate`` (REP-105), x forward, z = the paper's
heave y, SI; diagonal covariances from ``pose_covariance`` / ``twist_covariance``. Wrenches:
frame ``<prefix>plate``, N for the whole span. Every stamp is the simulation time.
"""
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from flapping_ros.rig.frames import ODOM_FRAME, PLATE_FRAME, frame_id

#: The wrench topics, in the order of :func:`flapping_ros.rig.sensor_noise.measured_forces`.
WRENCH_PARTS = ('lift', 'drag', 'aero')


def set_stamp(stamp, nanoseconds):
    """Write a time [ns] into a builtin_interfaces/Time."""
    stamp.sec, stamp.nanosec = divmod(int(nanoseconds), 1_000_000_000)


def diagonal_covariance(variance):
    """A row-major 6x6 covariance with ``variance`` on the diagonal, 0 elsewhere."""
    return [variance if row == column else 0.0 for row in range(6) for column in range(6)]


class StateMessages:
    """The odom, wrench and clock messages of one rig, built once and refilled per state.

    All share one stamp object, so a state is stamped once. ``frame_prefix`` as in
    :mod:`flapping_ros.rig.frames`.
    """

    def __init__(self, frame_prefix):
        self.stamp = Time()
        odom_frame = frame_id(frame_prefix, ODOM_FRAME)
        plate_frame = frame_id(frame_prefix, PLATE_FRAME)
        self.odom = Odometry()
        self.odom.header.frame_id, self.odom.child_frame_id = odom_frame, plate_frame
        self.odom.header.stamp = self.stamp
        self.odom.pose.pose.orientation.w = 1.0   # the plate stays horizontal (theta = 0)
        self._covariances = None   # (pose, twist) variances on the diagonals now
        self.wrenches = []
        for _ in WRENCH_PARTS:
            message = WrenchStamped()
            message.header.frame_id = plate_frame
            message.header.stamp = self.stamp
            self.wrenches.append(message)
        self.clock = Clock()
        self.clock.clock = self.stamp

    def fill(self, sample, settings, forces):
        """Refill every message for one state.

        Parameters
        ----------
        sample : PlateSample
            The state (SI fields ``position_m``, ``velocity_m_s``; ``stamp_ns``).
        settings : SimSettings
            The settings in force (the covariances, live).
        forces : sequence
            (x, z) [N] of lift, drag and aero as published (with the sensor's noise and bias).
        """
        set_stamp(self.stamp, sample.stamp_ns)
        odom = self.odom
        covariances = (settings.pose_covariance, settings.twist_covariance)
        if covariances != self._covariances:   # (live parameters: rebuilt only on a change)
            self._covariances = covariances
            odom.pose.covariance = diagonal_covariance(covariances[0])
            odom.twist.covariance = diagonal_covariance(covariances[1])
        position, twist = odom.pose.pose.position, odom.twist.twist.linear
        position.x, position.z = sample.position_m
        twist.x, twist.z = sample.velocity_m_s
        for message, force in zip(self.wrenches, forces):
            message.wrench.force.x, message.wrench.force.z = force


def diagnostic_array(status, stamp_ns):
    """A DiagnosticArray holding one :class:`flapping_ros.rig.diagnostics.RigStatus`."""
    message = DiagnosticStatus(name=status.name, hardware_id=status.hardware_id,
                               level=bytes([status.level]), message=status.message)
    message.values = [KeyValue(key=key, value=text) for key, text in status.values]
    array = DiagnosticArray(status=[message])
    set_stamp(array.header.stamp, stamp_ns)
    return array


def parameter_event(node_name, settings, stamp_ns):
    """The rig/parameters event: every value of ``settings`` as ``new_parameters``."""
    event = ParameterEvent()
    set_stamp(event.stamp, stamp_ns)
    event.node = node_name
    event.new_parameters = [Parameter(name, value=value).to_parameter_msg()
                            for name, value in settings.as_dict().items()]
    return event
