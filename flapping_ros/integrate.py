"""Time integration of eq. 2.3: tight-tolerance reference runs and the fixed-step live stepper.

* :func:`reference_run` integrates with scipy's ``solve_ivp`` (stiff-capable, rtol 1e-10 and
  atol 1e-9 as in the paper's ode15s runs): the trusted trajectory.
* :func:`run_until_settled` is the brute-force terminal state: integrate stroke after stroke
  until the stroke-averaged speed stops changing (what one would do without the return map).
* :class:`FixedStepStepper` advances one plate by fixed dimensionless steps with classical RK4;
  the live rig uses it, and :func:`rk4` is the same scheme for batches of plates.
"""
import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp

from .constants import PAPER
from .dynamics import ScalarMath, equations_of_motion, horizontal_acceleration
from .errors import FlappingInputError
from .rig import check_inputs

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


def rk4(accel, t0, x0, v0, dt, n_steps, jacobian=None):
    """``n_steps`` fixed RK4 steps of size ``dt`` from t0; times from the step count (no drift)."""
    x, v = x0, v0
    for i in range(n_steps):
        x, v = rk4_step(accel, t0 + i * dt, x, v, dt, jacobian)
    return x, v


def reference_run(mass, amplitude, re_f, t_end, v0=PAPER_INITIAL_SPEED, x0=0.0, t0=0.0,
                  c=PAPER, t_eval=None, method='LSODA', rtol=REFERENCE_RTOL,
                  atol=REFERENCE_ATOL, dense_output=False):
    """Integrate eq. 2.3 from (x0, v0) at t0 to t_end [periods] with ``solve_ivp``.

    Returns scipy's OdeResult (``t``, ``y`` = [x', v_x'], ``sol`` if dense_output).
    The default LSODA switches to BDF where the problem is stiff (low Re_f, small M).
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    result = solve_ivp(equations_of_motion, (t0, t_end), [x0, v0], method=method,
                       t_eval=t_eval, rtol=rtol, atol=atol, dense_output=dense_output,
                       args=(mass, amplitude, re_f, c))
    if not result.success:
        raise RuntimeError(f'solve_ivp failed: {result.message}')
    return result


@dataclasses.dataclass(frozen=True)
class SettledRun:
    """Outcome of :func:`run_until_settled` (dimensionless)."""

    mean_speed: float       # U' = stroke-averaged v_x' over the last stroke
    strouhal: float         # St = 2 A / U' (inf if stationary)
    final_speed: float      # v_x' at the end (a stroke start)
    strokes: int            # strokes integrated
    settled: bool           # the stroke average changed by < tol over the last strokes


def run_until_settled(mass, amplitude, re_f, v0=PAPER_INITIAL_SPEED, c=PAPER, tol=1e-7,
                      max_strokes=3000, chunk=10, stationary_speed=1e-7, method='LSODA',
                      rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL):
    """Brute-force terminal state: integrate whole strokes until the stroke-averaged speed settles.

    Settled means the stroke-averaged speed U'_k = x'(k+1) - x'(k) changed by less than
    ``tol * |U'|`` between consecutive strokes, twice in a row (flight), or |U'| fell below
    ``stationary_speed`` times A while decreasing (the stationary state). Starts at phase
    t' = 0 from v_x' = v0.
    """
    mass, amplitude, re_f = check_inputs(mass, amplitude, re_f)
    state = np.array([0.0, float(v0)])
    strokes, previous, quiet = 0, None, 0
    while strokes < max_strokes:
        n = min(chunk, max_strokes - strokes)
        t_eval = np.arange(strokes, strokes + n + 1, dtype=float)
        result = solve_ivp(equations_of_motion, (strokes, strokes + n), state, method=method,
                           t_eval=t_eval, rtol=rtol, atol=atol,
                           args=(mass, amplitude, re_f, c))
        if not result.success:
            raise RuntimeError(f'solve_ivp failed: {result.message}')
        averages = np.diff(result.y[0])
        state = result.y[:, -1].copy()
        strokes += n
        for average in averages:
            if previous is not None and abs(average - previous) < tol * abs(average):
                quiet += 1
            else:
                quiet = 0
            if (previous is not None and abs(average) < stationary_speed * amplitude
                    and abs(average) < abs(previous)):
                return SettledRun(0.0, math.inf, float(state[1]), strokes, True)
            previous = average
        if quiet >= 2:
            break
    mean = float(averages[-1])
    strouhal = 2.0 * amplitude / mean if mean > 0 else math.inf
    return SettledRun(mean, strouhal, float(state[1]), strokes, quiet >= 2)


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
            f'dt = {dt!r} does not divide a quarter stroke; use 1/(4k), e.g. 0.001 or 0.0025')
    return dt


class FixedStepStepper:
    """Advances one plate through eq. 2.3 by fixed dimensionless steps (RK4).

    The time is ``t0 + steps * dt`` (no accumulated rounding), so a given schedule of parameter
    changes, applied at given step counts, always gives the same states. ``mass``,
    ``amplitude``, ``re_f`` and ``constants`` may be changed between steps.
    """

    def __init__(self, mass, amplitude, re_f, c=PAPER, dt=1e-3, v0=PAPER_INITIAL_SPEED,
                 x0=0.0, t0=0.0):
        self.mass, self.amplitude, self.re_f = check_inputs(mass, amplitude, re_f)
        self.constants = c
        self.dt = check_step(dt)
        self.reset(v0=v0, x0=x0, t0=t0)

    def reset(self, v0=PAPER_INITIAL_SPEED, x0=0.0, t0=0.0):
        """Restore an initial condition (step count back to 0)."""
        self.t0, self.steps = float(t0), 0
        self.x, self.vx = float(x0), float(v0)

    @property
    def t(self):
        """Current dimensionless time t' [periods]."""
        return self.t0 + self.steps * self.dt

    def _accel(self, t, v):
        return horizontal_acceleration(t, v, self.mass, self.amplitude, self.re_f,
                                       self.constants, ScalarMath)

    def step(self, n=1):
        """Advance ``n`` steps; returns (t', x', v_x')."""
        x, v = self.x, self.vx
        for _ in range(n):
            x, v = rk4_step(self._accel, self.t, x, v, self.dt)
            self.steps += 1
        self.x, self.vx = x, v
        return self.t, self.x, self.vx
