"""Frame names of the live rig's messages (REP-105), and the ``frame_prefix`` rule (no ROS).

The rig publishes in two frames, ``odom`` (the fixed frame: x forward, z up) and ``plate``
(the plate's body frame). With a prefix, as robot_state_publisher's ``frame_prefix``, the
prefix is prepended literally: ``rig2/`` gives ``rig2/odom`` and ``rig2/plate``. Its default
follows the node's namespace, so two rigs in ``/rig1`` and ``/rig2`` never share a frame.
"""
from flapping_ros.util.errors import FlappingInputError

ODOM_FRAME = 'odom'
PLATE_FRAME = 'plate'


def default_frame_prefix(namespace):
    """The prefix for a node namespace: ``/`` -> ``''``, ``/rig2`` -> ``'rig2/'``,
    ``/a/b`` -> ``'a/b/'``."""
    stripped = (namespace or '/').strip('/')
    return f'{stripped}/' if stripped else ''


def check_frame_prefix(value):
    """Return ``value`` if it is a valid prefix, else raise FlappingInputError (one line).

    Valid: empty, or ends in ``/``, without a leading ``/`` (tf2 refuses frame ids that start
    with one), without ``//``, whitespace or control characters.
    """
    if not isinstance(value, str):
        raise FlappingInputError(f'frame_prefix must be a string, got {value!r}')
    if value == '':
        return value
    if value.startswith('/'):
        raise FlappingInputError(f'frame_prefix {value!r} must not start with "/" (tf2 frame '
                                 'ids have no leading slash), e.g. "rig2/"')
    if not value.endswith('/'):
        raise FlappingInputError(f'frame_prefix {value!r} must end with "/" (it is prepended '
                                 f'as is: "{value}odom"), e.g. "{value}/"')
    if '//' in value or any(c.isspace() or not c.isprintable() for c in value):
        raise FlappingInputError(f'frame_prefix {value!r} must not contain "//", whitespace '
                                 'or control characters')
    return value


def frame_id(prefix, frame):
    """The prefixed frame id, e.g. ``frame_id('rig2/', ODOM_FRAME) == 'rig2/odom'``."""
    return f'{prefix}{frame}'
