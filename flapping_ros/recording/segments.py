"""Offline St and tau' of a recorded rig, segment by segment, beside the model's predictions.

No ROS import: works on any machine with numpy/scipy and the bag (see bag_format, cdr_reader).

0. The recording is split into runs (one start of one rig, one publisher: run_split,
   rig_traces); each run is analysed on its own.
1. The rig's ``rig/parameters`` events (the complete parameter set, stamped with the simulation
   time it took effect; events at one stamp are one combination) split a run into segments of
   constant physics, each from its first recorded sample.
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
   Not settled: no St (the last value as last_strouhal). Below the samples per stroke the
   method needs (sampling: derived from the Hermite error bound) there is no St or tau', and a
   half stroke whose boundary falls in a longer sample interval is left out, not bridged.
6. Predictions for the same M, A, Re_f and constants: stability.tau_prime and
   return_map.terminal_state started from the segment's own initial speed.
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.constants import CONSTANT_SPECS, AeroConstants
from flapping_ros.recording.sampling import (
    GAP_TOLERANCE,
    judge_sampling,
    nominal_samples_per_stroke,
    surge_ratios,
)
from flapping_ros.recording.traces import ParameterSet, RigTrace, find_rigs, read_rig_traces
from flapping_ros.util.errors import FlappingInputError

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
#: Default largest sample interval [periods] at a half-stroke boundary (5 samples per stroke,
#: sampling.NYQUIST_MINIMUM); each segment uses 1 / the minimum its physics needs (sampling).
MAX_GAP = 0.2
#: The last SETTLE_WINDOW measured half strokes must lie within this many of the segment's last.
END_WINDOW = 2 * 8


# --- the recording: flapping_ros.recording.traces (runs: flapping_ros.recording.runs) ---


# --- segments -------------------------------------------------------------------------------
@dataclasses.dataclass
class Segment:
    """A stretch of the recording with constant physics (sample index range [start, stop))."""

    index: int
    parameters: ParameterSet
    t_start: float        # [s] simulation time: the later of the change and the first sample
    t_end: float          # [s]
    start: int
    stop: int
    cause: str = 'start'  # what began it: 'start', 'parameters' (a change) or 'reset'
    took_effect: float | None = None   # [s] when the parameters took effect (event stamp)
    start_recorded: bool = True        # the recording holds the segment from its beginning


def split_segments(trace):
    """Segments of constant physical parameters.

    A new segment begins where an event changes a physical parameter, or where an event
    repeats the complete parameter set unchanged: the rig publishes its parameters only when
    something takes effect, and with nothing changed that is a reset (~/reset: x' = 0,
    v_x' = initial_speed at a stroke start). Events that change only pacing or output
    (real_time_factor, rates, initial_speed before a reset) continue the segment. Events at one
    stamp are one combination (rig_traces merges them). A segment starts at the first recorded
    sample if the recording began later (a late-joining recorder); segments without samples
    are left out.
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
    time = trace.time
    end_time = time[-1] if len(time) else changes[-1].stamp
    for i, event in enumerate(changes):
        last = i + 1 == len(changes)
        t_end = end_time if last else changes[i + 1].stamp
        start = int(np.searchsorted(time, event.stamp, side='left'))
        stop = len(time) if last else int(np.searchsorted(time, t_end, side='left'))
        if stop - start < 2:
            continue
        t_start = max(event.stamp, float(time[start]))
        t_end = min(t_end, float(time[stop - 1])) if last else t_end
        # Recorded from its beginning: a sample before the change, or the first one within
        # one and a half sample intervals of it (the publish grid need not hit the stamp).
        recorded = start > 0 or (time[start] - event.stamp
                                 <= 1.5 * (time[start + 1] - time[start]))
        segments.append(Segment(len(segments) + 1, event, t_start, t_end, start, stop,
                                causes[i], event.stamp, bool(recorded)))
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

    @property
    def unmeasured(self):
        """Half strokes left out because a boundary fell in too long a sample interval."""
        return int((~np.isfinite(self.mean_speed)).sum())


def heave_phase_offset(t, y, vy):
    """phi of y' = A sin(2 pi t' + phi) from samples of y' and v_y' (circular mean) [rad]."""
    theta = np.arctan2(2.0 * np.pi * y, vy)
    residual = np.exp(1j * (theta - 2.0 * np.pi * t))
    if not len(t) or abs(residual.mean()) < 0.5:
        return 0.0
    return float(np.angle(residual.mean()))


def hermite(t, x, v, at, max_gap=MAX_GAP):
    """x(at) by cubic Hermite interpolation of samples (t, x, dx/dt = v); NaN outside/gaps.

    An interval longer than ``max_gap`` (with the relative tolerance sampling.GAP_TOLERANCE,
    so a regular grid converted to t' in floating point never trips it) gives NaN.
    """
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
    bad = ((at < t[0]) | (at > t[-1]) | (h > max_gap * (1.0 + GAP_TOLERANCE)) | (s < 0)
           | (s > 1))
    value[bad] = np.nan
    speed[bad] = np.nan
    return value, speed


def half_stroke_averages(t, x, v, y, vy, t_from=None, max_gap=MAX_GAP):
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
    position, speed = hermite(t, x, v, boundaries, max_gap)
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
    """The state at the end of a segment.

    ``strouhal`` and ``re_u`` are given only for a settled state; a segment that did not settle
    keeps its last value as ``last_strouhal`` / ``last_re_u`` with ``change_per_stroke``.
    """

    state: str                 # 'flight', 'stationary', 'not settled' or 'undersampled'
    settled: bool
    mean_speed: float | None   # U' over the last stroke (|.|), settled only
    strouhal: float | None     # 2A/U' (inf when stationary), settled only
    re_u: float | None         # Re_f U'/A, settled only
    note: str = ''
    last_mean_speed: float | None = None   # the last |U'| measured, whatever the state
    last_strouhal: float | None = None
    last_re_u: float | None = None
    change_per_stroke: float | None = None  # relative change of U' per stroke at the end


def _unsettled(note, current=None, amplitude=None, re_f=None, rate=None):
    if current is None or not current > 0:
        return Terminal('not settled', False, None, None, None, note, current, None, None, rate)
    return Terminal('not settled', False, None, None, None, note, current,
                    2.0 * amplitude / current, re_f * current / amplitude, rate)


def terminal_state_of(mean_speed, amplitude, re_f, strokes):
    """Whether and where the segment settled, from its last half-stroke averages.

    Flight is settled when the last SETTLE_WINDOW averages agree to NOISE_FLOOR; or, if they
    still move in one direction, when a geometric extrapolation of their approach (ratio of
    successive changes from a log-linear fit) leaves less than SETTLE_TOLERANCE to go; or, if
    they scatter without a trend (sampling noise), when they agree to 2 SETTLE_TOLERANCE.
    The averages judged must be the segment's last: all SETTLE_WINDOW of them among its last
    END_WINDOW half strokes (holes in the samples leave half strokes unmeasured).
    """
    finite = np.isfinite(mean_speed)
    speed = np.abs(mean_speed[finite])
    if len(speed) < SETTLE_WINDOW:
        gaps = int((~finite).sum())
        why = f' ({gaps} others have a boundary in a hole of the samples)' if gaps else ''
        return _unsettled(f'not settled: only {len(speed)} complete half strokes recorded'
                          f'{why}; {SETTLE_WINDOW} needed to judge')
    tail = np.isfinite(mean_speed[-END_WINDOW:])
    if tail.sum() < SETTLE_WINDOW:
        return _unsettled(
            f'not judged: {int((~tail).sum())} of the last {len(tail)} half strokes have a '
            f'boundary in a hole of the samples; fewer than {SETTLE_WINDOW} measured at the end')
    last = speed[-SETTLE_WINDOW:]
    current = float(last[-2:].mean())
    steps = np.diff(last)
    rate = 2.0 * abs(float(np.mean(steps[-2:]))) / current if current > 0 else None
    if current < STATIONARY_FRACTION * 4.0 * amplitude:
        if last[-1] <= last[0]:
            return Terminal('stationary', True, 0.0, math.inf, 0.0,
                            f"stationary: |U'| = {current:.2g}, decaying", current,
                            math.inf, 0.0, rate)
        return _unsettled(f"not settled: |U'| = {current:.2g}, still growing from rest "
                          '(taking off)', current, amplitude, re_f, rate)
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
        st, re_u = 2.0 * amplitude / current, re_f * current / amplitude
        return Terminal('flight', True, current, st, re_u, 'settled', current, st, re_u, rate)
    return _unsettled(f"not settled: U' still changing by {100 * rate:.2g}% per stroke at the "
                      f'end (after {strokes:.0f} recorded strokes); no St (last value in '
                      'last_strouhal)', current, amplitude, re_f, rate)


# --- one segment, with the model's predictions -------------------------------------------------
@dataclasses.dataclass
class SegmentResult:
    """Everything the analysis says about one segment (dimensionless unless stated)."""

    rig: str
    index: int
    cause: str                # 'start', 'parameters' (a change took effect) or 'reset'
    t_start: float            # t' of the first recorded sample of the segment
    t_end: float
    time_start_s: float       # simulation time [s]
    time_end_s: float
    re_f: float
    amplitude: float
    mass: float
    half_strokes: int
    initial_speed: float | None   # |v_x'| the segment started from: the speed set (start,
    #                               reset), else measured at the first half-stroke boundary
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
    run: int = 1
    node: str | None = None
    run_label: str = ''
    start_recorded: bool = True
    samples_per_stroke: float | None = None
    samples_needed: int | None = None       # for St (sampling.judge_sampling)
    samples_needed_tau: int | None = None   # for tau'
    unmeasured_half_strokes: int = 0        # a boundary in a hole of the samples
    last_strouhal: float | None = None      # not settled: the last value, not a result
    last_re_u: float | None = None
    change_per_stroke: float | None = None

    @property
    def strouhal_error(self):
        """Relative difference of measured and predicted St (None if not comparable)."""
        if not (self.settled and self.state == 'flight' and self.strouhal
                and self.model_strouhal and math.isfinite(self.model_strouhal)):
            return None
        return self.strouhal / self.model_strouhal - 1.0

    def as_dict(self):
        data = dataclasses.asdict(self)
        data['strouhal_error'] = self.strouhal_error
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in data.items()}


