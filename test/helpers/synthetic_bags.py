"""Helpers for the record / replay / analyze tests: synthetic rig bags and bag comparisons.

A synthetic bag holds what the rig publishes (odom and rig/parameters, CDR-serialized by
rclpy), with the motion integrated by scipy's solve_ivp at tight tolerance
(integrate.reference_run),
independently of the rig node and of the return map the analysis compares with.
"""
import numpy as np

from flapping_ros.bag.metadata import TopicInfo
from flapping_ros.bag.writer import BagWriter
from flapping_ros.model.constants import PAPER
from flapping_ros.model.dynamics import heave_position, heave_velocity
from flapping_ros.model.integrate import reference_run
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.ros.message_definitions import message_definition

EPOCH_NS = 1_700_000_000_000_000_000
RIG = RigDimensions()
RELIABLE = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
            'durability': 'volatile', 'deadline': {'sec': 9223372036, 'nsec': 854775807},
            'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
            'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
            'avoid_ros_namespace_conventions': False}
LATCHED = dict(RELIABLE, durability='transient_local')


def rig_parameters(re_f, amplitude, mass, rig=RIG, constants=PAPER):
    """The complete parameter set the rig publishes on rig/parameters."""
    return dict(re_f=float(re_f), amplitude=float(amplitude), mass=float(mass),
                chord=rig.chord, span=rig.span, frequency=rig.frequency, density=rig.density,
                dt=0.001, initial_speed=0.01, real_time_factor=20.0, **constants.as_dict())


def synthetic_motion(schedule, mass=1.0, amplitude=1.0, v0=0.01, dt=0.02):
    """solve_ivp motion through ``schedule`` = [(re_f, t'_start, t'_end[, 'reset']), ...].

    Contiguous segments; one marked 'reset' restarts from x' = 0, v_x' = v0 as the rig's
    ~/reset does. Returns t', x', v_x' sampled every ``dt`` periods (end points included).
    """
    ts, xs, vs = [], [], []
    x0, initial = 0.0, v0
    for i, (re_f, start, end, *reset) in enumerate(schedule):
        if reset:
            x0, v0 = 0.0, initial
        n = int(round((end - start) / dt))
        t_eval = np.append(start + dt * np.arange(n), end)
        run = reference_run(mass, amplitude, re_f, end, v0=v0, x0=x0, t0=start, t_eval=t_eval)
        keep = len(run.t) if i == len(schedule) - 1 else -1
        ts.append(run.t[:keep])
        xs.append(run.y[0][:keep])
        vs.append(run.y[1][:keep])
        x0, v0 = run.y[0][-1], run.y[1][-1]
    return np.concatenate(ts), np.concatenate(xs), np.concatenate(vs)


def _odom_message(t_s, x, z, vx, vz):
    from nav_msgs.msg import Odometry
    message = Odometry()
    message.header.frame_id = 'odom'
    message.child_frame_id = 'plate'
    ns = int(round(t_s * 1e9))
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    message.pose.pose.position.x = float(x)
    message.pose.pose.position.z = float(z)
    message.pose.pose.orientation.w = 1.0
    message.twist.twist.linear.x = float(vx)
    message.twist.twist.linear.z = float(vz)
    return message, ns


def _parameter_event(t_s, values):
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    event = ParameterEvent(node='/flapping_sim')
    ns = int(round(t_s * 1e9))
    event.stamp.sec, event.stamp.nanosec = divmod(ns, 1_000_000_000)
    for name, value in values.items():
        event.new_parameters.append(Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))))
    return event, ns


def write_synthetic_bag(path, schedule, mass=1.0, amplitude=1.0, namespace='', rig=RIG,
                        dt=0.02, close=True, keep=None):
    """A bag like the recorder writes of the rig run through ``schedule`` (see synthetic_motion).

    ``keep(t') -> bool array`` selects the samples published (a rig that cannot keep up).
    Returns (BagWriter, t', x', v_x'); with close=False the writer is left open (no summary),
    as if the recorder had been killed after its last flush.
    """
    from rclpy.serialization import serialize_message

    t, x, v = synthetic_motion(schedule, mass, amplitude, dt=dt)
    if keep is not None:
        mask = keep(t)
        t, x, v = t[mask], x[mask], v[mask]
    writer = BagWriter(path)
    odom_topic, params_topic = f'{namespace}/odom', f'{namespace}/rig/parameters'
    for name, type_name, qos in ((odom_topic, 'nav_msgs/msg/Odometry', RELIABLE),
                                 (params_topic, 'rcl_interfaces/msg/ParameterEvent', LATCHED)):
        encoding, text = message_definition(type_name)
        writer.add_topic(TopicInfo(name, type_name, [qos], '', encoding, text))
    events = [(entry[1] / rig.frequency, rig_parameters(entry[0], amplitude, mass, rig))
              for entry in schedule]
    next_event = 0
    f, chord = rig.frequency, rig.chord
    z = heave_position(t, amplitude) * chord
    vz = heave_velocity(t, amplitude) * chord * f
    for i in range(len(t)):
        t_s = t[i] / f
        while next_event < len(events) and events[next_event][0] <= t_s + 1e-12:
            event, ns = _parameter_event(*events[next_event])
            writer.write(params_topic, serialize_message(event), EPOCH_NS + ns, EPOCH_NS + ns)
            next_event += 1
        message, ns = _odom_message(t_s, x[i] * chord, z[i], v[i] * chord * f, vz[i])
        writer.write(odom_topic, serialize_message(message), EPOCH_NS + ns, EPOCH_NS + ns)
    if close:
        writer.close()
    else:
        writer.flush()
    return writer, t, x, v
