"""Message definitions and type hashes from the ament index (the ``.msg``/``.idl``/``.json`` files).

The bag layer composes a schema from texts it is given
(:func:`flapping_ros.bag.message_definitions.compose_definition`); this module finds those texts
where the message packages install them: ``<share>/<pkg>/<kind>/<Type>.msg`` (``.idl``, and the
generated ``.json`` holding the RIHS01 type hash).
"""
import json
import os

from flapping_ros.bag.message_definitions import compose_definition
from flapping_ros.bag.type_names import split_type_name
from flapping_ros.util.errors import FlappingInputError


def share_directory(package):
    """The share directory of ``package`` on the ament index; one-line error if absent."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return get_package_share_directory(package)
    except PackageNotFoundError:
        raise FlappingInputError(
            f'package {package!r} is not in the ament index; set AMENT_PREFIX_PATH to the '
            'prefix that has it (for this venv: AMENT_PREFIX_PATH=$VIRTUAL_ENV)') from None


def interface_text(type_name, extension, share=share_directory):
    """The text of the ``extension`` (``'.msg'``, ``'.idl'``) file of ``type_name``, or None.

    ``share(package) -> path`` locates a package's share directory (the ament index here).
    """
    package, kind, short = split_type_name(type_name)
    path = os.path.join(share(package), kind, short + extension)
    try:
        with open(path, encoding='utf-8') as stream:
            return stream.read()
    except OSError:
        return None


def message_definition(type_name, share=share_directory):
    """``(encoding, text)`` of ``type_name`` as rosbag2 stores it, from the installed files.

    Kept: rosbags' text is not the verbatim .msg; 0.44 vs 0.14 ms (bench_message_definition.py).

    See :func:`flapping_ros.bag.message_definitions.compose_definition`; ``share(package) ->
    path`` locates a package's share directory.
    """
    return compose_definition(
        type_name, lambda name, extension: interface_text(name, extension, share))


def type_description_hash(type_name, share=share_directory):
    """The RIHS01 type hash of ``type_name`` from its generated ``.json`` (``''`` if unknown)."""
    try:
        package, kind, short = split_type_name(type_name)
        path = os.path.join(share(package), kind, short + '.json')
        with open(path, encoding='utf-8') as stream:
            hashes = json.load(stream)['type_hashes']
    except (OSError, KeyError, ValueError, FlappingInputError):
        return ''
    for entry in hashes:
        if entry.get('type_name') == type_name:
            return entry.get('hash_string', '')
    return ''


__all__ = ['interface_text', 'message_definition', 'share_directory', 'type_description_hash']