def predict(parameters, initial_speed):
    """(tau', terminal state) of the model for a segment's parameters and initial speed."""
    from flapping_ros.model.return_map import terminal_state
    from flapping_ros.model.stability import tau_prime

    c = parameters.constants()
    m, a, r = parameters.mass, parameters.amplitude, parameters.re_f
    tau = float(tau_prime(m, a, r, constants=c))
    v0 = max(abs(initial_speed), 1e-200) if initial_speed is not None and \
        math.isfinite(initial_speed) else 0.01
    return tau, terminal_state(m, a, r, constants=c, v0=v0)


@dataclasses.dataclass
class SegmentData:
    """A segment's dimensionless samples and half strokes (for figures)."""

    result: SegmentResult
    t: np.ndarray
    vx: np.ndarray
    strokes: HalfStrokes
    fit: GrowthFit
    constants: AeroConstants


def _set_speed(trace, segment, rig):
    """v_x' the rig set at a reset or start (its initial_speed), if recorded from that moment."""
    speed = segment.parameters.values.get('initial_speed')
    if segment.cause not in ('reset', 'start') or speed is None or not segment.start_recorded:
        return None
    if segment.cause == 'start':
        # A start event at a stamp other than 0 is only the parameters in force (latched).
        if segment.took_effect != 0.0:
            return None
    return float(speed)


