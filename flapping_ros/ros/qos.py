"""QoS and message types between rclpy and the bag's plain-dict form (used by record and replay).

The dict form is rosbag2's ``offered_qos_profiles`` entry (metadata version 9): ``history``,
``depth``, ``reliability``, ``durability``, ``deadline``, ``lifespan``, ``liveliness``,
``liveliness_lease_duration`` ({sec, nsec}), ``avoid_ros_namespace_conventions``.
The choices of the QoS to subscribe and to republish with follow rosbag2's rules.
"""
import importlib

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from flapping_ros.bag.type_names import split_type_name
from flapping_ros.util.errors import FlappingInputError

#: Reader history depth: at least the rig's own stream history (sim_node.STREAM_DEPTH: twice
#: its one-second catch-up burst at the highest publish rate), so that a catch-up burst that
#: reaches a recorder which is itself behind is not overwritten in the reader's history.
RECORD_DEPTH = 4000
#: Republishing depth when the bag does not know the publisher's (DDS does not advertise it).
REPLAY_DEPTH = 1000


def _duration_dict(duration):
    nanoseconds = int(duration.nanoseconds)
    return {'sec': nanoseconds // 1_000_000_000, 'nsec': nanoseconds % 1_000_000_000}


def _duration(value):
    return Duration(seconds=int(value.get('sec', 0)), nanoseconds=int(value.get('nsec', 0)))


def qos_to_dict(profile):
    """rosbag2's dict of an rclpy QoSProfile (e.g. one a publisher offers)."""
    return {
        'history': HistoryPolicy(profile.history).short_key,
        'depth': int(profile.depth),
        'reliability': ReliabilityPolicy(profile.reliability).short_key,
        'durability': DurabilityPolicy(profile.durability).short_key,
        'deadline': _duration_dict(profile.deadline),
        'lifespan': _duration_dict(profile.lifespan),
        'liveliness': LivelinessPolicy(profile.liveliness).short_key,
        'liveliness_lease_duration': _duration_dict(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def _policy(enum, value, default):
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return enum(value)
        except ValueError:
            return default
    try:
        return enum.get_from_short_key(str(value))
    except (KeyError, ValueError):
        return default


def subscription_qos(offered):
    """What to subscribe with to get every publisher's messages (rosbag2's adaptation).

    Reliable only if every publisher is reliable, transient-local only if every one is; a deep
    keep-last history so that no message is dropped while the recorder is busy.
    """
    reliable = bool(offered) and all(p.get('reliability') == 'reliable' for p in offered)
    latched = bool(offered) and all(p.get('durability') == 'transient_local' for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def replay_qos(recorded):
    """The QoS to republish a topic with: the recorded publishers' own profile.

    DDS does not advertise a publisher's history, so an unknown history becomes keep-last
    with depth 1 for transient-local topics (late subscribers get the latest, as from a latched
    publisher) and REPLAY_DEPTH otherwise. Mixed offers fall back to reliable/volatile.
    """
    if not recorded:
        return QoSProfile(depth=REPLAY_DEPTH)
    first = recorded[0]
    keys = ('reliability', 'durability', 'liveliness')
    if any(any(p.get(k) != first.get(k) for k in keys) for p in recorded[1:]):
        return QoSProfile(depth=REPLAY_DEPTH)
    durability = _policy(DurabilityPolicy, first.get('durability'), DurabilityPolicy.VOLATILE)
    history = _policy(HistoryPolicy, first.get('history'), HistoryPolicy.UNKNOWN)
    depth = int(first.get('depth') or 0)
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL) or (
            history == HistoryPolicy.KEEP_LAST and depth <= 0):
        history = HistoryPolicy.KEEP_LAST
        depth = 1 if durability == DurabilityPolicy.TRANSIENT_LOCAL else REPLAY_DEPTH
    profile = QoSProfile(
        history=history, depth=max(depth, 1),
        reliability=_policy(ReliabilityPolicy, first.get('reliability'),
                            ReliabilityPolicy.RELIABLE),
        durability=durability,
        liveliness=_policy(LivelinessPolicy, first.get('liveliness'),
                           LivelinessPolicy.SYSTEM_DEFAULT))
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        value = first.get(name)
        if isinstance(value, dict):
            setattr(profile, name, _duration(value))
    return profile


def message_class(type_name):
    """The Python class of a ROS message type name such as ``nav_msgs/msg/Odometry``."""
    parts = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise FlappingInputError(
            f'message type {type_name} is not installed here; install its package '
            f'({parts[0]}) to use this topic') from None
