"""ROS interface type names (``nav_msgs/msg/Odometry``): the one parser of the package (no ROS).

rosbag2 and the ROS graph name a message type ``pkg/msg/Type``; ``.msg`` files and the
``MSG:`` lines of a ``ros2msg`` schema name it ``pkg/Type``, and a field of a ``.msg`` may name
a type of its own package as ``Type`` alone.
"""
import re

from flapping_ros.util.errors import FlappingInputError

_PART = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')


def split_type_name(type_name, package=None):
    """``(package, interface kind, type)`` of a ROS interface type name.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``, ``pkg/Type`` (kind ``msg``) or, when ``package`` is given, ``Type``
        alone (a field type of a ``.msg`` of that package).
    package : str, optional
        The package a bare ``Type`` belongs to.

    Returns
    -------
    tuple of str
        ``(package, kind, type)``, e.g. ``('nav_msgs', 'msg', 'Odometry')``.

    Raises
    ------
    FlappingInputError
        If the name is not of one of those forms (one line saying so).
    """
    parts = type_name.split('/') if isinstance(type_name, str) else None
    if parts is not None and len(parts) == 1 and package is not None:
        parts = [package, 'msg', parts[0]]
    elif parts is not None and len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if parts is None or len(parts) != 3 or not all(_PART.match(part) for part in parts):
        raise FlappingInputError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    return tuple(parts)


def full_type_name(type_name, package=None):
    """``pkg/kind/Type`` of ``type_name`` (any form :func:`split_type_name` takes)."""
    return '/'.join(split_type_name(type_name, package))


__all__ = ['full_type_name', 'split_type_name']
