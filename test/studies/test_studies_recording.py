"""`calibrate recording`: C_L and C_D taken per sample from a bag with the rig's topics.

The bag is written in-process (BagWriter, rclpy serialization) with prescribed kinematics
(forward speed ramp under the heave) and forces from the literal eq. 2.4 of
test/paper_reference.py at altered constants plus seeded noise, so the fit must recover them.
"""
import json
import math

import numpy as np
import paper_reference as ref
from helpers.synthetic_bags import (
    EPOCH_NS,
    LATCHED,
    RELIABLE,
    RIG,
    _odom_message,
    _parameter_event,
    rig_parameters,
)

from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.writer import BagWriter
from flapping_ros.cli import main as cli
from flapping_ros.model.constants import PAPER
from flapping_ros.ros.message_definitions import message_definition
from flapping_ros.studies.calibration import CoefficientProblem, calibrate
from flapping_ros.studies.recording_coefficients import coefficients_from_bag

NOISE_N = 0.002   # force noise [N] per component


def _wrench(t_s, fx, fz):
    from geometry_msgs.msg import WrenchStamped
    message = WrenchStamped()
    message.header.frame_id = 'plate'
    ns = int(round(t_s * 1e9))
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    message.wrench.force.x, message.wrench.force.z = float(fx), float(fz)
    return message, ns


def write_force_bag(path, monkeypatch, seed=0, forces=True):
    from rclpy.serialization import serialize_message

    monkeypatch.setattr(ref, 'C_L_I', 4.5)
    monkeypatch.setattr(ref, 'C_D_PI2_HR', 2.0)
    rng = np.random.default_rng(seed)
    writer = BagWriter(path)
    topics = [('/odom', 'nav_msgs/msg/Odometry', RELIABLE),
              ('/rig/parameters', 'rcl_interfaces/msg/ParameterEvent', LATCHED)]
    if forces:
        topics += [('/wrench/lift', 'geometry_msgs/msg/WrenchStamped', RELIABLE),
                   ('/wrench/drag', 'geometry_msgs/msg/WrenchStamped', RELIABLE)]
    for name, type_name, qos in topics:
        encoding, text = message_definition(type_name)
        writer.add_topic(TopicInfo(name, type_name, [qos], '', encoding, text))
    amplitude, f, chord = 1.0, RIG.frequency, RIG.chord
    scale = 0.5 * RIG.density * chord * RIG.span
    t = np.arange(0.0, 20.0, 0.01)          # periods
    for t_change, re_f in ((0.0, 300.0), (10.0, 3000.0)):
        event, ns = _parameter_event(t_change / f, rig_parameters(re_f, amplitude, 1.0))
        writer.write('/rig/parameters', serialize_message(event), EPOCH_NS + ns, EPOCH_NS + ns)
    for tp in t:
        re_f = 300.0 if tp < 10.0 else 3000.0
        vxp = 0.2 + 19.8 * tp / 20.0
        vzp = 2 * math.pi * amplitude * math.cos(2 * math.pi * tp)
        vx, vz = vxp * chord * f, vzp * chord * f
        speed = math.hypot(vx, vz)
        alpha = math.atan2(abs(vz), abs(vx))
        re = re_f / amplitude * math.hypot(vxp, vzp)
        c_l = math.copysign(1.0, vx * vz) * ref.c_l(alpha, re)
        c_d = ref.c_d(alpha, re)
        lift = (scale * speed * c_l * vz, -scale * speed * c_l * vx)
        drag = (-scale * speed * c_d * vx, -scale * speed * c_d * vz)
        t_s = tp / f
        message, ns = _odom_message(t_s, 0.0, 0.0, vx, vz)
        writer.write('/odom', serialize_message(message), EPOCH_NS + ns, EPOCH_NS + ns)
        if forces:
            for topic, (fx, fz) in (('/wrench/lift', lift), ('/wrench/drag', drag)):
                noisy = _wrench(t_s, fx + rng.normal(0, NOISE_N), fz + rng.normal(0, NOISE_N))[0]
                writer.write(topic, serialize_message(noisy), EPOCH_NS + ns, EPOCH_NS + ns)
    writer.close()
    return path


def test_recording_recovers_altered_constants(tmp_path, monkeypatch):
    bag = write_force_bag(tmp_path / 'bag', monkeypatch)
    recorded = coefficients_from_bag(bag)
    assert recorded.total == 2000
    slow = [n for r, n in recorded.dropped.items() if r.startswith('speed below')][0]
    # |v'| < 0.1 * 2 pi = 0.63: only at the first stroke reversal (v_x' = 0.45 there)
    assert 0 < slow < 40
    assert recorded.used == recorded.total - sum(recorded.dropped.values())
    assert recorded.dropped['before the first rig/parameters event'] == 0
    result = calibrate(CoefficientProblem(recorded.data), PAPER, ('c_l_i', 'c_d_pi2_hr'))
    for name, truth in (('c_l_i', 4.5), ('c_d_pi2_hr', 2.0)):
        se = result.standard_errors[name]
        assert abs(getattr(result.constants, name) - truth) < 3 * se, (name, se)
        assert se < 0.02 * truth


def test_calibrate_recording_command(tmp_path, monkeypatch, capsys):
    bag = write_force_bag(tmp_path / 'bag', monkeypatch, seed=1)
    code = cli.main(['calibrate', 'recording', str(bag), '--free', 'c_l_i,c_d_pi2_hr',
                     '--out', str(tmp_path / 'out'), '--json', '--no-progress'])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)
    assert doc['samples_used'] > 1900 and 'samples used' in err
    assert abs(doc['constants']['c_l_i'] - 4.5) < 3 * doc['standard_errors']['c_l_i']


def test_bag_without_forces_is_one_line(tmp_path, monkeypatch, capsys):
    bag = write_force_bag(tmp_path / 'bag', monkeypatch, forces=False)
    code = cli.main(['calibrate', 'recording', str(bag), '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert code == 2 and 'no forces' in err and len(err.strip().splitlines()) == 1
