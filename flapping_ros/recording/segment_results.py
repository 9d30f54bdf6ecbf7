"""One segment of a recording analysed: St and tau' beside the model's predictions.

For each segment (:mod:`flapping_ros.recording.segments`) of a run: the samples are made
dimensionless with the segment's rig dimensions (t' = t f, x' = x/l, v' = v/(l f)); the
half-stroke averages (:mod:`~flapping_ros.recording.half_strokes`) give tau'
(:mod:`~flapping_ros.recording.tau_fit`) and the terminal state
(:mod:`~flapping_ros.recording.settling`). Below the samples per stroke the method needs
(:mod:`~flapping_ros.recording.sampling`: derived from the Hermite error bound) there is no St
or tau'. Predictions for the same M, A, Re_f and constants: stability.tau_prime and
return_map.terminal_state started from the segment's own initial speed. No ROS import.
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.constants import AeroConstants
from flapping_ros.model.growth_fit import GrowthFit
from flapping_ros.recording.half_strokes import HalfStrokes, half_stroke_averages
from flapping_ros.recording.sampling import (
    judge_sampling,
    nominal_samples_per_stroke,
    surge_ratios,
)
from flapping_ros.recording.settling import Terminal, terminal_state_of
from flapping_ros.recording.tau_fit import fit_growth_time
from flapping_ros.util.errors import FlappingInputError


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