def _model_state(model):
    """'flight', 'stationary' or 'undetermined' (the solver could not tell; see its reason)."""
    if model.undetermined is not None:
        return 'undetermined'
    return 'stationary' if model.branch is None else 'flight'


def _unanswered(trace, segment, f, start_speed, reason):
    """A row without any number: the model cannot be evaluated for this segment's inputs, so
    neither its prediction nor the sampling the segment needs (which the model sets) is known."""
    p = segment.parameters
    sl = slice(segment.start, segment.stop)
    t = trace.time[sl] * f
    result = SegmentResult(
        rig=trace.namespace, index=segment.index, cause=segment.cause,
        t_start=segment.t_start * f, t_end=segment.t_end * f,
        time_start_s=segment.t_start, time_end_s=segment.t_end,
        re_f=p.re_f, amplitude=p.amplitude, mass=p.mass, half_strokes=0,
        initial_speed=start_speed, tau_fit=None, tau_fit_from=None, tau_fit_to=None,
        tau_fit_points=0, tau_fit_rms=None, tau_note='', tau_model=None,
        state='unanswered', settled=False, mean_speed=None, strouhal=None, re_u=None,
        settle_note=reason, model_state='unanswered', model_strouhal=None, model_re_u=None,
        model_mean_speed=None, run=trace.run, node=trace.node, run_label=trace.label,
        start_recorded=segment.start_recorded)
    empty = HalfStrokes(np.empty(0), np.empty(0), np.empty(0), math.nan)
    return SegmentData(result, t, trace.vx[sl] / (p.rig().chord * f), empty,
                       GrowthFit(None, note=reason), p.constants())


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
    a, m, r = p.amplitude, p.mass, p.re_f
    t_from = (segment.took_effect if segment.took_effect is not None else segment.t_start) * f
    # Model first: the sampling the physics needs, and the prediction.
    set_speed = _set_speed(trace, segment, rig)
    probe = half_stroke_averages(t, x, vx, y, vy, t_from=t_from, max_gap=math.inf)
    if set_speed is not None:
        start_speed = set_speed
    elif len(probe.speed_at_start) and np.isfinite(probe.speed_at_start[0]):
        start_speed = abs(float(probe.speed_at_start[0]))
    else:
        start_speed = abs(float(vx[0])) if len(vx) else None
    try:
        tau_model, model = predict(p, start_speed)
    except FlappingInputError as error:   # outside the solvers' limits: no number, and why
        return _unanswered(trace, segment, f, start_speed, f'no model prediction: {error}')
    branch = model.branch
    c = p.constants()
    stable = tuple(b.speed_at_stroke_start for b in model.all_branches if b.stable)
    beta_linear, beta_flight = surge_ratios(m, a, r, c, stable)
    verdict = judge_sampling(nominal_samples_per_stroke(t), beta_linear, beta_flight,
                             bool(stable))
    strokes = half_stroke_averages(t, x, vx, y, vy, t_from=t_from,
                                   max_gap=1.0 / verdict.needed_strouhal)
    fit_strokes = strokes if verdict.needed_tau == verdict.needed_strouhal else \
        half_stroke_averages(t, x, vx, y, vy, t_from=t_from, max_gap=1.0 / verdict.needed_tau)
    # Below this U' is rounding of x' (whose magnitude sets the precision of differences).
    floor = 1e-12 * max(1.0, float(np.nanmax(np.abs(x), initial=1.0)))
    if verdict.enough_for_tau:
        fit = fit_growth_time(fit_strokes.midpoints, fit_strokes.mean_speed, a, floor)
    else:
        fit = GrowthFit(None, note="no tau': " + verdict.note(verdict.needed_tau))
    duration = (segment.t_end - segment.t_start) * f
    if verdict.enough_for_strouhal:
        end = terminal_state_of(strokes.mean_speed, a, r, duration)
        if strokes.unmeasured and end.settled:
            end = dataclasses.replace(end, note=end.note + f' ({strokes.unmeasured} half '
                                      'strokes with a boundary in a hole of the samples left out)')
    else:
        end = Terminal('undersampled', False, None, None, None,
                       verdict.note(verdict.needed_strouhal))
    result = SegmentResult(
        rig=trace.namespace, index=segment.index, cause=segment.cause,
        t_start=segment.t_start * f, t_end=segment.t_end * f,
        time_start_s=segment.t_start, time_end_s=segment.t_end,
        re_f=r, amplitude=a, mass=m, half_strokes=int(np.isfinite(strokes.mean_speed).sum()),
        initial_speed=start_speed,
        tau_fit=fit.tau_prime, tau_fit_from=fit.t_from, tau_fit_to=fit.t_to,
        tau_fit_points=fit.points, tau_fit_rms=fit.rms_residual, tau_note=fit.note,
        tau_model=tau_model,
        state=end.state, settled=end.settled, mean_speed=end.mean_speed,
        strouhal=end.strouhal, re_u=end.re_u, settle_note=end.note,
        model_state=_model_state(model),
        model_strouhal=None if model.undetermined else model.strouhal,
        model_re_u=None if model.undetermined else 0.0 if branch is None else branch.re_u,
        model_mean_speed=None if model.undetermined else model.mean_speed,
        run=trace.run, node=trace.node, run_label=trace.label,
        start_recorded=segment.start_recorded,
        samples_per_stroke=verdict.samples_per_stroke, samples_needed=verdict.needed_strouhal,
        samples_needed_tau=verdict.needed_tau, unmeasured_half_strokes=strokes.unmeasured,
        last_strouhal=None if end.settled else end.last_strouhal,
        last_re_u=None if end.settled else end.last_re_u,
        change_per_stroke=end.change_per_stroke)
    return SegmentData(result, t, vx, strokes, fit, c)


