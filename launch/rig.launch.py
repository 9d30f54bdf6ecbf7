"""Start the live rig (and optionally the recorder) in one namespace.

    ros2 launch flapping_ros rig.launch.py namespace:=rig2 record:=true bag:=/tmp/rig2_bag

Arguments (``ros2 launch flapping_ros rig.launch.py -s`` lists them):

* ``namespace``: the rig's namespace ('' = the root); its frames follow it (``rig2/odom``).
* ``params_file``: a ROS parameter file (default: the installed ``config/sim.yaml``).
* ``re_f``, ``amplitude``, ``mass``: given, they override the parameter file; left empty
  (the default) the file's value holds.
* ``record``: ``true`` also starts ``record`` in the same namespace; ``bag`` is its output
  directory (empty: ``record``'s own default, ``flapping_YYYY_MM_DD-HH_MM_SS``).
* ``foxglove``: ``true`` also starts the Foxglove bridge (``foxglove``) in the same namespace,
  serving ws://127.0.0.1:``foxglove_port`` (default 8765; loopback only) to Foxglove / Lichtblick.
* ``use_sim_time``: passed to every node started (default ``false``). Neither node needs it:
  the rig stamps everything with the simulation time it computes, the recorder logs wall time.
  ``true`` makes rclpy subscribe each node to the 1 kHz ``/clock`` (measured: the rig then uses
  more than twice the CPU); set ``use_sim_time`` true in the consumers (RViz, ...).

The nodes are built by an OpaqueFunction because an override left empty must not be passed
at all (an empty ``re_f`` would be refused by the rig); the recorder is conditional on
``record`` (IfCondition), the bridge on ``foxglove``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = 'flapping_ros'
#: The rig parameters a launch argument may override (empty: keep the parameter file's).
OVERRIDES = ('re_f', 'amplitude', 'mass')


def _arguments():
    share = get_package_share_directory(PACKAGE)
    return [
        DeclareLaunchArgument('namespace', default_value='',
                              description="the rig's namespace ('' = root), e.g. rig2"),
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(share, 'config', 'sim.yaml'),
                              description='ROS parameter file of the rig'),
        *[DeclareLaunchArgument(name, default_value='',
                                description=f'{name} of the rig; empty: the parameter '
                                'file\'s value') for name in OVERRIDES],
        DeclareLaunchArgument('record', default_value='false', choices=['true', 'false'],
                              description='also start the recorder in the same namespace'),
        DeclareLaunchArgument('bag', default_value='',
                              description="recorder output directory (empty: record's default "
                              'flapping_YYYY_MM_DD-HH_MM_SS)'),
        DeclareLaunchArgument('foxglove', default_value='false', choices=['true', 'false'],
                              description='also start the Foxglove bridge in the same namespace'),
        DeclareLaunchArgument('foxglove_port', default_value='8765',
                              description="the bridge's TCP port on 127.0.0.1"),
        DeclareLaunchArgument('use_sim_time', default_value='false', choices=['true', 'false'],
                              description='use_sim_time of every node started'),
    ]


def _nodes(context):
    """The rig, the (conditional) recorder and bridge, with only the overrides given."""
    value = lambda name: LaunchConfiguration(name).perform(context)   # noqa: E731
    namespace = value('namespace')
    use_sim_time = value('use_sim_time') == 'true'
    overrides = {}
    for name in OVERRIDES:
        text = value(name).strip()
        if text:
            try:   # (as a float: YAML would read "1e4" as a string)
                overrides[name] = float(text)
            except ValueError:
                raise RuntimeError(f'launch argument {name}:={text!r} is not a number') from None
    sim = Node(package=PACKAGE, executable='sim', name='flapping_sim', namespace=namespace,
               output='screen',
               parameters=[LaunchConfiguration('params_file'),
                           {**overrides, 'use_sim_time': use_sim_time}])
    bag = value('bag')
    recorder = Node(package=PACKAGE, executable='record', namespace=namespace, output='screen',
                    arguments=['-o', bag] if bag else [],
                    parameters=[{'use_sim_time': use_sim_time}],
                    condition=IfCondition(LaunchConfiguration('record')))
    port = value('foxglove_port').strip()
    if not (port.isdigit() and 0 <= int(port) <= 65535):
        raise RuntimeError(f'launch argument foxglove_port:={port!r} is not a port (0..65535)')
    bridge = Node(package=PACKAGE, executable='foxglove', namespace=namespace, output='screen',
                  arguments=['--port', port], parameters=[{'use_sim_time': use_sim_time}],
                  condition=IfCondition(LaunchConfiguration('foxglove')))
    return [sim, recorder, bridge]


def generate_launch_description():
    return LaunchDescription([*_arguments(), OpaqueFunction(function=_nodes)])
