"""The Foxglove WebSocket server of the view (``foxglove-sdk``; no ROS import).

One :class:`ViewServer` per bridge or replay: it binds ``host:port`` (default 127.0.0.1:8765,
loopback only), advertises CDR channels with ``ros2msg`` schemas and JSON channels, relays the
app's parameter requests and service calls to a backend, and (replay) answers playback
control. Foxglove's protocol (``foxglove.sdk.v1`` subprotocol) is spoken by the SDK; this
module only maps the rig's concepts onto it. Callbacks run on the SDK's threads.
"""
import dataclasses
import typing

import foxglove
from foxglove import Channel, MessageSchema, Schema, Service, ServiceSchema, StatusLevel
from foxglove.websocket import Capability, ServerListener

from flapping_ros.util.errors import FlappingInputError

DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
#: Outgoing messages buffered per client (the SDK drops the oldest data message beyond it):
#: about one second of the rig's four 1 kHz streams.
BACKLOG = 4096


@dataclasses.dataclass(frozen=True)
class ViewService:
    """A service offered to the app: ``handler(payload bytes) -> response bytes`` (CDR).

    A handler raises (any exception; its message is sent to the app as the call's failure)
    when the call cannot be served.
    """

    name: str
    type: str
    request_text: str
    response_text: str
    handler: typing.Callable[[bytes], bytes]


class ParameterBackend(typing.Protocol):
    """Where the app's parameters live (the rig)."""

    def get(self, names: list) -> list:
        """Foxglove Parameters for ``names`` (all of them when empty)."""

    def set(self, parameters: list) -> tuple:
        """Apply ``parameters``; ``(current values of those names, [refusal reasons])``."""


class _Listener(ServerListener):
    def __init__(self, view):
        self._view = view

    def on_subscribe(self, client, channel):
        self._view.resend_latched(channel.id)

    def on_get_parameters(self, client, param_names, request_id=None):
        backend = self._view.parameters
        if backend is None:
            return []
        try:
            return backend.get(list(param_names))
        except Exception as error:  # noqa: BLE001 - reported to the app, the server runs on
            self._view.status(f'get parameters failed: {error}', StatusLevel.Error)
            return []

    def on_set_parameters(self, client, parameters, request_id=None):
        backend = self._view.parameters
        if backend is None:
            return []
        try:
            values, refusals = backend.set(list(parameters))
        except Exception as error:  # noqa: BLE001 - reported to the app, the server runs on
            self._view.status(f'set parameters failed: {error}', StatusLevel.Error)
            return []
        for reason in refusals:
            self._view.status(reason, StatusLevel.Error)
        return values

    def on_playback_control_request(self, playback_control_request):
        playback = self._view.playback
        if playback is None:
            return None
        return playback(playback_control_request)


def _message_schema(type_name, suffix, text):
    return MessageSchema(encoding='cdr', schema=Schema(
        name=f'{type_name}{suffix}', encoding='ros2msg', data=text.encode()))


def _sdk_service(service):
    def handler(request):
        return service.handler(request.payload)
    schema = ServiceSchema(service.type,
                           request=_message_schema(service.type, '_Request', service.request_text),
                           response=_message_schema(service.type, '_Response',
                                                    service.response_text))
    return Service(service.name, schema=schema, handler=handler)


class ViewServer:
    """A running Foxglove WebSocket server with its own SDK context.

    ``parameters``: a :class:`ParameterBackend` (None: no parameters capability);
    ``services``: :class:`ViewService` rows; ``playback``: ``callable(PlaybackControlRequest)
    -> PlaybackState | None`` with ``time_range`` ``(start_ns, end_ns)`` (a bag). Raises
    FlappingInputError (one line) if the address cannot be bound.
    """

    def __init__(self, name, host=DEFAULT_HOST, port=DEFAULT_PORT, parameters=None,
                 services=(), playback=None, time_range=None):
        self.parameters = parameters
        self.playback = playback
        self.context = foxglove.Context()
        capabilities = [Capability.Time]
        if parameters is not None:
            capabilities.append(Capability.Parameters)
        if services:
            capabilities.append(Capability.Services)
        try:
            self.server = foxglove.start_server(
                name=name, host=host, port=port, context=self.context,
                capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=['cdr', 'json'],
                services=[_sdk_service(s) for s in services] or None,
                playback_time_range=time_range if playback is not None else None,
                message_backlog_size=BACKLOG)
        except RuntimeError as error:
            text = str(error).replace('FoxgloveError: ', '')
            raise FlappingInputError(f'cannot serve Foxglove on {host}:{port}: {text}; '
                                     'choose another --port (0: any free one) or --host') from None
        self.host = host
        self._latched = {}    # channel id -> [channel, last message or None]

    def latch(self, channel):
        """Keep ``channel``'s last message and send it again to each new subscriber (a ROS
        transient-local topic such as ``rig/parameters``: its state holds until it changes)."""
        self._latched[channel.id()] = [channel, None]

    def log(self, channel, data, log_time=None):
        """Send ``data`` on ``channel`` (kept for new subscribers if the channel is latched);
        ``log_time`` [ns]: the message's time (default: now)."""
        latched = self._latched.get(channel.id())
        if latched is not None:
            latched[1] = (data, log_time)
        channel.base.log(data, log_time)

    def resend_latched(self, channel_id):
        latched = self._latched.get(channel_id)
        if latched is not None and latched[1] is not None:
            latched[0].base.log(*latched[1])

    @property
    def port(self):
        """The bound TCP port (the one asked for, or the free one chosen for port 0)."""
        return self.server.port

    @property
    def url(self):
        return f'ws://{self.host}:{self.port}'

    def ros_channel(self, schema):
        """A channel for a :class:`~flapping_ros.live_view.channels.ChannelSchema` (CDR)."""
        return Channel(schema.topic, message_encoding=schema.message_encoding,
                       schema=Schema(name=schema.schema_name, encoding=schema.schema_encoding,
                                     data=schema.schema_text.encode()),
                       context=self.context)

    def json_channel(self, topic, schema_name, schema_bytes):
        """A JSON channel with a JSON Schema (``schema_bytes``)."""
        return Channel(topic, message_encoding='json',
                       schema=Schema(name=schema_name, encoding='jsonschema', data=schema_bytes),
                       context=self.context)

    def publish_parameters(self, parameters):
        """Send changed values to the apps subscribed to them."""
        self.server.publish_parameter_values(list(parameters))

    def status(self, text, level=StatusLevel.Info):
        """A status message for every connected app (shown in the app's problems list)."""
        self.server.publish_status(text, level)

    def broadcast_time(self, stamp_ns):
        self.server.broadcast_time(int(stamp_ns))

    def broadcast_playback_state(self, state):
        self.server.broadcast_playback_state(state)

    def stop(self):
        self.server.stop()
