"""A bag served to Foxglove / Lichtblick with playback controls (``replay --foxglove``; no ROS).

Each topic of the bag becomes a channel with the schema the bag stores, and its messages go out
as the recorded CDR bytes with their recorded log time, paced like ``replay`` (log time relative
to the first message, divided by the speed). No DDS is involved.

What the SDK (foxglove-sdk 0.30) supports, and so what this does: the server advertises the
bag's time range and the ``playbackControl`` capability; the app's play, pause, speed and seek
requests arrive in :meth:`BagPlayback.on_request` and are answered with the playback state
(status playing / paused / ended, current time, speed, whether it seeked). Seek restarts the
bag's reading at the start and skips to the requested time (the reader has no time index), so
a seek costs a read of the bag up to that point. Each rig's ``strouhal`` channel (running St
and the model's St, as the live bridge sends it) is rebuilt from the bag's ``rig/parameters``
and diagnostics. At the end the state is ``ended`` and the
server keeps serving (seek or play starts again), or with ``loop`` it starts again at once.
"""
import math
import struct
import threading
import time

from foxglove.websocket import PlaybackCommand, PlaybackState, PlaybackStatus

from flapping_ros.bag.cdr import compile_decoder
from flapping_ros.live_view.channels import ros_channel_schema
from flapping_ros.live_view.parameter_values import decoded_value
from flapping_ros.live_view.server import ViewServer
from flapping_ros.live_view.strouhal_feed import StrouhalFeed
from flapping_ros.util.errors import FlappingInputError

#: Largest wait between two looks at a request while waiting for a message's time [s].
POLL = 0.05
#: The server's time is broadcast at most this often [s of wall time].
TIME_PERIOD = 0.05


