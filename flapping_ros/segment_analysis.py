"""Offline St and tau' of a recorded rig, segment by segment, beside the model's predictions.

No ROS import: works on any machine with numpy/scipy and the bag (see bag_format, cdr_reader).

1. The rig's ``rig/parameters`` events (the complete parameter set, stamped with the simulation
   time it took effect) split the recording into segments of constant physics.
2. ``odom`` gives x, z and their velocities at the simulation's time stamps; they are made
   dimensionless with the segment's rig dimensions (t' = t f, x' = x/l, v' = v/(l f)).
3. The heave phase theta = 2 pi t' + phi comes from the data (z and v_z), so half strokes are
   found wherever the clock started; the half-stroke average U'_k = 2 (x'(b_{k+1}) - x'(b_k))
   uses x' at the boundaries from cubic Hermite interpolation of (x', v'). Half strokes, because
   the forcing depends on |v_y| only: the stroke-averaged motion has period 1/2 (return_map).
4. tau': a least-squares line through ln|U'_k| against t' over the first stretch of the segment
   in the linear regime |U'| < LINEAR_FRACTION * 4A (the paper's fit of the early exponential
   growth or decay, section 3; 1/slope, > 0 growth = stationary state unstable). In the linear
   regime the half-stroke averages grow exactly by the Floquet multiplier, so this estimates the
   same tau' as stability.tau_prime.
5. Terminal state: settled when the last half-stroke averages agree and a geometric
   extrapolation of their approach leaves less than SETTLE_TOLERANCE to go; then St = 2A/|U'|
   and Re_U = Re_f |U'|/A (paper section 3), or stationary when U' has decayed to nothing.
6. Predictions for the same M, A, Re_f and constants: stability.tau_prime and
   return_map.terminal_state started from the segment's own initial speed.
"""
import dataclasses
import math

import numpy as np

from .constants import CONSTANT_SPECS, AeroConstants
from .errors import FlappingInputError
from .rig import RigDimensions

ODOM_TYPE = 'nav_msgs/msg/Odometry'
PARAMETERS_TYPE = 'rcl_interfaces/msg/ParameterEvent'
ODOM_SUFFIX = 'odom'
PARAMETERS_SUFFIX = 'rig/parameters'
#: Parameters whose change starts a new segment (everything that changes the physics or the
#: conversion to dimensionless form; not real_time_factor or publishing rates).
PHYSICS_PARAMETERS = ('re_f', 'amplitude', 'mass', 'chord', 'span', 'frequency', 'density',
                      'dt') + tuple(CONSTANT_SPECS)
REQUIRED_PARAMETERS = ('re_f', 'amplitude', 'mass', 'chord', 'frequency')
#: Linear regime for the tau' fit: |U'| below this fraction of the mean heave speed 4A.
LINEAR_FRACTION = 0.02
#: Fewest half strokes in a tau' fit.
MIN_FIT_POINTS = 4
#: A flight state is settled when less than this relative change in U' is left.
SETTLE_TOLERANCE = 1e-3
#: Relative change per half stroke below which a flight state counts as settled whatever the
#: trend (sampling and interpolation noise is of this order; even a slow approach with
#: multiplier 0.99 per half stroke would leave less than SETTLE_TOLERANCE to go).
NOISE_FLOOR = 1e-5
#: Half strokes compared to decide whether the state settled.
SETTLE_WINDOW = 8
#: Stationary: |U'| below this fraction of the mean heave speed 4A and not growing (the plate
#: flaps in place; a decaying speed this small only keeps decaying, exponentially).
STATIONARY_FRACTION = 1e-4
#: Largest gap between samples [periods] across which x' is interpolated (cubic Hermite in x'
#: and v_x': the error of U' grows like gap^4, ~0.05 % at 0.2 periods in flight).
MAX_GAP = 0.2


