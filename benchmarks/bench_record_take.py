"""Cost of taking one serialized message: rcl through ctypes (with the GID) vs rclpy's take.

In one process on a private domain: a publisher sends ``--messages`` Odometry messages into a
subscription deep enough to hold them all; then they are taken until none is left, either with
rclpy's ``take_message(raw=True)`` (the recorder's former path: no publisher GID) or with
``rcl_take.SerializedTaker`` (``rcl_take_serialized_message`` via ctypes: GID included).
Rounds alternate; it prints the median time per take of each and the ratio ctypes / rclpy.

    python benchmarks/bench_record_take.py [--messages 1000] [--rounds 10]
"""
import argparse
import os
import statistics
import sys
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=1000)
    parser.add_argument('--rounds', type=int, default=10)
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ['ROS_DOMAIN_ID'] = str(120 + os.getpid() % 40)
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from flapping_ros.ros.rcl_take import SerializedTaker

    rclpy.init()
    node = rclpy.create_node('bench_take')
    qos = QoSProfile(depth=args.messages, reliability=ReliabilityPolicy.RELIABLE)
    publisher = node.create_publisher(Odometry, '/bench_take', qos)
    subscription = node.create_subscription(Odometry, '/bench_take', lambda _: None, qos,
                                            raw=True)
    deadline = time.monotonic() + 10
    while subscription.get_publisher_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    taker = SerializedTaker()
    message = Odometry()
    message.header.frame_id, message.child_frame_id = 'odom', 'plate'
    handle = subscription.handle
    pointer = handle.pointer

    def fill():
        for i in range(args.messages):
            message.pose.pose.position.x = float(i)
            publisher.publish(message)
        time.sleep(0.2)

    def rclpy_take():
        n = 0
        started = time.perf_counter()
        while handle.take_message(Odometry, True) is not None:
            n += 1
        return (time.perf_counter() - started) / max(n, 1), n

    def ctypes_take():
        n = 0
        started = time.perf_counter()
        while taker(pointer) is not None:
            n += 1
        return (time.perf_counter() - started) / max(n, 1), n

    times = {'rclpy': [], 'ctypes': []}
    counts = {'rclpy': [], 'ctypes': []}
    for round_ in range(args.rounds):
        for name, take in (('rclpy', rclpy_take), ('ctypes', ctypes_take))[::1 - 2 * (round_ % 2)]:
            fill()
            per, n = take()
            times[name].append(per)
            counts[name].append(n)
    taker.close()
    node.destroy_node()
    rclpy.shutdown()
    for name in times:
        print(f'{name:>7}: {1e6 * statistics.median(times[name]):.2f} us per take '
              f'(median of {args.rounds} rounds; messages per round {min(counts[name])}-'
              f'{max(counts[name])} of {args.messages})')
    ratio = statistics.median(times['ctypes']) / statistics.median(times['rclpy'])
    print(f'ratio ctypes (with GID) / rclpy take: {ratio:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
