"""Decoding CDR messages with flapping_ros's schema-compiled decoder, against rosbags.

Serializes ``--messages`` random nav_msgs/msg/Odometry messages (and geometry_msgs/msg/
WrenchStamped) with rclpy, then measures the CPU time per message, best of ``--repeat``, of
``flapping_ros.bag.cdr.compile_decoder`` (built from the ``ros2msg`` schema a bag stores) and,
as the baseline in the same process, of the pinned rosbags' ``Typestore.deserialize_cdr``
(Jazzy type store; its generated per-type deserializer) and mcap_ros2's dynamic decoder
(``mcap_ros2.decoder``; what the analysis used before). Both are first checked to give the
same field values. Prints us per message and the ratios ours / baseline.

    python benchmarks/bench_cdr_decode.py [--messages 20000] [--repeat 5]
"""
import argparse
import os
import random

from cpu_timing import best


def odometry(rng):
    from nav_msgs.msg import Odometry
    message = Odometry()
    message.header.stamp.sec = rng.randrange(1 << 31)
    message.header.stamp.nanosec = rng.randrange(10 ** 9)
    message.header.frame_id = 'odom'
    message.child_frame_id = 'plate'
    message.pose.pose.position.x = rng.uniform(-1, 1)
    message.pose.pose.position.y = rng.uniform(-1, 1)
    message.pose.pose.orientation.w = 1.0
    message.pose.covariance = [rng.uniform(0, 1) for _ in range(36)]
    message.twist.twist.linear.x = rng.uniform(-1, 1)
    message.twist.twist.linear.y = rng.uniform(-1, 1)
    message.twist.covariance = [rng.uniform(0, 1) for _ in range(36)]
    return message


def wrench(rng):
    from geometry_msgs.msg import WrenchStamped
    message = WrenchStamped()
    message.header.stamp.sec = rng.randrange(1 << 31)
    message.header.frame_id = 'plate'
    message.wrench.force.x = rng.uniform(-1, 1)
    message.wrench.force.y = rng.uniform(-1, 1)
    return message


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=20_000)
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore

    from flapping_ros.bag.cdr import compile_decoder
    try:
        from flapping_ros.ros.message_definitions import message_definition
    except ImportError:    # a checkout before the split of bag/format.py (issue 8)
        from flapping_ros.bag.format import message_definition

    import flapping_ros
    print(f'flapping_ros from {os.path.dirname(flapping_ros.__file__)}')
    store = get_typestore(Stores.ROS2_JAZZY)
    rng = random.Random(8)
    for type_name, make, key, path in (
            ('nav_msgs/msg/Odometry', odometry, 'pose.pose.position.x',
             ('pose', 'pose', 'position', 'x')),
            ('geometry_msgs/msg/WrenchStamped', wrench, 'wrench.force.x',
             ('wrench', 'force', 'x'))):
        data = [serialize_message(make(rng)) for _ in range(args.messages)]
        encoding, schema = message_definition(type_name)
        ours = compile_decoder(type_name, schema)

        theirs = DecoderFactory().decoder_for('cdr', Schema(
            id=1, name=type_name, encoding=encoding, data=schema.encode()))
        for raw in data[:100]:
            expected = store.deserialize_cdr(raw, type_name)
            mcap_value = theirs(raw)
            for name in path:
                expected = getattr(expected, name)
                mcap_value = getattr(mcap_value, name)
            if ours(raw)[key] != expected or mcap_value != expected:
                raise SystemExit(f'{type_name}: decoders disagree on {key}; no timing')

        def run_ours():
            for raw in data:
                ours(raw)

        def run_rosbags():
            for raw in data:
                store.deserialize_cdr(raw, type_name)

        def run_mcap_ros2():
            for raw in data:
                theirs(raw)

        per = 1e6 / len(data)
        t_ours = best(run_ours, args.repeat) * per
        t_rosbags = best(run_rosbags, args.repeat) * per
        t_mcap = best(run_mcap_ros2, args.repeat) * per
        print(f'{type_name} ({len(data)} messages, {len(data[0])} bytes each), '
              'CPU us per message, best of', args.repeat)
        print(f'  flapping_ros.bag.cdr:            {t_ours:7.2f} us')
        print(f'  rosbags deserialize_cdr:         {t_rosbags:7.2f} us (baseline)')
        print(f'  mcap_ros2 decoder:               {t_mcap:7.2f} us (baseline)')
        print(f'  ratio ours / rosbags:            {t_ours / t_rosbags:7.3f}')
        print(f'  ratio ours / mcap_ros2:          {t_ours / t_mcap:7.3f}')


if __name__ == '__main__':
    main()