# --- the recording ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ParameterSet:
    """The rig's effective parameters from one rig/parameters event."""

    stamp: float          # simulation time [s] at which they took effect
    values: dict          # every parameter received, name -> value

    def physics_key(self):
        return tuple(self.values.get(name) for name in PHYSICS_PARAMETERS)

    @property
    def re_f(self):
        return float(self.values['re_f'])

    @property
    def amplitude(self):
        return float(self.values['amplitude'])

    @property
    def mass(self):
        return float(self.values['mass'])

    def rig(self):
        """The RigDimensions (chord, span, frequency, density) in force."""
        keys = ('chord', 'span', 'frequency', 'density')
        return RigDimensions(**{k: float(self.values[k]) for k in keys if k in self.values})

    def constants(self):
        """The nine aerodynamic constants in force (paper defaults for any not recorded)."""
        return AeroConstants.from_mapping(
            {k: float(self.values[k]) for k in CONSTANT_SPECS if k in self.values},
            source='rig/parameters')


@dataclasses.dataclass
class RigTrace:
    """One rig's motion and parameter history from a bag (SI units, simulation time)."""

    namespace: str
    time: np.ndarray      # [s]
    x: np.ndarray         # forward position [m]
    z: np.ndarray         # heave position [m]
    vx: np.ndarray        # [m/s]
    vz: np.ndarray        # [m/s]
    parameters: list      # ParameterSet, by stamp


def _parameter_value(item):
    """The Python value of a decoded rcl_interfaces/Parameter (flat dict)."""
    kind = item.get('value.type', 0)
    field = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
             5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
             8: 'double_array_value', 9: 'string_array_value'}.get(kind)
    return None if field is None else item.get('value.' + field)


def _stamp(message, prefix):
    return message[prefix + '.sec'] + message[prefix + '.nanosec'] * 1e-9


def find_rigs(bag):
    """Namespaces of the rigs in a bag: {namespace: (odom topic, parameters topic)}."""
    def namespace(name, suffix):
        return name[:-len(suffix)].rstrip('/') or '/'

    odoms = {namespace(t.name, ODOM_SUFFIX): t.name for t in bag.topics.values()
             if t.type == ODOM_TYPE and t.name.endswith('/' + ODOM_SUFFIX)}
    params = {namespace(t.name, PARAMETERS_SUFFIX): t.name for t in bag.topics.values()
              if t.type == PARAMETERS_TYPE and t.name.endswith('/' + PARAMETERS_SUFFIX)}
    where = bag.mcap_path
    if not odoms:
        listed = ', '.join(f'{t.name} [{t.type}]' for t in bag.topics.values()) or 'none'
        raise FlappingInputError(
            f'{where}: no rig topics (no {ODOM_TYPE} "odom" topic; topics: {listed}); record '
            'the rig with `flapping-ros record`')
    rigs = {ns: (odom, params[ns]) for ns, odom in odoms.items() if ns in params}
    if not rigs:
        raise FlappingInputError(
            f'{where}: has {", ".join(odoms.values())} but no rig/parameters topic, so M, A '
            'and Re_f are unknown; record with the default topics of `flapping-ros record`')
    return rigs


def read_rig_traces(bag, progress=None):
    """Decode the odom and rig/parameters messages of every rig in ``bag`` into RigTraces."""
    from .cdr_reader import compile_decoder

    rigs = find_rigs(bag)
    decoders = {}
    wanted = {}
    for namespace, (odom, params) in rigs.items():
        for topic in (odom, params):
            info = bag.topics[topic]
            if not info.definition:
                raise FlappingInputError(f'{bag.mcap_path}: topic {topic} has no message '
                                         'definition in the bag; it cannot be decoded')
            decoders[topic] = compile_decoder(info.type, info.definition)
        wanted[odom] = ('odom', namespace)
        wanted[params] = ('params', namespace)
    samples = {ns: [] for ns in rigs}
    events = {ns: [] for ns in rigs}
    total = sum(bag.topics[t].message_count for t in wanted) or 1
    done = 0
    for message in bag.messages(list(wanted), in_log_time_order=False):
        kind, namespace = wanted[message.topic]
        try:
            decoded = decoders[message.topic](message.data)
        except ValueError as error:
            raise FlappingInputError(
                f'{bag.mcap_path}: a {message.topic} message does not match its schema '
                f'({error}); the bag is damaged') from None
        if kind == 'odom':
            samples[namespace].append((
                _stamp(decoded, 'header.stamp'), decoded['pose.pose.position.x'],
                decoded['pose.pose.position.z'], decoded['twist.twist.linear.x'],
                decoded['twist.twist.linear.z']))
        else:
            values = {}
            for item in decoded['new_parameters'] + decoded['changed_parameters']:
                values[item['name']] = _parameter_value(item)
            events[namespace].append((_stamp(decoded, 'stamp'), values))
        done += 1
        if progress is not None and done % 20000 == 0:
            progress(f'decoded {done} of {total} rig messages')
    traces = []
    for namespace in rigs:
        data = np.array(sorted(samples[namespace]), dtype=float).reshape(-1, 5)
        if len(data):
            keep = np.concatenate([[True], np.diff(data[:, 0]) > 0])
            data = data[keep]
        parameters, merged = [], {}
        for stamp, values in sorted(events[namespace], key=lambda e: e[0]):
            merged = {**merged, **values}
            parameters.append(ParameterSet(stamp, dict(merged)))
        traces.append(RigTrace(namespace, *data.T, parameters))
    return traces


