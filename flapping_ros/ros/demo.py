"""The demo (docs/live-rig.md): the live rig in real time, recorded, re_f changed live, analysed.

``python -m flapping_ros.ros.demo`` (``make demo``) starts ``record`` and ``sim`` (config/sim.yaml,
a plate flapping at 4 Hz) as separate processes, changes ``re_f`` with rclpy parameter calls
as ``ros2 param set`` would (10, then 1e4, then 300), stops the recorder with SIGINT after
27 s of simulated (= wall) time, and runs ``flapping-ros analyze`` on the bag: the table and
the paths of the figures. Until every process has discovered every other the rig runs at 5 %
of real time (a live change of real_time_factor), so the recording starts at the beginning.
"""
import argparse
import datetime
import os
import random
import signal
import subprocess
import sys
import time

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


class _Child:
    """A child process whose output is shown with a prefix and kept for searching."""

    def __init__(self, name, cmd, env):
        import threading
        self.name, self.lines = name, []
        self.process = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True,
                                        start_new_session=True)
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.append(line.rstrip('\n'))
            print(f'  [{self.name}] {line.rstrip()}', flush=True)

    def wait_for(self, text, timeout=60.0):
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            for line in self.lines[seen:]:
                if text in line:
                    return
            seen = len(self.lines)
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f'{self.name}: {text!r} not seen')

    def stop(self, sig=signal.SIGINT, timeout=30.0):
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._thread.join(timeout=5)
        return self.process.returncode


class _Operator:
    """What a user does from another terminal: watch the rig, ``ros2 param set``.

    It follows the simulation time from the rig's diagnostics (header stamp, 10 Hz): cheap,
    unlike taking all 1000 /clock messages a second on this small machine.
    """

    def __init__(self, domain):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('demo_operator', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = -1.0
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.client = self.node.create_client(SetParameters, '/flapping_sim/set_parameters')

    def _on_diagnostics(self, message):
        stamp = message.header.stamp
        self.sim_time = max(self.sim_time, stamp.sec + stamp.nanosec * 1e-9)

    def wait_until(self, seconds, timeout=120.0):
        deadline = time.monotonic() + timeout
        while self.sim_time < seconds:
            if time.monotonic() > deadline:
                raise RuntimeError(f'the rig stopped at t = {self.sim_time:.2f} s')
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for_rig(self, timeout=60.0):
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready() or self.sim_time < 0:
            if time.monotonic() > deadline:
                raise RuntimeError('the rig did not appear')
            self.executor.spin_once(timeout_sec=0.05)

    def set(self, name, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        future = self.client.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        self.executor.spin_until_future_complete(future, timeout_sec=20.0)
        result = future.result()
        if result is None or not result.results[0].successful:
            raise RuntimeError(f'setting {name} = {value} failed: {result}')
        print(f'demo: ros2 param set /flapping_sim {name} {value:g}   '
              f'(at t = {self.sim_time:.2f} s)', flush=True)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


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
        recorder = _Child('record', [os.path.join(bindir, 'record'), '-o', bag], env)
        children.append(recorder)
        recorder.wait_for('recording to')
        sim = _Child('sim', [os.path.join(bindir, 'sim'), '--ros-args', '--params-file',
                             _config_file(), '-p', f'frequency:={FREQUENCY}', '-p',
                             f're_f:={SCHEDULE[0][0]}', '-p', 'real_time_factor:=0.05',
                             '-p', 'diagnostics_rate_hz:=10.0'], env)
        children.append(sim)
        recorder.wait_for('subscribed to /odom')
        recorder.wait_for('subscribed to /rig/parameters')
        operator = _Operator(domain)
        operator.wait_for_rig()
        operator.set('real_time_factor', 1.0)
        for re_f, at in SCHEDULE[1:]:
            operator.wait_until(at)
            operator.set('re_f', re_f)
        operator.wait_until(END)
        print('demo: stopping the recorder (SIGINT)', flush=True)
        recorder.stop(signal.SIGINT)
        sim.stop(signal.SIGINT)
    except (RuntimeError, KeyboardInterrupt) as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return 1
    finally:
        if operator is not None:
            operator.close()
        for child in children:
            child.stop(signal.SIGTERM)
    print(f'\ndemo: flapping-ros analyze {bag}\n', flush=True)
    from flapping_ros.cli.main import main as cli_main
    return cli_main(['analyze', bag])


if __name__ == '__main__':
    sys.exit(main())
