"""Composing a bag schema (message definition) with flapping_ros, against rosbags.

For each type the rig records, measures the CPU time per call, best of ``--repeat`` rounds of
``--calls`` calls, of flapping_ros's ``message_definition`` (ros/message_definitions.py: reads
the installed ``.msg`` files from the ament index and composes rosbag2's layout with
bag/message_definitions.py) and, as the baseline in the same process, rosbags'
``Typestore.generate_msgdef(type, ros_version=2)`` (pinned rosbags, Jazzy type store, which
rebuilds the text from its parsed types). Also says whether each text equals the installed
``.msg`` file verbatim (what rosbag2 stores) and whether rosbags parses both into the same
fields.

    python benchmarks/bench_message_definition.py [--calls 200] [--repeat 5]
"""
import argparse

from cpu_timing import best

TYPES = ('nav_msgs/msg/Odometry', 'geometry_msgs/msg/WrenchStamped',
         'diagnostic_msgs/msg/DiagnosticArray', 'rcl_interfaces/msg/ParameterEvent',
         'rosgraph_msgs/msg/Clock')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=200)
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from flapping_ros.ros.message_definitions import interface_text, message_definition

    store = get_typestore(Stores.ROS2_JAZZY)
    print(f'CPU us per call, best of {args.repeat} rounds of {args.calls} calls')
    print(f'{"type":38s} {"ours":>8s} {"rosbags":>8s} {"ratio":>6s}  ours verbatim  '
          'rosbags verbatim  same fields')
    for type_name in TYPES:
        ours_text = message_definition(type_name)[1]
        theirs_text = store.generate_msgdef(type_name, ros_version=2)[0]
        installed = interface_text(type_name, '.msg')
        same = (get_types_from_msg(ours_text, type_name)
                == get_types_from_msg(theirs_text, type_name))

        def ours():
            for _ in range(args.calls):
                message_definition(type_name)

        def theirs():
            for _ in range(args.calls):
                store.generate_msgdef(type_name, ros_version=2)

        t_ours = best(ours, args.repeat) * 1e6 / args.calls
        t_theirs = best(theirs, args.repeat) * 1e6 / args.calls
        print(f'{type_name:38s} {t_ours:8.1f} {t_theirs:8.1f} {t_ours / t_theirs:6.2f}  '
              f'{str(ours_text.startswith(installed)):13s}  '
              f'{str(theirs_text.startswith(installed)):16s}  {same}')


if __name__ == '__main__':
    main()