class BagPlayback:
    """Serves ``bag`` (a :class:`flapping_ros.bag.reader.BagReader`) on ``topics``."""

    def __init__(self, bag, topics, host, port, speed=1.0, loop=False):
        self.bag, self.topics, self.loop = bag, list(topics), loop
        self.start_ns, self.end_ns = bag.first_log_time, bag.last_log_time
        self.stop_requested = False
        self._cond = threading.Condition()
        self._speed = float(speed)
        self._playing = True
        self._ended = False
        self._seek = None          # bag time [ns] to continue from, when requested
        self._position = self.start_ns
        self.counts = {name: 0 for name in self.topics}
        self.server = ViewServer(f'flapping_ros replay {bag.path.name}', host, port,
                                 playback=self.on_request,
                                 time_range=(self.start_ns, max(self.end_ns, self.start_ns)))
        self.channels = {}
        for name in self.topics:
            info = bag.topics[name]
            schema = ros_channel_schema(name, info.type, info.definition,
                                        info.definition_encoding)
            self.channels[name] = self.server.ros_channel(schema)
            if name.endswith('rig/parameters'):
                self.server.latch(self.channels[name])
        self._decoders = {}   # topic -> (kind, cdr decoder) for the strouhal channels
        self._feeds = {}      # rig node name -> StrouhalFeed
        for name in self.topics:
            info = bag.topics[name]
            kind = {'rcl_interfaces/msg/ParameterEvent': 'parameters',
                    'diagnostic_msgs/msg/DiagnosticArray': 'diagnostics'}.get(info.type)
            if kind is not None and info.definition:
                try:
                    self._decoders[name] = (kind, compile_decoder(info.type, info.definition))
                except FlappingInputError:
                    continue     # the channel still carries the messages; only St is left out
                if kind == 'parameters':     # the rig's channel exists before anyone connects
                    first = next(iter(bag.messages([name])), None)
                    if first is not None:
                        self._feed_for(name, self._decode(first))

    # --- the app's requests (SDK thread) ----------------------------------------------------
    def on_request(self, request):
        """Apply a playback control request; the state after it (sent to the app)."""
        with self._cond:
            speed = request.playback_speed
            if isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0:
                self._speed = float(speed)
            did_seek = request.seek_time is not None
            if did_seek:
                self._seek = min(max(int(request.seek_time), self.start_ns), self.end_ns)
                self._position = self._seek
                self._ended = False
            if request.playback_command == PlaybackCommand.Play:
                if self._ended and not did_seek:
                    self._seek, self._position, self._ended = self.start_ns, self.start_ns, False
                self._playing = True
            elif request.playback_command == PlaybackCommand.Pause:
                self._playing = False
            self._cond.notify_all()
            return self._state(did_seek, request.request_id)

    def _state(self, did_seek=False, request_id=None):
        status = (PlaybackStatus.Ended if self._ended else
                  PlaybackStatus.Playing if self._playing else PlaybackStatus.Paused)
        return PlaybackState(status=status, current_time=int(self._position),
                             playback_speed=self._speed, did_seek=did_seek,
                             request_id=request_id)

    # --- the pacing loop (main thread) -------------------------------------------------------
    def run(self):
        """Serve until a stop is requested; returns the number of messages sent."""
        next_time = 0.0
        while not self.stop_requested:
            with self._cond:
                seek, self._seek = self._seek, None
                start = self.start_ns if seek is None else seek
            anchor = None   # (wall, bag time) the pace is counted from
            for message in self.bag.messages(self.topics):
                if message.log_time < start:
                    continue
                if anchor is None:
                    anchor = (time.monotonic(), message.log_time)
                anchor = self._wait_until_due(message.log_time, anchor)
                if anchor is None:      # seek or stop
                    break
                self.server.log(self.channels[message.topic], message.data,
                                log_time=message.log_time)
                self.counts[message.topic] += 1
                if message.topic in self._decoders:
                    self._feed_strouhal(message)
                with self._cond:
                    self._position = message.log_time
                if time.monotonic() >= next_time:
                    next_time = time.monotonic() + TIME_PERIOD
                    self.server.broadcast_time(message.log_time)
            else:
                if not self._finish_pass():
                    return sum(self.counts.values())
        return sum(self.counts.values())

    def _feed_strouhal(self, message):
        """rig/parameters and diagnostics of the bag feed each rig's ``strouhal`` channel
        (as in the live bridge; the model's St is computed from the recorded parameters)."""
        kind = self._decoders[message.topic][0]
        fields = self._decode(message)
        if fields is None:
            return
        if kind == 'parameters':
            feed = self._feed_for(message.topic, fields)
            feed.on_parameters({p['name']: decoded_value(p)[1]
                                for p in fields.get('new_parameters', [])
                                + fields.get('changed_parameters', [])})
            return
        stamp = fields.get('header.stamp.sec', 0) * 1_000_000_000 + fields.get(
            'header.stamp.nanosec', 0)
        statuses = [(s.get('hardware_id', ''), {kv.get('key'): kv.get('value')
                                                for kv in s.get('values', [])})
                    for s in fields.get('status', [])]
        for feed in self._feeds.values():
            feed.on_diagnostics(stamp, statuses, log_time=message.log_time)

    def _decode(self, message):
        try:
            return self._decoders[message.topic][1](message.data)
        except (FlappingInputError, ValueError, KeyError, IndexError, struct.error):
            return None

    def _feed_for(self, topic, fields):
        """The strouhal feed of the rig that sent a ``rig/parameters`` event (made once)."""
        node = (fields or {}).get('node', '')
        feed = self._feeds.get(node)
        if feed is None:
            namespace = topic[:-len('rig/parameters')].rstrip('/')
            feed = self._feeds[node] = StrouhalFeed(self.server, namespace, node)
        return feed

    def _wait_until_due(self, log_time, anchor):
        """Sleep until ``log_time`` is due at the current speed (pauses hold the clock);
        returns the (possibly moved) anchor, or None if a seek or stop came first."""
        with self._cond:
            while not self.stop_requested:
                if self._seek is not None:
                    return None
                if not self._playing:
                    paused_at = time.monotonic()
                    self._cond.wait(POLL)
                    anchor = (anchor[0] + time.monotonic() - paused_at, anchor[1])
                    continue
                due = anchor[0] + (log_time - anchor[1]) / 1e9 / self._speed
                remaining = due - time.monotonic()
                if remaining <= 0:
                    # re-anchor at each message so a change of speed applies from here on
                    return (due, log_time)
                self._cond.wait(min(remaining, POLL))
        return None

    def _finish_pass(self):
        """End of the bag: loop, or report ``ended`` and wait for a seek / play / stop."""
        with self._cond:
            if self._seek is not None:
                return True
            if self.loop:
                self._seek = self.start_ns
                return True
            self._ended = True
            self._position = self.end_ns
            state = self._state()
        # (not under the lock: the SDK may be calling on_request on another thread)
        self.server.broadcast_playback_state(state)
        with self._cond:
            while not self.stop_requested and self._seek is None:
                self._cond.wait(POLL)
            return not self.stop_requested

    def close(self):
        for feed in self._feeds.values():
            feed.close()
        self.server.stop()
