"""A small publisher process for the recorder tests, driven line by line on stdin.

    python publisher_process.py NAME TOPIC DEPTH

It publishes std_msgs/String on TOPIC (reliable, volatile, keep-last DEPTH) from a node NAME.
Once a subscriber is matched it prints ``ready GID`` (its publisher's GID from the graph, hex).
Commands: ``send N SIZE`` publishes N messages of SIZE bytes and prints ``sent TOTAL``;
``ack S`` waits up to S seconds until every subscriber acknowledged what is in the publisher's
history and prints ``acked True|False``; ``quit`` exits.
"""
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String


def main():
    name, topic, depth = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name)
    publisher = node.create_publisher(
        String, topic, QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    gid = next(bytes(info.endpoint_gid).hex() for info in node.get_publishers_info_by_topic(topic)
               if info.node_name == name)
    print(f'ready {gid}', flush=True)
    total = 0
    for line in sys.stdin:
        words = line.split()
        if words[:1] == ['send']:
            count, size = int(words[1]), int(words[2])
            for _ in range(count):
                total += 1
                publisher.publish(String(data=f'{name} {total} '.ljust(size, 'x')))
            print(f'sent {total}', flush=True)
        elif words[:1] == ['ack']:
            acked = publisher.wait_for_all_acked(Duration(seconds=float(words[1])))
            print(f'acked {acked}', flush=True)
        elif words[:1] == ['quit']:
            break
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