# --- segments -------------------------------------------------------------------------------
@dataclasses.dataclass
class Segment:
    """A stretch of the recording with constant physics (sample index range [start, stop))."""

    index: int
    parameters: ParameterSet
    t_start: float        # [s] simulation time
    t_end: float          # [s]
    start: int
    stop: int
    cause: str = 'start'  # what began it: 'start', 'parameters' (a change) or 'reset'


def split_segments(trace):
    """Segments of constant physical parameters.

    A new segment begins where an event changes a physical parameter, or where an event
    repeats the complete parameter set unchanged: the rig publishes its parameters only when
    something takes effect, and with nothing changed that is a reset (~/reset: x' = 0,
    v_x' = initial_speed at a stroke start). Events that change only pacing or output
    (real_time_factor, rates, initial_speed before a reset) continue the segment.
    """
    if not trace.parameters:
        raise FlappingInputError(
            f'rig {trace.namespace}: no rig/parameters message was recorded, so M, A and '
            'Re_f are unknown; start the recorder before (or with) the rig')
    for name in REQUIRED_PARAMETERS:
        if name not in trace.parameters[0].values:
            raise FlappingInputError(
                f'rig {trace.namespace}: rig/parameters lacks {name!r}; the bag was not '
                'recorded from the flapping_ros rig')
    changes, causes = [], []
    previous = None
    for event in trace.parameters:
        if previous is None:
            changes.append(event)
            causes.append('start')
        elif event.physics_key() != previous.physics_key():
            changes.append(event)
            causes.append('parameters')
        elif event.values == previous.values and event.stamp > previous.stamp:
            changes.append(event)
            causes.append('reset')
        previous = event
    segments = []
    end_time = trace.time[-1] if len(trace.time) else changes[-1].stamp
    for i, event in enumerate(changes):
        t_end = changes[i + 1].stamp if i + 1 < len(changes) else end_time
        start = int(np.searchsorted(trace.time, event.stamp, side='left'))
        stop = int(np.searchsorted(trace.time, t_end, side='left')) if i + 1 < len(changes) \
            else len(trace.time)
        segments.append(Segment(len(segments) + 1, event, event.stamp, t_end, start, stop,
                                causes[i]))
    return segments


# --- half-stroke averages -----------------------------------------------------------------------
@dataclasses.dataclass
class HalfStrokes:
    """Half-stroke averages of one segment (dimensionless)."""

    boundaries: np.ndarray   # t' of the half-stroke boundaries (theta = k pi)
    mean_speed: np.ndarray   # U'_k between boundaries k and k+1 (NaN across data gaps)
    speed_at_start: np.ndarray  # v_x' at each boundary
    phase_offset: float      # phi [rad]

    @property
    def midpoints(self):
        return 0.5 * (self.boundaries[1:] + self.boundaries[:-1])


def heave_phase_offset(t, y, vy):
    """phi of y' = A sin(2 pi t' + phi) from samples of y' and v_y' (circular mean) [rad]."""
    theta = np.arctan2(2.0 * np.pi * y, vy)
    residual = np.exp(1j * (theta - 2.0 * np.pi * t))
    if not len(t) or abs(residual.mean()) < 0.5:
        return 0.0
    return float(np.angle(residual.mean()))


