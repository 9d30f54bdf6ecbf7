"""Which rig topics the Foxglove view carries, and their ``ros2msg`` schemas (no ROS import).

Messages pass through as the CDR bytes DDS delivered (or the bag holds); each channel carries
the complete message definition the recorder writes into MCAP (the live bridge looks it up with
the recorder's code, ``replay --foxglove`` takes the one the bag stores), so Foxglove and
Lichtblick decode them natively.
"""
import dataclasses

from flapping_ros.bag.metadata import MESSAGE_ENCODING, SCHEMA_ENCODING


@dataclasses.dataclass(frozen=True)
class BridgedTopic:
    """One rig topic: its name (relative names follow the namespace), type and stream kind.

    ``stream``: a 1 kHz stream, taken best effort (a viewer never slows the rig down);
    ``latched``: reliable + transient local (``rig/parameters``, the state in force).
    """

    name: str
    type: str
    stream: bool = False
    latched: bool = False


#: The rig's topics the bridge carries (sim_node.py; /diagnostics is absolute, statuses told
#: apart by hardware_id). A topic whose message type is not installed (tf2_msgs is not on PyPI)
#: is left out with one log line.
BRIDGED_TOPICS = (
    BridgedTopic('odom', 'nav_msgs/msg/Odometry', stream=True),
    BridgedTopic('wrench/lift', 'geometry_msgs/msg/WrenchStamped', stream=True),
    BridgedTopic('wrench/drag', 'geometry_msgs/msg/WrenchStamped', stream=True),
    BridgedTopic('markers', 'visualization_msgs/msg/MarkerArray'),
    BridgedTopic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
    BridgedTopic('rig/parameters', 'rcl_interfaces/msg/ParameterEvent', latched=True),
    BridgedTopic('/clock', 'rosgraph_msgs/msg/Clock', stream=True),
    BridgedTopic('/tf', 'tf2_msgs/msg/TFMessage', stream=True),
)


def resolve(namespace, name):
    """The absolute topic name of ``name`` in ``namespace`` ('/rig2', 'odom' -> '/rig2/odom')."""
    if name.startswith('/'):
        return name
    namespace = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{namespace}/{name}'


@dataclasses.dataclass(frozen=True)
class ChannelSchema:
    """What a Foxglove channel of ROS messages advertises: topic, encodings, schema text."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_text: str
    message_encoding: str = MESSAGE_ENCODING


def ros_channel_schema(topic, type_name, definition, definition_encoding=SCHEMA_ENCODING):
    """The channel of ``topic`` carrying CDR messages of ``type_name`` (``pkg/msg/Type``) with
    the message ``definition`` (the recorder's text: a bag's, or the installed ``.msg`` files').
    """
    return ChannelSchema(topic, type_name, definition_encoding, definition)



def split_service_definition(text):
    """``(request_text, response_text)`` of a ``.srv`` text (the halves around ``---``)."""
    request, _, response = text.partition('\n---')
    if not _:
        request, _, response = text.partition('---')
    return request.strip() + '\n' if request.strip() else '', \
        response.strip() + '\n' if response.strip() else ''
