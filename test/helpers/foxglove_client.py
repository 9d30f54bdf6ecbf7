"""A minimal Foxglove WebSocket protocol client for the tests (``websockets``, sync API).

Written from the protocol spec (foxglove/ws-protocol, subprotocol ``foxglove.sdk.v1`` as the
SDK's servers require): JSON text frames for control (serverInfo, advertise, subscribe,
get/setParameters, status ...), binary frames for data: server opcode 0x01 message data
(uint32 subscription id, uint64 log time [ns], payload), 0x02 time, 0x03 service call response
(uint32 service id, uint32 call id, uint32 encoding length, encoding, payload), 0x05 playback
state; client opcode 0x02 service call request (same layout as the response), 0x03 playback
control request. Independent of the project's code.
"""
import json
import struct
import time

from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'


class FoxgloveClient:
    """One connection; :meth:`next` returns ('json', dict) or ('binary', opcode, fields)."""

    def __init__(self, url, timeout=10.0):
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout,
                          max_size=2 ** 24, legacy=True)
        self.server_info = None
        self.channels = {}        # topic -> advertised channel dict
        self.services = {}        # name -> advertised service dict
        self.subscriptions = {}   # subscription id -> topic
        self.texts = []           # every JSON message seen, in order

    def close(self):
        self.ws.close()

    def send_json(self, message):
        self.ws.send(json.dumps(message))

    def next(self, timeout):
        frame = self.ws.recv(timeout=timeout)
        if isinstance(frame, str):
            message = json.loads(frame)
            self.texts.append(message)
            op = message.get('op')
            if op == 'serverInfo':
                self.server_info = message
            elif op == 'advertise':
                for channel in message['channels']:
                    self.channels[channel['topic']] = channel
            elif op == 'advertiseServices':
                for service in message['services']:
                    self.services[service['name']] = service
            return ('json', message)
        opcode = frame[0]
        if opcode == 0x01:
            subscription, log_time = struct.unpack_from('<IQ', frame, 1)
            return ('binary', opcode, (self.subscriptions.get(subscription), log_time,
                                       bytes(frame[13:])))
        if opcode == 0x03:
            service, call, length = struct.unpack_from('<III', frame, 1)
            encoding = frame[13:13 + length].decode()
            return ('binary', opcode, (service, call, encoding, bytes(frame[13 + length:])))
        return ('binary', opcode, bytes(frame[1:]))

    def wait_for(self, predicate, timeout, what):
        """Read until ``predicate(item)`` is true; returns that item (AssertionError on
        timeout). Items: the tuples of :meth:`next`."""
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            assert remaining > 0, f'timed out after {timeout} s waiting for {what}'
            try:
                item = self.next(remaining)
            except TimeoutError:
                continue
            if predicate(item):
                return item

    def wait_for_channels(self, topics, timeout):
        self.wait_for(lambda _: set(topics) <= set(self.channels), timeout,
                      f'channels {sorted(topics)} (have {sorted(self.channels)})')

    def subscribe(self, topics):
        items = []
        for topic in topics:
            subscription = len(self.subscriptions) + 1
            self.subscriptions[subscription] = topic
            items.append({'id': subscription, 'channelId': self.channels[topic]['id']})
        self.send_json({'op': 'subscribe', 'subscriptions': items})

    def call_service(self, name, payload, call_id):
        service = self.services[name]
        encoding = b'cdr'
        self.ws.send(struct.pack('<BIII', 0x02, service['id'], call_id, len(encoding))
                     + encoding + payload)
