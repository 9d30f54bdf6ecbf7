"""`calibrate recording` on a 60 s, 1 kHz bag: wall time of reading + fitting.

The bag is written first (not timed): odom, wrench/lift, wrench/drag at 1 kHz and
rig/parameters, for M = A = 1, Re_f = 1000, a forward-speed ramp under the heave and the
model's forces (flapping_ros.model.dynamics.aero_forces) at C_L^I = 4.5 plus 2 mN noise. Timed:
coefficients_from_bag (decode and convert 180 000 messages) and the fit of four constants;
baseline in the same process: decoding alone (the reader and CDR decoder without our code).

    AMENT_PREFIX_PATH=.venv python benchmarks/bench_calibrate_recording.py [--seconds 60]
"""
import argparse
import math
import tempfile
import time

import numpy as np

from flapping_ros.bag.cdr import compile_decoder
from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.reader import open_bag
from flapping_ros.bag.writer import BagWriter
from flapping_ros.model.constants import PAPER
from flapping_ros.model.dynamics import aero_forces
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.ros.message_definitions import message_definition
from flapping_ros.studies.calibration import CoefficientProblem, calibrate
from flapping_ros.studies.recording_coefficients import coefficients_from_bag

QOS = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
       'deadline': {'sec': 9223372036, 'nsec': 854775807},
       'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
       'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
       'avoid_ros_namespace_conventions': False}


def write_bag(path, seconds, rate=1000.0, seed=0):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    from rclpy.serialization import serialize_message

    rig, amplitude, re_f = RigDimensions(), 1.0, 1000.0
    c = PAPER.replace(c_l_i=4.5)
    writer = BagWriter(path)
    for name, type_name in (('/odom', 'nav_msgs/msg/Odometry'),
                            ('/rig/parameters', 'rcl_interfaces/msg/ParameterEvent'),
                            ('/wrench/lift', 'geometry_msgs/msg/WrenchStamped'),
                            ('/wrench/drag', 'geometry_msgs/msg/WrenchStamped')):
        encoding, text = message_definition(type_name)
        writer.add_topic(TopicInfo(name, type_name, [QOS], '', encoding, text))
    event = ParameterEvent(node='/flapping_sim')
    values = dict(re_f=re_f, amplitude=amplitude, mass=1.0, chord=rig.chord, span=rig.span,
                  frequency=rig.frequency, density=rig.density, **c.as_dict())
    for name, value in values.items():
        event.new_parameters.append(Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))))
    writer.write('/rig/parameters', serialize_message(event), 0, 0)
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    t = np.arange(n) / rate * rig.frequency
    vxp = 0.2 + 19.8 * t / t[-1]
    vyp = 2 * math.pi * amplitude * np.cos(2 * math.pi * t)
    lx, ly, dx, dy = aero_forces(vxp, vyp, re_f=re_f, amplitude=amplitude, constants=c)
    odom, wrench = Odometry(), WrenchStamped()
    for i in range(n):
        ns = int(round(t[i] / rig.frequency * 1e9))
        sec, nsec = divmod(ns, 1_000_000_000)
        odom.header.stamp.sec = wrench.header.stamp.sec = sec
        odom.header.stamp.nanosec = wrench.header.stamp.nanosec = nsec
        odom.twist.twist.linear.x = float(vxp[i] * rig.speed_scale)
        odom.twist.twist.linear.z = float(vyp[i] * rig.speed_scale)
        writer.write('/odom', serialize_message(odom), ns, ns)
        for topic, fx, fz in (('/wrench/lift', lx[i], ly[i]), ('/wrench/drag', dx[i], dy[i])):
            wrench.wrench.force.x = float(fx * rig.force_scale + rng.normal(0, 0.002))
            wrench.wrench.force.z = float(fz * rig.force_scale + rng.normal(0, 0.002))
            writer.write(topic, serialize_message(wrench), ns, ns)
    writer.close()
    return n


def decode_only(path):
    bag = open_bag(path)
    decoders = {name: compile_decoder(info.type, info.definition)
                for name, info in bag.topics.items()}
    count = 0
    for message in bag.messages(list(bag.topics), in_log_time_order=False):
        decoders[message.topic](message.data)
        count += 1
    return count


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = f'{folder}/bag'
        n = write_bag(path, args.seconds)
        start = time.perf_counter()
        messages = decode_only(path)
        baseline = time.perf_counter() - start
        start = time.perf_counter()
        recorded = coefficients_from_bag(path)
        extract = time.perf_counter() - start
        start = time.perf_counter()
        result = calibrate(CoefficientProblem(recorded.data), PAPER,
                           ('c_l_i', 'c_d_i', 'c_l_pi4', 'c_d_pi2_hr'))
        fit = time.perf_counter() - start
    print(f'bag: {args.seconds:g} s at 1 kHz, {n} samples, {messages} messages')
    print(f'  decode only (baseline): {baseline:6.2f} s')
    print(f'  coefficients_from_bag:  {extract:6.2f} s ({extract / baseline:.2f}x the decode), '
          f'{recorded.used} samples used')
    print(f'  fit of 4 constants:     {fit:6.2f} s; c_l_i = {result.constants.c_l_i:.5f} '
          f'+- {result.standard_errors["c_l_i"]:.5f} (true 4.5)')
    print(f'  total (read + fit):     {extract + fit:6.2f} s')


if __name__ == '__main__':
    main()