def hermite(t, x, v, at):
    """x(at) by cubic Hermite interpolation of samples (t, x, dx/dt = v); NaN outside/gaps."""
    at = np.asarray(at, dtype=float)
    i = np.clip(np.searchsorted(t, at, side='right') - 1, 0, max(len(t) - 2, 0))
    if len(t) < 2:
        return np.full(at.shape, np.nan), np.full(at.shape, np.nan)
    h = t[i + 1] - t[i]
    s = (at - t[i]) / h
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    value = h00 * x[i] + h10 * h * v[i] + h01 * x[i + 1] + h11 * h * v[i + 1]
    speed = (1 - s) * v[i] + s * v[i + 1]
    bad = (at < t[0]) | (at > t[-1]) | (h > MAX_GAP) | (s < 0) | (s > 1)
    value[bad] = np.nan
    speed[bad] = np.nan
    return value, speed


def half_stroke_averages(t, x, v, y, vy, t_from=None):
    """Half strokes fully inside the samples (and after ``t_from``), all dimensionless."""
    phi = heave_phase_offset(t, y, vy)
    if len(t) < 2:
        return HalfStrokes(np.array([]), np.array([]), np.array([]), phi)
    lower = t[0] if t_from is None else max(t[0], t_from)
    k0 = math.ceil((2.0 * lower + phi / np.pi) - 1e-9)
    k1 = math.floor((2.0 * t[-1] + phi / np.pi) + 1e-9)
    if k1 <= k0:
        return HalfStrokes(np.array([]), np.array([]), np.array([]), phi)
    k = np.arange(k0, k1 + 1)
    boundaries = (k * np.pi - phi) / (2.0 * np.pi)
    position, speed = hermite(t, x, v, boundaries)
    mean = np.diff(position) / np.diff(boundaries)
    return HalfStrokes(boundaries, mean, speed, phi)


# --- tau' and the terminal state ----------------------------------------------------------------
@dataclasses.dataclass
class GrowthFit:
    """tau' from ln|U'_k| = a + t'_k / tau' over a window of half strokes."""

    tau_prime: float | None
    t_from: float | None = None
    t_to: float | None = None
    points: int = 0
    intercept: float | None = None
    rms_residual: float | None = None
    note: str = ''


def fit_growth_time(midpoints, mean_speed, amplitude, floor=1e-12):
    """The paper's tau' fit over the first run of half strokes in the linear regime."""
    limit = LINEAR_FRACTION * 4.0 * amplitude
    speed = np.abs(mean_speed)
    usable = np.isfinite(speed) & (speed < limit) & (speed > floor)
    if not usable.any():
        if np.nanmin(speed, initial=np.inf) >= limit:
            return GrowthFit(None, note=f"no tau': |U'| never below {limit:.3g} (the linear "
                             "regime of departures from rest); the segment starts in flight")
        return GrowthFit(None, note="no tau': no usable half strokes")
    first = int(np.argmax(usable))
    last = first
    while last + 1 < len(usable) and usable[last + 1]:
        last += 1
    count = last - first + 1
    if count < MIN_FIT_POINTS:
        return GrowthFit(None, note=f"no tau': only {count} half strokes in the linear regime "
                         f"(|U'| < {limit:.3g}), {MIN_FIT_POINTS} needed")
    tt = midpoints[first:last + 1]
    ln = np.log(speed[first:last + 1])
    slope, intercept = np.polyfit(tt, ln, 1)
    residual = float(np.sqrt(np.mean((ln - (intercept + slope * tt)) ** 2)))
    tau = math.inf if slope == 0 else 1.0 / slope
    return GrowthFit(tau, float(tt[0]), float(tt[-1]), count, float(intercept), residual,
                     note='growth (stationary state unstable)' if slope > 0 else
                     'decay (stationary state stable)')


@dataclasses.dataclass
class Terminal:
    """The state at the end of a segment."""

    state: str                 # 'flight', 'stationary' or 'not settled'
    settled: bool
    mean_speed: float | None   # U' over the last stroke (|.|)
    strouhal: float | None     # 2A/U' (inf when stationary)
    re_u: float | None         # Re_f U'/A
    note: str = ''


