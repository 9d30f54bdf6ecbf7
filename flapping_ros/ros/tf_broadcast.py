"""The rig's ``odom -> plate`` transform on ``/tf`` (tf2_msgs/TFMessage), where tf2_msgs exists.

tf2_msgs is part of every ROS 2 install (``ros-jazzy-tf2-msgs``) but not on PyPI, so the
project's venv does not have it. :func:`load_tf_message` decides: with tf2_msgs the rig
broadcasts the transform; without it, TF is off and the rig says so in one log line (the same
pose is on ``odom`` and in the plate marker either way).
"""
import importlib

from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

TF_TOPIC = '/tf'
#: tf2_ros's QoS for /tf (its DynamicBroadcasterQoS): reliable, volatile, depth 100.
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: Why TF is off on the PyPI-only path, and how to turn it on (the one log line).
TF_OFF_REASON = ('TF on /tf is off: tf2_msgs is not importable (it is not on PyPI); the pose '
                 'is on odom and in the markers. To broadcast odom -> plate, run the rig from a '
                 'ROS 2 Jazzy install (source /opt/ros/jazzy/setup.bash; package '
                 'ros-jazzy-tf2-msgs)')


def load_tf_message(import_module=importlib.import_module):
    """The TFMessage class, or None and the reason TF is off.

    Parameters
    ----------
    import_module : callable
        ``importlib.import_module`` (a test passes another importer).

    Returns
    -------
    tuple
        ``(TFMessage, None)`` where ``tf2_msgs.msg`` imports, else ``(None, TF_OFF_REASON)``.
    """
    try:
        return import_module('tf2_msgs.msg').TFMessage, None
    except ImportError:
        return None, TF_OFF_REASON


def transform_stamped(pose, parent, child, message=None):
    """The transform ``parent -> child`` of a :class:`flapping_ros.rig.markers.PlatePose`.

    Parameters
    ----------
    pose : PlatePose
        The plate's pose in ``parent`` [m] and its simulation stamp [ns].
    parent, child : str
        Frame ids (after ``frame_prefix``), e.g. ``rig2/odom`` and ``rig2/plate``.
    message : TransformStamped, optional
        A message to fill in place (default: a new one).

    Returns
    -------
    geometry_msgs.msg.TransformStamped
        Stamp = the pose's, translation = its position, rotation = its orientation.
    """
    message = TransformStamped() if message is None else message
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(int(pose.stamp_ns),
                                                                    1_000_000_000)
    message.header.frame_id, message.child_frame_id = parent, child
    translation, rotation = message.transform.translation, message.transform.rotation
    translation.x, translation.y, translation.z = pose.position
    rotation.x, rotation.y, rotation.z, rotation.w = pose.orientation
    return message


class TfBroadcaster:
    """Publishes one transform per call on ``/tf`` (``message_type`` is tf2_msgs' TFMessage)."""

    def __init__(self, node, message_type, parent, child):
        self._publisher = node.create_publisher(message_type, TF_TOPIC, TF_QOS)
        self._message_type = message_type
        self._parent, self._child = parent, child

    def send(self, pose):
        """Broadcast ``parent -> child`` at the pose's stamp."""
        transform = transform_stamped(pose, self._parent, self._child)
        self._publisher.publish(self._message_type(transforms=[transform]))
