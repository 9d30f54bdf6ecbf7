"""A message type's complete definition as rosbag2 stores it in a bag's schema (no ROS import).

The ``.msg`` (or ``.idl``) texts come from the caller: :func:`compose_definition` asks
``interface_text(type_name, extension)`` for each type it needs. On a ROS machine
:func:`flapping_ros.ros.message_definitions.message_definition` answers from the ament index;
a test or a tool without ROS can answer from a dict.
"""
import re

from flapping_ros.bag.metadata import SCHEMA_ENCODING
from flapping_ros.bag.type_names import split_type_name
from flapping_ros.util.errors import FlappingInputError

#: rosbag2's separator before each dependency of a ``ros2msg`` schema.
DEFINITION_DELIMITER = '=' * 80 + '\n'
#: Encoding of a schema composed of ``.idl`` texts (a type without ``.msg``).
IDL_ENCODING = 'ros2idl'
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
# Field types of a .msg ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"), as rosbag2 matches them.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_MAX_DEPTH = 50


class _Missing(Exception):
    """``interface_text`` has no text of this type (try ``.idl``, else refuse)."""


def compose_definition(type_name, interface_text):
    """The complete definition of ``type_name`` as rosbag2 stores it: ``(encoding, text)``.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).
    interface_text : callable
        ``interface_text(name, extension) -> str or None``: the text of the ``.msg`` or
        ``.idl`` (``extension``) file of ``name`` (``pkg/Type`` or ``pkg/msg/Type``), None if
        there is none.

    Returns
    -------
    tuple of str
        ``('ros2msg', text)``: the ``.msg`` text, then each dependency not yet included (depth
        first, in sorted order, as rosbag2's LocalMessageDefinitionSource does) after the
        delimiter line and ``MSG: pkg/Type``. ``('ros2idl', text)`` when a type has no
        ``.msg`` text but ``.idl`` texts.

    Raises
    ------
    FlappingInputError
        For a malformed type name, a definition nesting deeper than 50 levels, or a type
        (or a dependency) with neither text.
    """
    cache = {}

    def load(name, extension):
        package = split_type_name(name)[0]
        if (name, extension) not in cache:
            cache[name, extension] = interface_text(name, extension)
        return cache[name, extension], package

    def dependencies(text, package, extension):
        if extension == '.idl':
            return sorted(set(_IDL_INCLUDE.findall(text)))
        found = set()
        for field_type in _MSG_FIELD_TYPE.findall(text):
            if field_type in _PRIMITIVES:
                continue
            found.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return sorted(found)

    def expand(name, extension, tag, seen, depth):
        if depth <= 0:
            raise FlappingInputError(f'definition of {type_name} nests too deeply')
        text, package = load(name, extension)
        if text is None:
            raise _Missing(name)
        result = text
        for dependency in dependencies(text, package, extension):
            if dependency not in seen:
                seen.add(dependency)
                result += '\n' + DEFINITION_DELIMITER + f'{tag}: {dependency}\n'
                result += expand(dependency, extension, tag, seen, depth - 1)
        return result

    try:
        return SCHEMA_ENCODING, expand(type_name, '.msg', 'MSG', set(), _MAX_DEPTH)
    except _Missing:
        pass
    try:
        body = expand(type_name, '.idl', 'IDL', set(), _MAX_DEPTH)
    except _Missing as missing:
        raise FlappingInputError(
            f'no .msg or .idl definition of {missing} found for {type_name}') from None
    return IDL_ENCODING, DEFINITION_DELIMITER + f'IDL: {type_name}\n' + body


__all__ = ['DEFINITION_DELIMITER', 'IDL_ENCODING', 'compose_definition']