def terminal_state_of(mean_speed, amplitude, re_f, strokes):
    """Whether and where the segment settled, from its last half-stroke averages.

    Flight is settled when the last SETTLE_WINDOW averages agree to NOISE_FLOOR; or, if they
    still move in one direction, when a geometric extrapolation of their approach (ratio of
    successive changes from a log-linear fit) leaves less than SETTLE_TOLERANCE to go; or, if
    they scatter without a trend (sampling noise), when they agree to 2 SETTLE_TOLERANCE.
    """
    finite = np.isfinite(mean_speed)
    speed = np.abs(mean_speed[finite])
    if len(speed) < SETTLE_WINDOW:
        gaps = int((~finite).sum())
        why = f' ({gaps} others span gaps > {MAX_GAP:g} periods in the samples)' if gaps else ''
        return Terminal('not settled', False, None, None, None,
                        f'not settled: only {len(speed)} complete half strokes recorded{why}; '
                        f'{SETTLE_WINDOW} needed to judge')
    last = speed[-SETTLE_WINDOW:]
    current = float(last[-2:].mean())
    if current < STATIONARY_FRACTION * 4.0 * amplitude:
        if last[-1] <= last[0]:
            return Terminal('stationary', True, 0.0, math.inf, 0.0,
                            f"stationary: |U'| = {current:.2g}, decaying")
        return Terminal('not settled', False, current, None, None,
                        f"not settled: |U'| = {current:.2g}, still growing from rest "
                        '(taking off)')
    steps = np.diff(last)
    spread = float((last.max() - last.min()) / current)
    monotone = bool(np.all(steps > 0) or np.all(steps < 0))
    if spread < NOISE_FLOOR:
        settled = True
    elif monotone:
        ratio = math.exp(np.polyfit(np.arange(len(steps)), np.log(np.abs(steps)), 1)[0])
        remaining = abs(steps[-1]) * ratio / (1.0 - ratio) if ratio < 1.0 else math.inf
        settled = spread < 10 * SETTLE_TOLERANCE and remaining / current < SETTLE_TOLERANCE
    else:
        settled = spread < 2 * SETTLE_TOLERANCE
    if settled:
        return Terminal('flight', True, current, 2.0 * amplitude / current,
                        re_f * current / amplitude, 'settled')
    rate = 2.0 * abs(float(np.mean(steps[-2:]))) / current
    return Terminal('not settled', False, current, 2.0 * amplitude / current,
                    re_f * current / amplitude,
                    f"not settled: U' still changing by {100 * rate:.2g}% per stroke at the "
                    f'end (after {strokes:.0f} strokes); St shown is the last value')


# --- one segment, with the model's predictions -------------------------------------------------
@dataclasses.dataclass
class SegmentResult:
    """Everything the analysis says about one segment (dimensionless unless stated)."""

    rig: str
    index: int
    cause: str                # 'start', 'parameters' (a change took effect) or 'reset'
    t_start: float            # t' at the start
    t_end: float
    time_start_s: float       # simulation time [s]
    time_end_s: float
    re_f: float
    amplitude: float
    mass: float
    half_strokes: int
    initial_speed: float | None   # |v_x'| at the first half-stroke boundary
    tau_fit: float | None
    tau_fit_from: float | None
    tau_fit_to: float | None
    tau_fit_points: int
    tau_fit_rms: float | None
    tau_note: str
    tau_model: float
    state: str
    settled: bool
    mean_speed: float | None
    strouhal: float | None
    re_u: float | None
    settle_note: str
    model_state: str
    model_strouhal: float | None
    model_re_u: float | None
    model_mean_speed: float | None

    @property
    def strouhal_error(self):
        """Relative difference of measured and predicted St (None if not comparable)."""
        if not (self.settled and self.state == 'flight' and self.model_strouhal
                and math.isfinite(self.model_strouhal)):
            return None
        return self.strouhal / self.model_strouhal - 1.0

    def as_dict(self):
        data = dataclasses.asdict(self)
        data['strouhal_error'] = self.strouhal_error
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in data.items()}


def predict(parameters, initial_speed):
    """(tau', terminal state) of the model for a segment's parameters and initial speed."""
    from .return_map import terminal_state
    from .stability import tau_prime

    c = parameters.constants()
    m, a, r = parameters.mass, parameters.amplitude, parameters.re_f
    tau = float(tau_prime(m, a, r, c))
    v0 = max(abs(initial_speed), 1e-200) if initial_speed is not None and \
        math.isfinite(initial_speed) else 0.01
    return tau, terminal_state(m, a, r, c, v0=v0)


@dataclasses.dataclass
class SegmentData:
    """A segment's dimensionless samples and half strokes (for figures)."""

    result: SegmentResult
    t: np.ndarray
    vx: np.ndarray
    strokes: HalfStrokes
    fit: GrowthFit
    constants: AeroConstants


