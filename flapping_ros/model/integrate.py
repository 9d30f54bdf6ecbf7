"""Time integration of eq. 2.3: tight-tolerance reference runs and the fixed-step live stepper.

* :func:`reference_run` integrates with scipy's ``solve_ivp`` (stiff-capable, rtol 1e-10 and
  atol 1e-9 as in the paper's ode15s runs): the trusted trajectory.
* :func:`run_until_settled` is the brute-force terminal state: integrate stroke after stroke
  until the stroke-averaged speed has converged (what one would do without the return map);
  the paper's stepwise sweeps (hysteresis.py) are made of such runs.
* :class:`FixedStepStepper` advances one plate by fixed dimensionless steps with classical RK4,
  the steps next to each stroke reversal in a stretched time (:func:`reversal_step`), so it
  stays fourth order near rest; the live rig uses it. :func:`rk4` is plain RK4 for batches.
"""
from __future__ import annotations

import dataclasses
import math
from functools import partial

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.dynamics import ScalarMath, equations_of_motion, horizontal_acceleration
from flapping_ros.model.inputs import check_inputs
from flapping_ros.util.errors import FlappingInputError

#: The paper's initial speed v_x'(0) (section 3).
PAPER_INITIAL_SPEED = 0.01
REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-9


def rk4_step(accel, t, x, v, dt, jacobian=None):
    """One classical RK4 step of dx/dt = J(t) v, dv/dt = accel(t, v); x, v floats or arrays.

    ``jacobian`` J(t) (default 1) lets the caller integrate in a stretched time variable.
    Because dx/dt depends on t and v only, x advances with the weighted stage velocities:
    exactly RK4 on the pair. Returns (x, v) at t + dt.
    """
    half = 0.5 * dt
    a1 = accel(t, v)
    v2 = v + half * a1
    a2 = accel(t + half, v2)
    v3 = v + half * a2
    a3 = accel(t + half, v3)
    v4 = v + dt * a3
    a4 = accel(t + dt, v4)
    if jacobian is None:
        x_new = x + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    else:
        j_mid = jacobian(t + half)
        x_new = x + (dt / 6.0) * (jacobian(t) * v + 2.0 * j_mid * (v2 + v3)
                                  + jacobian(t + dt) * v4)
    v_new = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return x_new, v_new


#: RK4 substeps, in a stretched time, of each step that begins or ends at a stroke reversal.
REVERSAL_SUBSTEPS = 8
#: The reversal steps are stretched while the attack-angle swing there, ~|v_x'|/(4 pi^2 A)
#: periods, is shorter than this many steps; a faster plate's swing is resolved by plain RK4.
REVERSAL_RESOLVED_STEPS = 8.0


def reversal_step(accel, t, x, v, dt, reversal_at_end, substeps=REVERSAL_SUBSTEPS):
    """One step [t, t + dt] with a stroke reversal (v_y' = 0) at its end or its start.

    Why: at the reversal the attack angle of a slow plate swings through 180 deg within
    |t' - t_r| ~ |v_x'| / (4 pi^2 A) periods. At t_r itself the flow is edgewise (alpha = 0,
    attached), so the low-Re normal drag C_D^{pi/2,LR} A/Re_f that dominates the linear rate
    there is absent, while it acts everywhere outside that window. Classical RK4 samples the
    force at both ends of a step with weight dt/6, so near rest (window << dt) it gives the
    window a weight dt/6 instead of ~|v_x'|/(4 pi^2 A): an O(dt) error (first order) in the
    stroke multiplier, ~dt/3 x C_D^{pi/2,LR} A/(2 M Re_f) per half stroke.
    The fix: integrate such a step in s in [0, 1] with t' = t_r -+ dt (1 - s)^2 (resp.
    t_r + dt s^2), ``substeps`` RK4 steps in s. The Jacobian dt'/ds vanishes at the reversal,
    so the sample there gets zero weight, and the substeps shrink towards it (the finest is
    dt/substeps^2), resolving the window when it is not negligible. Returns (x, v) at t + dt.
    """
    h = 1.0 / substeps
    if reversal_at_end:
        t_r = t + dt

        def jacobian(s):
            return 2.0 * dt * (1.0 - s)

        def stretched(s, vel):
            return accel(t_r - dt * (1.0 - s) ** 2, vel) * (2.0 * dt * (1.0 - s))
    else:
        t_r = t

        def jacobian(s):
            return 2.0 * dt * s

        def stretched(s, vel):
            return accel(t_r + dt * s * s, vel) * (2.0 * dt * s)
    for j in range(substeps):
        x, v = rk4_step(stretched, j * h, x, v, h, jacobian)
    return x, v


def is_stroke_reversal(t):
    """True if t' [periods] is a stroke reversal t' = 1/4 + k/2 (v_y' = 0), to 1e-9."""
    r = 2.0 * t - 0.5
    return abs(r - round(r)) <= 1e-9 * max(1.0, abs(r))


