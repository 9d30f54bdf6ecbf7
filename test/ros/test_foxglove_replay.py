"""``flapping-ros replay --foxglove``: a bag served over WebSocket, with playback controls.

The bag is written in this process by the in-process rig (test/inprocess_rig.py); what the
WebSocket client receives is compared with the bag as the ``mcap`` library (an independent
reader) reads it: the very CDR bytes at their recorded log times.
"""
import json
import os
import struct
import time

import pytest
from helpers.foxglove_client import FoxgloveClient
from helpers.inprocess_rig import InProcessRig, open_bag, values
from helpers.processes import ManagedProcess, venv_bin
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

pytestmark = pytest.mark.ros


def _bag(tmp_path):
    path = tmp_path / 'bag'
    writer = open_bag(path)
    rig = InProcessRig(writer, values(publish_rate_hz=50.0, diagnostics_rate_hz=2.0),
                       real_time_factor=1.0)
    rig.advance(2.0)
    rig.stop()
    writer.close()
    return path


def _recorded(path, topic):
    (mcap,) = [p for p in os.listdir(path) if p.endswith('.mcap')]
    with open(path / mcap, 'rb') as stream:
        return [(m.log_time, bytes(m.data)) for _, c, m in make_reader(stream).iter_messages()
                if c.topic == topic]


def _diagnostics_stamps(path):
    """Header stamps [ns] of the bag's diagnostics, decoded by mcap_ros2 (independent)."""
    (mcap,) = [p for p in os.listdir(path) if p.endswith('.mcap')]
    stamps = []
    with open(path / mcap, 'rb') as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()])
                       .iter_decoded_messages(topics=['/diagnostics']))
    for _, _, _, ros_msg in decoded:
        stamp = ros_msg.header.stamp
        stamps.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
        keys = {kv.key for status in ros_msg.status for kv in status.values}
        assert 'strouhal' not in keys
    return stamps


def _log_time_range(path):
    (mcap,) = [p for p in os.listdir(path) if p.endswith('.mcap')]
    with open(path / mcap, 'rb') as stream:
        times = [m.log_time for _, _, m in make_reader(stream).iter_messages()]
    return min(times), max(times)


def _drain(client, seconds):
    """Everything the client receives for ``seconds``."""
    items, deadline = [], time.monotonic() + seconds
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return items
        try:
            items.append(client.next(remaining))
        except TimeoutError:
            return items


def _playback_request(command, speed, seek=None, request_id='r'):
    """Client opcode 0x03: command (0 play, 1 pause), float32 speed, had_seek, uint64 seek
    time [ns], uint32 length + request id."""
    rid = request_id.encode()
    return (struct.pack('<BBfBQI', 0x03, command, speed, seek is not None, seek or 0, len(rid))
            + rid)


def test_replay_serves_the_bags_messages_with_playback_controls(tmp_path):
    path = _bag(tmp_path)
    recorded = _recorded(path, '/odom')
    assert len(recorded) >= 90
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    replay = ManagedProcess([venv_bin('flapping-ros'), 'replay', str(path), '--foxglove',
                             '--port', '0', '--rate', '4'], env)
    try:
        url = replay.wait_for(r'serving .* on (ws://127\.0\.0\.1:\d+)', timeout=30).group(1)
        client = FoxgloveClient(url)
        client.wait_for_channels(['/odom', '/rig/parameters', '/diagnostics', '/strouhal'],
                                 timeout=20)
        assert 'playbackControl' in client.server_info['capabilities']
        start = client.server_info['dataStartTime']
        assert start['sec'] * 1_000_000_000 + start['nsec'] == _log_time_range(path)[0]
        # Subscribe and pause (whatever was already sent is read and dropped), then seek back
        # to the start and play to the end: every /odom message of the bag arrives, the same
        # bytes at the same log time, in order.
        client.subscribe(['/odom', '/strouhal'])
        client.ws.send(_playback_request(1, 4.0, request_id='pause'))
        state = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x05, 20, 'paused')
        assert state[2][0] in (1, 3)                       # paused (or ended already)
        _drain(client, 0.5)
        client.ws.send(_playback_request(0, 8.0, seek=recorded[0][0], request_id='seek'))
        got, ended, strouhal = [], [], []
        # The SDK sends playback states on its control queue, data on another: the "ended"
        # state (opcode 0x05, status 3) may overtake the last messages.
        while len(got) < len(recorded) or not ended:
            item = client.wait_for(lambda i: i[0] == 'binary' and i[1] in (0x01, 0x05), 30,
                                   f'/odom message {len(got) + 1} of {len(recorded)} and '
                                   f'the state "ended" ({len(ended)})')
            if item[1] == 0x05:
                if item[2][0] == 3 and got:
                    ended.append(struct.unpack_from('<Q', item[2], 1)[0])
                continue
            topic, log_time, data = item[2]
            if topic == '/strouhal':
                strouhal.append(json.loads(data))
                continue
            got.append((log_time, data))
        assert got == recorded
        assert ended == [_log_time_range(path)[1]]
        # The strouhal channel, rebuilt from the bag: one message per diagnostics of the rig,
        # at its stamp; no running St (these diagnostics carry none).
        assert client.channels['/strouhal']['encoding'] == 'json'
        stamps = _diagnostics_stamps(path)
        assert strouhal and all(m['running'] is None for m in strouhal)
        assert {m['stamp']['sec'] * 1_000_000_000 + m['stamp']['nsec'] for m in strouhal} \
            <= set(stamps)
        # Seek to the start while paused: nothing is sent until play; then the bag from there.
        client.ws.send(_playback_request(1, 8.0, seek=recorded[0][0], request_id='hold'))
        state = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x05, 20, 'a state')
        assert state[2][0] == 1                                  # paused
        assert not any(i[0] == 'binary' and i[1] == 0x01 for i in _drain(client, 1.0)), \
            'data while paused'
        client.ws.send(_playback_request(0, 8.0, request_id='go'))
        item = client.wait_for(lambda i: i[0] == 'binary' and i[1] == 0x01, 20, 'data on play')
        assert (item[2][1], item[2][2]) == recorded[0]
        client.close()
        assert replay.proc.poll() is None
    finally:
        replay.kill()