def analyze_segment(trace, segment, t_origin=0.0):
    """Analyse one segment; returns SegmentData (its .result is the table row)."""
    p = segment.parameters
    rig = p.rig()
    f, chord = rig.frequency, rig.chord
    sl = slice(segment.start, segment.stop)
    t = trace.time[sl] * f
    x = trace.x[sl] / chord
    y = trace.z[sl] / chord
    vx = trace.vx[sl] / (chord * f)
    vy = trace.vz[sl] / (chord * f)
    strokes = half_stroke_averages(t, x, vx, y, vy, t_from=segment.t_start * f)
    a, m, r = p.amplitude, p.mass, p.re_f
    # Below this U' is rounding of x' (whose magnitude sets the precision of differences).
    floor = 1e-12 * max(1.0, float(np.nanmax(np.abs(x), initial=1.0)))
    fit = fit_growth_time(strokes.midpoints, strokes.mean_speed, a, floor)
    duration = (segment.t_end - segment.t_start) * f
    end = terminal_state_of(strokes.mean_speed, a, r, duration)
    if len(strokes.speed_at_start) and np.isfinite(strokes.speed_at_start[0]):
        start_speed = float(strokes.speed_at_start[0])
    else:
        start_speed = float(vx[0]) if len(vx) else None
    tau_model, model = predict(p, start_speed)
    branch = model.branch
    result = SegmentResult(
        rig=trace.namespace, index=segment.index, cause=segment.cause,
        t_start=segment.t_start * f, t_end=segment.t_end * f,
        time_start_s=segment.t_start, time_end_s=segment.t_end,
        re_f=r, amplitude=a, mass=m, half_strokes=int(np.isfinite(strokes.mean_speed).sum()),
        initial_speed=None if start_speed is None else abs(start_speed),
        tau_fit=fit.tau_prime, tau_fit_from=fit.t_from, tau_fit_to=fit.t_to,
        tau_fit_points=fit.points, tau_fit_rms=fit.rms_residual, tau_note=fit.note,
        tau_model=tau_model,
        state=end.state, settled=end.settled, mean_speed=end.mean_speed,
        strouhal=end.strouhal, re_u=end.re_u, settle_note=end.note,
        model_state='stationary' if branch is None else 'flight',
        model_strouhal=math.inf if branch is None else branch.strouhal,
        model_re_u=0.0 if branch is None else branch.re_u,
        model_mean_speed=0.0 if branch is None else branch.mean_speed)
    return SegmentData(result, t, vx, strokes, fit, p.constants())


@dataclasses.dataclass
class Analysis:
    """The analysis of a whole bag."""

    bag: dict                  # BagReader.summary()
    warnings: list
    segments: list             # SegmentData, rig by rig, in time order
    traces: list               # RigTrace

    @property
    def results(self):
        return [s.result for s in self.segments]


def analyze_bag(path, progress=None):
    """Read a bag and analyse every segment of every rig in it."""
    from .bag_format import BagReader

    bag = BagReader(path)
    if progress is not None:
        progress(f'reading {bag.mcap_path} ({bag.message_count} messages)')
    traces = read_rig_traces(bag, progress)
    segments = []
    for trace in traces:
        if len(trace.time) == 0:
            raise FlappingInputError(
                f'{bag.mcap_path}: rig {trace.namespace} has no odom messages; '
                'record while the rig runs')
        parts = split_segments(trace)
        for i, segment in enumerate(parts):
            if progress is not None:
                progress(f'rig {trace.namespace}: segment {i + 1} of {len(parts)} '
                         f'(Re_f = {segment.parameters.re_f:g}): fit and model prediction')
            segments.append(analyze_segment(trace, segment))
    return Analysis(bag.summary(), list(bag.warnings), segments, traces)


__all__ = ['Analysis', 'GrowthFit', 'HalfStrokes', 'ParameterSet', 'RigTrace', 'Segment',
           'SegmentResult', 'analyze_bag', 'analyze_segment', 'find_rigs',
           'fit_growth_time', 'half_stroke_averages', 'heave_phase_offset', 'hermite',
           'predict', 'read_rig_traces', 'split_segments', 'terminal_state_of']
