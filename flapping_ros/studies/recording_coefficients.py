"""C_L and C_D per sample of a recording, for ``flapping-ros calibrate recording BAG``.

Works on a bag from ``flapping-ros record`` and on any bag with the rig's topics and types:
``odom`` (nav_msgs/Odometry: x forward, z heave, SI), ``wrench/lift`` and ``wrench/drag``
(geometry_msgs/WrenchStamped, force x and z [N] for the whole span) and ``rig/parameters``
(rcl_interfaces/ParameterEvent with re_f, amplitude, chord, span, frequency, density). The bag
is read with :mod:`flapping_ros.bag.reader` and :mod:`flapping_ros.bag.cdr` (read-only).

Per sample, with v = (v_x, v_z) the plate's velocity in still fluid (eq. 2.3):

* alpha = arctan(|v_z| / |v_x|) in [0, 90 deg] (lift odd, drag even in alpha);
* Re = Re_f |v'| / A with v' = v / (l f) (paper section 2.2);
* lift L = 1/2 rho l s |v| C_L (v_z, -v_x) and drag D = -1/2 rho l s |v| C_D v, so
  C_L(|alpha|) = sign(v_x v_z) L.(v_z, -v_x) / (1/2 rho l s |v|^3) and
  C_D = -D.v / (1/2 rho l s |v|^3).

Only samples where the quasi-steady model applies are used; the others are counted by reason:
before the first rig/parameters event (plate unknown), no lift and drag message with the same
stamp, Re outside [10, 1e5] (the range the paper's eq. 2.4 is written for), and speed below
:data:`MIN_SPEED_FRACTION` of the peak heave speed 2 pi a f (around stroke reversal, where the
attack angle swings through 180 deg within a fraction of a period: unsteady, and force noise
is amplified by 1/|v|^3 there).

Weights: a force sensor's noise is about the same in newtons for every sample, so the noise of
C_L and C_D is sigma_F / (1/2 rho l s |v|^2) (the noise of one force component projected on the
lift or drag direction), largest where the plate is slow. When the rig/parameters of every
used sample state the sensor's noise (``force_noise_std`` > 0 [N], as the simulated rig
publishes it), the coefficients get these sigmas and the fit weights them (absolute sigmas);
otherwise every sample weighs the same and the standard errors come from the residual variance
(which understates them when the plate's speed varies much).
"""
import dataclasses
import math

import numpy as np

from flapping_ros.studies.calibration_data import CoefficientData
from flapping_ros.util.errors import FlappingInputError

WRENCH_TYPE = 'geometry_msgs/msg/WrenchStamped'
LIFT_SUFFIX, DRAG_SUFFIX = 'wrench/lift', 'wrench/drag'
#: Quasi-steady range of the instantaneous Reynolds number (paper section 2.3).
RE_RANGE = (10.0, 1.0e5)
#: Samples slower than this fraction of the peak heave speed 2 pi a f are dropped.
MIN_SPEED_FRACTION = 0.1
NEEDED = ('re_f', 'amplitude', 'chord', 'span', 'frequency', 'density')


@dataclasses.dataclass
class RecordingCoefficients:
    data: CoefficientData
    used: int
    total: int
    dropped: dict       # reason -> count
    namespaces: list
    force_noise_std: 'float | None' = None   # [N] the sigmas come from, or None (unweighted)

    def report_lines(self):
        lines = [f'{self.used} of {self.total} samples used (quasi-steady): '
                 + ', '.join(self.namespaces)]
        if self.force_noise_std is not None:
            lines.append(f'weighted by the recorded force_noise_std (up to '
                         f'{self.force_noise_std:g} N) '
                         '(C_L, C_D sigmas = force_noise_std / (1/2 rho l s |v|^2))')
        lines += [f'dropped {count}: {reason}' for reason, count in self.dropped.items() if count]
        return lines


_VALUE_FIELDS = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value'}


def _parameter_value(item):
    """Scalar value of a decoded rcl_interfaces/Parameter (None for arrays / unset)."""
    field = _VALUE_FIELDS.get(item.get('value.type', 0))
    return None if field is None else item.get('value.' + field)


def _stamp_ns(decoded, prefix):
    return int(decoded[prefix + '.sec']) * 1_000_000_000 + int(decoded[prefix + '.nanosec'])