def rk4(accel, t0, x0, v0, dt, n_steps, jacobian=None):
    """``n_steps`` fixed RK4 steps of size ``dt`` from t0; times from the step count (no drift)."""
    x, v = x0, v0
    for i in range(n_steps):
        x, v = rk4_step(accel, t0 + i * dt, x, v, dt, jacobian)
    return x, v


def reference_run(mass: float, amplitude: float, re_f: float, t_end: float, *,
                  v0: float = PAPER_INITIAL_SPEED, x0: float = 0.0, t0: float = 0.0,
                  constants: AeroConstants = PAPER, t_eval: npt.ArrayLike | None = None,
                  method: str = 'LSODA', rtol: float = REFERENCE_RTOL,
                  atol: float = REFERENCE_ATOL, dense_output: bool = False):
    """Integrate eq. 2.3 from (x0, v0) at t0 to t_end [periods] with ``solve_ivp``.

    The brute-force reference of every other solver (the paper's RelTol 1e-10, AbsTol 1e-9).
    The default LSODA switches to BDF where the problem is stiff (low Re_f, small M).

    Parameters
    ----------
    mass, amplitude, re_f : float
        M = (m + m11)/(rho l^2), A = a/l, Re_f = rho a f l/mu [-], each finite and > 0.
    t_end : float
        End time t' [periods].
    v0, x0 : float, optional
        Initial speed v_x' [chords per period] and position x' [chords].
    t0 : float, optional
        Start time t' [periods] (phase of the heave y' = A sin 2 pi t').
    constants : AeroConstants, optional
        The constants of eq. 2.4 (default: the paper's).
    t_eval, method, rtol, atol, dense_output
        Passed to :func:`scipy.integrate.solve_ivp`.

    Returns
    -------
    scipy.integrate OdeResult
        ``t`` [periods], ``y`` = [x' [chords], v_x' [chords per period]], ``sol`` if
        ``dense_output``.

    Examples
    --------
    >>> from flapping_ros import reference_run
    >>> run = reference_run(1.0, 1.0, 1.0e4, 2.0, t_eval=[0.0, 1.0, 2.0])
    >>> run.y.shape
    (2, 3)
    >>> bool(run.y[1, -1] > 0.01)                 # above Re_f* = 25 the plate speeds up
    True
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    result = solve_ivp(partial(equations_of_motion, constants=constants), (t0, t_end), [x0, v0],
                       method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                       dense_output=dense_output, args=(mass, amplitude, re_f))
    if not result.success:
        raise RuntimeError(f'solve_ivp failed: {result.message}')
    return result


@dataclasses.dataclass(frozen=True)
class SettledRun:
    """Outcome of :func:`run_until_settled` (dimensionless)."""

    state: str              # 'flight', 'stationary' or 'unsettled' (max_strokes reached)
    mean_speed: float       # U' = stroke-averaged v_x' over the last stroke
    strouhal: float         # St = 2 A / U' (inf if stationary)
    final_speed: float      # v_x' at the end (a stroke start)
    strokes: int            # strokes integrated

    @property
    def settled(self):
        return self.state != 'unsettled'


def run_until_settled(mass, amplitude, re_f, *, v0=PAPER_INITIAL_SPEED, constants=PAPER,
                      rel_tol=1e-8, floor=None, max_strokes=20000, chunk=10, method='LSODA',
                      rtol=REFERENCE_RTOL, atol=None):
    """Brute-force terminal state: integrate whole strokes with solve_ivp until settled.

    Starts at phase t' = 0 from v_x' = v0 and integrates ``chunk`` strokes at a time (float
    path of eq. 2.3, LSODA, the paper's RelTol 1e-10). With U'_k = x'(k+1) - x'(k):

    * flight: the last stroke averages converge geometrically (ratio r in (0, 1)) and the
      change still to come, r |dU'| / (1 - r), is below ``rel_tol`` U' (or dU' is at
      round-off). A plain "dU' < tol" test stops far from the orbit when r is near 1;
    * stationary: |v_x'| at a stroke start is below 2 ``floor`` (default 1e-6 A) and falling,
      or growing too slowly to leave within ``max_strokes``.

    ``atol`` defaults to min(1e-9, 1e-6 floor): the paper's AbsTol 1e-9 can exceed the
    speed of a plate near rest and turn its growth or decay into integration noise.
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    floor = 1e-6 * amplitude if floor is None else float(floor)
    atol = min(REFERENCE_ATOL, 1e-6 * floor) if atol is None else float(atol)

    def rhs(t, y):
        return (y[1], horizontal_acceleration(t, y[1], mass, amplitude, re_f, constants=constants,
                                              xp=ScalarMath))

    state, averages, strokes, verdict = [0.0, float(v0)], [], 0, 'unsettled'
    while strokes < max_strokes:
        n = min(chunk, max_strokes - strokes)
        result = solve_ivp(rhs, (0.0, float(n)), state, method=method, rtol=rtol, atol=atol,
                           t_eval=np.arange(n + 1, dtype=float))
        if not result.success:
            raise RuntimeError(f'solve_ivp failed at Re_f = {re_f:g}: {result.message}')
        averages.extend(np.diff(result.y[0]))
        start = abs(state[1])
        state = [0.0, float(result.y[1, -1])]
        strokes += n
        end = abs(state[1])
        if end < 2.0 * floor and (end <= start or _growth_time(start, end, n) > max_strokes):
            verdict = 'stationary'
            break
        if len(averages) >= 3 and abs(averages[-1]) > 1e3 * floor and _converged(
                averages[-3:], rel_tol):
            verdict = 'flight'
            break
    mean = float(averages[-1])
    strouhal = math.inf if verdict == 'stationary' or mean <= 0 else 2.0 * amplitude / mean
    return SettledRun(verdict, mean, strouhal, state[1], strokes)


def _growth_time(start, end, strokes):
    """e-folding time [periods] of a speed growing from ``start`` to ``end`` in ``strokes``."""
    if start <= 0.0 or end <= start:
        return math.inf
    return strokes / math.log(end / start)


def _converged(last3, rel_tol):
    """Three successive stroke averages: geometric convergence with < rel_tol still to come."""
    u0, u1, u2 = last3
    d1, d2 = u1 - u0, u2 - u1
    scale = abs(u2)
    if scale == 0.0:
        return False
    if abs(d2) <= 1e-11 * scale:
        return True
    if d1 == 0.0:
        return False
    ratio = d2 / d1
    return 0.0 < ratio < 1.0 and abs(d2) * ratio / (1.0 - ratio) <= rel_tol * scale


#: The rule a fixed step obeys (one home: check_step and the live rig's dt descriptor).
STEP_RULE = 'a whole number of steps per quarter stroke: dt = 1/(4k), e.g. 0.001 or 0.0025'


def check_step(dt):
    """Validate a fixed dimensionless step: 0 < dt <= 0.05 and a whole number of steps per
    quarter stroke, so steps land on the stroke reversals (t' = 1/4 + k/2), where the drag has
    a kink (the stall blend acts on |alpha|) and RK4 would otherwise lose its order."""
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise FlappingInputError(f'dt must be a number, got {dt!r}') from None
    if not (math.isfinite(dt) and 0.0 < dt <= 0.05):
        raise FlappingInputError(f'dt must be in (0, 0.05] periods, got {dt!r}')
    quarter = 0.25 / dt
    if abs(quarter - round(quarter)) > 1e-9 * quarter:
        raise FlappingInputError(
            f'dt = {dt!r} does not divide a quarter stroke; it needs {STEP_RULE}')
    return dt


class FixedStepStepper:
    """Advances one plate through eq. 2.3 by fixed dimensionless steps (RK4).

    The time is ``t0 + steps * dt`` (no accumulated rounding), so a given schedule of parameter
    changes, applied at given step counts, always gives the same states. ``mass``,
    ``amplitude``, ``re_f`` and ``constants`` may be changed between steps.
    """

    def __init__(self, mass, amplitude, re_f, *, constants=PAPER, dt=1e-3,
                 v0=PAPER_INITIAL_SPEED, x0=0.0, t0=0.0):
        self.mass, self.amplitude, self.re_f = check_inputs(mass, amplitude, re_f)
        self.constants = constants
        self.dt = check_step(dt)
        self.reset(v0=v0, x0=x0, t0=t0)

    def reset(self, v0=PAPER_INITIAL_SPEED, x0=0.0, t0=0.0):
        """Restore an initial condition (step count back to 0)."""
        self.t0, self.steps = float(t0), 0
        self.x, self.vx = float(x0), float(v0)
        # Step counts at which a stroke reversal falls: steps = phase (mod 2 q), q steps per
        # quarter stroke (None if t0 is off the step grid; then every step is checked).
        self._half = int(round(0.5 / self.dt))
        offset = (0.25 - self.t0) / self.dt
        self._phase = (int(round(offset)) % self._half
                       if abs(offset - round(offset)) <= 1e-6 else None)

    @property
    def t(self):
        """Current dimensionless time t' [periods]."""
        return self.t0 + self.steps * self.dt

    def _accel(self, t, v):
        return horizontal_acceleration(t, v, self.mass, self.amplitude, self.re_f,
                                       constants=self.constants, xp=ScalarMath)

    def step(self, n=1):
        """Advance ``n`` steps; returns (t', x', v_x').

        Steps that begin or end at a stroke reversal use :func:`reversal_step` (fourth order
        also near rest); all others are classical RK4.
        """
        x, v, dt = self.x, self.vx, self.dt
        half, phase = self._half, self._phase
        for _ in range(n):
            t = self.t
            if phase is None:
                at_end, at_start = is_stroke_reversal(t + dt), is_stroke_reversal(t)
            else:
                r = (self.steps - phase) % half
                at_end, at_start = r == half - 1, r == 0
            if (at_end or at_start) and abs(v) < (REVERSAL_RESOLVED_STEPS * 4.0 * math.pi ** 2
                                                  * self.amplitude * dt):
                x, v = reversal_step(self._accel, t, x, v, dt, at_end)
            else:
                x, v = rk4_step(self._accel, t, x, v, dt)
            self.steps += 1
        self.x, self.vx = x, v
        return self.t, self.x, self.vx
