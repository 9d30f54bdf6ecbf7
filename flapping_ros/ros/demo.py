"""The demo (docs/live-rig.md): the live rig in real time, recorded, re_f changed live, analysed.

``python -m flapping_ros.ros.demo`` (``make demo``) starts ``record`` and ``sim`` (config/sim.yaml,
a plate flapping at 4 Hz) as separate processes, changes ``re_f`` with rclpy parameter calls
as ``ros2 param set`` would (10, then 1e4, then 300), stops the recorder with SIGINT after
27 s of simulated (= wall) time, and runs ``flapping-ros analyze`` on the bag: the table and
the paths of the figures. Until every process has discovered every other the rig runs at 5 %
of real time (a live change of real_time_factor), so the recording starts at the beginning.

The child processes are :class:`flapping_ros.ros.processes.ManagedProcess`, the parameter calls
:class:`flapping_ros.ros.operator.RigOperator` (the tests use the same two); the analysis is the
``flapping-ros analyze`` executable, run as a process (nothing below cli/ imports cli/).
"""
import argparse
import datetime
import os
import random
import signal
import subprocess
import sys

from flapping_ros.ros.operator import OperatorTimeout, ParameterRefused, RigOperator
from flapping_ros.ros.processes import ManagedProcess, ProcessWaitTimeout

#: (re_f, from simulation time [s]); the rig flaps at FREQUENCY, so t' = 4 t.
SCHEDULE = ((10.0, 0.0), (1.0e4, 3.0), (300.0, 19.0))
END = 27.0
FREQUENCY = 4.0


def _config_file():
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'config',
                        'sim.yaml')   # (flapping_ros/ros/demo.py -> the checkout's config/)
    if os.path.exists(here):
        return os.path.normpath(here)
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('flapping_ros'), 'config', 'sim.yaml')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=os.path.join('out', 'demo'),
                        help='directory for the bag and figures (default out/demo)')
    args = parser.parse_args(argv)
    # A domain of its own unless one is set: the demo's /odom must not mix with a robot's.
    domain = int(os.environ.get('ROS_DOMAIN_ID') or random.Random().randrange(200, 230))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    bindir = os.path.dirname(sys.executable)
    os.makedirs(args.out, exist_ok=True)
    bag = os.path.join(args.out, datetime.datetime.now().strftime('demo_%Y_%m_%d-%H_%M_%S'))
    print(f'demo: the rig flaps at {FREQUENCY:g} Hz in real time for {END:g} s, re_f '
          f'{" -> ".join(f"{r:g}" for r, _ in SCHEDULE)}; watch it from another shell with '
          f'ROS_DOMAIN_ID={domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST', flush=True)
    children = []
    operator = None
    try:
        recorder = ManagedProcess([os.path.join(bindir, 'record'), '-o', bag], env,
                                  echo='record')
        children.append(recorder)
        recorder.wait_for('recording to', 60.0)
        sim = ManagedProcess([os.path.join(bindir, 'sim'), '--ros-args', '--params-file',
                              _config_file(), '-p', f'frequency:={FREQUENCY}', '-p',
                              f're_f:={SCHEDULE[0][0]}', '-p', 'real_time_factor:=0.05',
                              '-p', 'diagnostics_rate_hz:=10.0'], env, echo='sim')
        children.append(sim)
        recorder.wait_for('subscribed to /odom', 60.0)
        recorder.wait_for('subscribed to /rig/parameters', 60.0)
        operator = RigOperator(domain, name='demo_operator')
        operator.connect(60.0)
        operator.wait_sim_time(0.0, 60.0)
        _set(operator, 'real_time_factor', 1.0)
        for re_f, at in SCHEDULE[1:]:
            operator.wait_sim_time(at, 120.0)
            _set(operator, 're_f', re_f)
        operator.wait_sim_time(END, 120.0)
        print('demo: stopping the recorder (SIGINT)', flush=True)
        recorder.stop(signal.SIGINT)
        sim.stop(signal.SIGINT)
    except (OperatorTimeout, ParameterRefused, ProcessWaitTimeout,
            KeyboardInterrupt) as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return 1
    finally:
        if operator is not None:
            operator.close()
        for child in children:
            child.stop(signal.SIGTERM)
    print(f'\ndemo: flapping-ros analyze {bag}\n', flush=True)
    return subprocess.run([os.path.join(bindir, 'flapping-ros'), 'analyze', bag]).returncode


def _set(operator, name, value):
    """``ros2 param set /flapping_sim name value``, said on the terminal."""
    operator.set_parameter(name, value)
    print(f'demo: ros2 param set /flapping_sim {name} {value:g}   '
          f'(at t = {operator.sim_time:.2f} s)', flush=True)


if __name__ == '__main__':
    sys.exit(main())