def coefficients_from_bag(path, min_speed_fraction=MIN_SPEED_FRACTION, re_range=RE_RANGE):
    """Measured C_L, C_D at (alpha, Re) from every rig in the bag at ``path``.

    Returns
    -------
    RecordingCoefficients
        Raises FlappingInputError (one line) for a bag without forces or parameters.
    """
    from flapping_ros.bag.cdr import compile_decoder
    from flapping_ros.bag.reader import open_bag
    from flapping_ros.recording.traces import find_rigs

    bag = open_bag(path)
    rigs = find_rigs(bag)
    wanted, decoders, namespaces = {}, {}, []
    for ns, (odom, params) in rigs.items():
        prefix = '' if ns == '/' else ns
        lift, drag = f'{prefix}/{LIFT_SUFFIX}', f'{prefix}/{DRAG_SUFFIX}'
        missing = [t for t in (lift, drag) if t not in bag.topics
                   or bag.topics[t].type != WRENCH_TYPE]
        if missing:
            raise FlappingInputError(
                f'{bag.mcap_path}: no forces for rig {ns!r} ({", ".join(missing)} of type '
                f'{WRENCH_TYPE} missing); record the wrench topics too')
        for topic, kind in ((odom, 'odom'), (params, 'params'), (lift, 'lift'), (drag, 'drag')):
            info = bag.topics[topic]
            if not info.definition:
                raise FlappingInputError(f'{bag.mcap_path}: topic {topic} has no message '
                                         'definition in the bag; it cannot be decoded')
            decoders[topic] = compile_decoder(info.type, info.definition)
            wanted[topic] = (kind, ns)
        namespaces.append(ns)
    odom = {ns: {} for ns in rigs}
    forces = {(ns, k): {} for ns in rigs for k in ('lift', 'drag')}
    events = {ns: [] for ns in rigs}
    for message in bag.messages(list(wanted), in_log_time_order=False):
        kind, ns = wanted[message.topic]
        try:
            d = decoders[message.topic](message.data)
        except ValueError as error:
            raise FlappingInputError(f'{bag.mcap_path}: a {message.topic} message does not '
                                     f'match its schema ({error}); the bag is damaged') from None
        if kind == 'odom':
            odom[ns][_stamp_ns(d, 'header.stamp')] = (d['twist.twist.linear.x'],
                                                      d['twist.twist.linear.z'])
        elif kind == 'params':
            values = {item['name']: _parameter_value(item)
                      for item in d['new_parameters'] + d['changed_parameters']}
            events[ns].append((_stamp_ns(d, 'stamp'), values))
        else:
            forces[(ns, kind)][_stamp_ns(d, 'header.stamp')] = (d['wrench.force.x'],
                                                                d['wrench.force.z'])
    reasons = {'before the first rig/parameters event': 0,
               'no lift and drag message with the same stamp': 0,
               f'Re outside [{re_range[0]:g}, {re_range[1]:g}]': 0,
               f'speed below {min_speed_fraction:g} of the peak heave speed 2 pi a f': 0}
    keys = list(reasons)
    columns = {k: [] for k in ('alpha', 're', 'c_l', 'c_d', 'sigma')}
    noise_levels = set()
    total = 0
    for ns in namespaces:
        stamps = np.array(sorted(odom[ns]), dtype=np.int64)
        total += stamps.size
        merged, history = {}, []
        for stamp, values in sorted(events[ns], key=lambda e: e[0]):
            merged = {**merged, **values}
            history.append((stamp, dict(merged)))
        if not stamps.size:
            continue
        event_stamps = np.array([s for s, _ in history], dtype=np.int64)
        which = np.searchsorted(event_stamps, stamps, side='right') - 1
        reasons[keys[0]] += int(np.sum(which < 0))
        for k in np.unique(which[which >= 0]):
            values = history[k][1]
            absent = [n for n in NEEDED if isinstance(values.get(n), bool)
                      or not isinstance(values.get(n), (int, float))]
            if absent:
                raise FlappingInputError(
                    f'{bag.mcap_path}: rig/parameters of {ns!r} lack {", ".join(absent)}; '
                    'C_L and C_D need the plate\'s size, the fluid and Re_f')
            pick = stamps[which == k]
            paired = [s for s in pick if s in forces[(ns, 'lift')] and s in forces[(ns, 'drag')]]
            reasons[keys[1]] += pick.size - len(paired)
            if not paired:
                continue
            v = np.array([odom[ns][s] for s in paired], dtype=float)
            lift = np.array([forces[(ns, 'lift')][s] for s in paired], dtype=float)
            drag = np.array([forces[(ns, 'drag')][s] for s in paired], dtype=float)
            chord, span, freq, rho = (float(values[n]) for n in ('chord', 'span', 'frequency',
                                                                 'density'))
            re_f, amplitude = float(values['re_f']), float(values['amplitude'])
            vx, vz = v[:, 0], v[:, 1]
            speed = np.hypot(vx, vz)
            re = re_f / amplitude * speed / (chord * freq)
            slow = speed < min_speed_fraction * 2 * math.pi * amplitude * chord * freq
            outside = ~slow & ((re < re_range[0]) | (re > re_range[1]))
            reasons[keys[3]] += int(slow.sum())
            reasons[keys[2]] += int(outside.sum())
            ok = ~slow & ~outside
            q = 0.5 * rho * chord * span * speed[ok] ** 3
            sign = np.where(vx[ok] * vz[ok] < 0, -1.0, 1.0)
            columns['c_l'].append(sign * (lift[ok, 0] * vz[ok] - lift[ok, 1] * vx[ok]) / q)
            columns['c_d'].append(-(drag[ok, 0] * vx[ok] + drag[ok, 1] * vz[ok]) / q)
            columns['alpha'].append(np.arctan2(np.abs(vz[ok]), np.abs(vx[ok])))
            columns['re'].append(re[ok])
            noise = values.get('force_noise_std')
            noise = (float(noise) if isinstance(noise, (int, float)) and not isinstance(
                noise, bool) and math.isfinite(noise) and noise > 0 else math.nan)
            noise_levels.add(noise)
            columns['sigma'].append(noise / (q / speed[ok]))
    data = {k: np.concatenate(v) if v else np.zeros(0) for k, v in columns.items()}
    used = int(data['alpha'].size)
    if used == 0:
        raise FlappingInputError(
            f'{bag.mcap_path}: no sample where the quasi-steady model applies ('
            + ', '.join(f'{k}: {n}' for k, n in reasons.items() if n) + ')')
    weighted = bool(np.all(np.isfinite(data['sigma'])))
    sigma = data['sigma'] if weighted else None
    coefficient_data = CoefficientData(data['alpha'], data['re'], data['c_l'], data['c_d'],
                                       sigma, sigma, str(path))
    stated = max(noise_levels) if weighted else None   # (several levels: the largest)
    return RecordingCoefficients(coefficient_data, used, total, reasons, namespaces, stated)