@dataclasses.dataclass
class Analysis:
    """The analysis of a whole bag."""

    bag: dict                  # BagReader.summary()
    warnings: list
    segments: list             # SegmentData, rig by rig, run by run, in time order
    traces: list               # RigTrace, one per run
    runs: list = dataclasses.field(default_factory=list)   # run_report.RunResult per trace

    @property
    def results(self):
        return [s.result for s in self.segments]


def analyze_bag(path, progress=None, node=None):
    """Read a bag and analyse every segment of every run of every rig in it.

    ``node``: analyse only that node's runs (``--node``), e.g. when two rigs published on one
    namespace's topics.
    """
    from flapping_ros.bag.format import BagReader
    from flapping_ros.recording.run_report import run_result

    bag = BagReader(path)
    if progress is not None:
        progress(f'reading {bag.mcap_path} ({bag.message_count} messages)')
    traces = read_rig_traces(bag, progress, node)
    segments, runs = [], []
    for trace in traces:
        if len(trace.time) == 0:
            raise FlappingInputError(
                f'{bag.mcap_path}: rig {trace.namespace} has no odom messages; '
                'record while the rig runs')
        parts = split_segments(trace)
        runs.append(run_result(trace))
        for i, segment in enumerate(parts):
            if progress is not None:
                progress(f'rig {trace.namespace} {trace.label}: segment {i + 1} of '
                         f'{len(parts)} (Re_f = {segment.parameters.re_f:g}): fit and model '
                         'prediction')
            segments.append(analyze_segment(trace, segment))
    return Analysis(bag.summary(), list(bag.warnings), segments, traces, runs)


__all__ = ['Analysis', 'GrowthFit', 'HalfStrokes', 'ParameterSet', 'RigTrace', 'Segment',
           'SegmentResult', 'analyze_bag', 'analyze_segment', 'find_rigs',
           'fit_growth_time', 'half_stroke_averages', 'heave_phase_offset', 'hermite',
           'predict', 'read_rig_traces', 'split_segments', 'terminal_state_of']
