"""A rosbag2 bag's metadata: ``metadata.yaml``, topics and their QoS profiles (no ROS import).

rosbag2 (Jazzy, metadata version 9) describes a bag in ``metadata.yaml``
(``rosbag2_bagfile_information``) and repeats it in the MCAP metadata record ``rosbag2``; each
topic lists the publishers' QoS (``offered_qos_profiles``), which the MCAP channel metadata
also carries as a YAML text.
"""
import dataclasses
import os
from pathlib import Path

import yaml

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
STORAGE_IDENTIFIER = 'mcap'
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
METADATA_FILE = 'metadata.yaml'
#: RMW_DURATION_INFINITE as rosbag2 writes it ({sec, nsec}).
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
#: The keys of one QoS profile, in rosbag2's order.
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


class _PlainDumper(yaml.SafeDumper):
    """A YAML dumper that writes repeated values out instead of as anchors and aliases."""

    def ignore_aliases(self, data):
        return True


def dump_yaml(data, stream=None):
    """YAML as rosbag2 writes it: keys in the given order, block style, no aliases."""
    return yaml.dump(data, stream, Dumper=_PlainDumper, sort_keys=False,
                     default_flow_style=False)


def ordered_qos(profile):
    """A QoS dict with its keys in rosbag2's order (:data:`QOS_KEYS`)."""
    return {key: profile[key] for key in QOS_KEYS if key in profile}


def qos_profiles_to_yaml(profiles):
    """rosbag2's (version 9) text of a list of QoS dicts, for the channel metadata."""
    return dump_yaml([ordered_qos(profile) for profile in profiles])


def qos_profiles_from_yaml(text):
    """Parse ``offered_qos_profiles`` (rosbag2 text, any version) into a list of dicts."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text) if isinstance(text, str) else text
    except yaml.YAMLError:
        return []
    if not isinstance(data, list):
        return []
    return [dict(item) for item in data if isinstance(item, dict)]



@dataclasses.dataclass
class TopicInfo:
    """One topic of a bag: its type, definition, the publishers' QoS and its message count."""

    name: str
    type: str
    qos_profiles: list
    type_hash: str = ''
    definition_encoding: str = SCHEMA_ENCODING
    definition: str = ''
    message_count: int = 0
    serialization_format: str = MESSAGE_ENCODING

    def metadata_entry(self):
        """This topic's ``topics_with_message_count`` entry of metadata.yaml (version 9)."""
        return {'topic_metadata': {
            'name': self.name, 'type': self.type,
            'serialization_format': self.serialization_format,
            'offered_qos_profiles': [ordered_qos(p) for p in self.qos_profiles],
            'type_description_hash': self.type_hash},
            'message_count': self.message_count}



def bag_metadata(topics, files, ros_distro=ROS_DISTRO, custom_data=None):
    """The ``rosbag2_bagfile_information`` mapping (version 9) for ``topics`` and ``files``.

    ``files``: list of (relative path, start ns, end ns, message count).
    """
    start = min((f[1] for f in files if f[3]), default=0)
    end = max((f[2] for f in files if f[3]), default=0)
    count = sum(f[3] for f in files)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': end - start if count else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [t.metadata_entry() for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': f[0], 'starting_time': {'nanoseconds_since_epoch': f[1]},
                   'duration': {'nanoseconds': f[2] - f[1] if f[3] else 0},
                   'message_count': f[3]} for f in files],
        'custom_data': custom_data,
        'ros_distro': ros_distro,
    }


def write_metadata_yaml(directory, metadata):
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(directory) / METADATA_FILE
    temporary = path.with_suffix('.yaml.tmp')
    with open(temporary, 'w', encoding='utf-8') as stream:
        dump_yaml({'rosbag2_bagfile_information': metadata}, stream)
    os.replace(temporary, path)


__all__ = ['INFINITE_DURATION', 'METADATA_FILE', 'METADATA_VERSION', 'MESSAGE_ENCODING', 'PROFILE',
           'QOS_KEYS', 'ROS_DISTRO', 'SCHEMA_ENCODING', 'STORAGE_IDENTIFIER', 'TopicInfo',
           'bag_metadata', 'dump_yaml', 'ordered_qos', 'qos_profiles_from_yaml',
           'qos_profiles_to_yaml', 'write_metadata_yaml']
