"""The live rig's physics, free of ROS: fixed steps, parameter changes, resets, SI outputs.

:class:`LiveRig` owns one :class:`flapping_ros.model.integrate.FixedStepStepper` (RK4 on eq. 2.3)
and counts physics steps from the start; the simulation time is ``steps * dt`` flapping
periods, i.e. ``steps * dt / f`` seconds, computed from the count (no drift). It applies
parameter changes the way the rig promises:

* ``re_f``, ``mass`` and the nine constants at once (from the current step on);
* ``amplitude`` at the next stroke start (t' an integer, where y' = A sin(2 pi t') = 0, so the
  heave position stays continuous);
* a reset (x' = 0, v_x' = initial_speed) also at the next stroke start, so the plate restarts
  from the paper's initial condition (phase t' = 0 of a stroke) while time runs on.

Everything else (rig dimensions, rates, real-time factor) does not touch the trajectory: the
same schedule of changes at the same step counts always gives the same states.
Outputs: REP-103 axes (x forward, z up = the paper's y), SI units via RigDimensions.
"""
import dataclasses
import math

from flapping_ros.model.coefficients import ScalarMath
from flapping_ros.model.dynamics import (
    aero_forces,
    attack_angle,
    heave_position,
    heave_velocity,
    instantaneous_reynolds,
)
from flapping_ros.model.integrate import FixedStepStepper
from flapping_ros.rig.stroke_average import StrokeAverage


@dataclasses.dataclass(frozen=True)
class PlateSample:
    """The plate's state and forces at one physics step, dimensionless (primed) and SI."""

    steps: int            # physics steps since start
    stamp_ns: int         # simulation time [ns]
    t: float              # t' [periods]
    x: float              # x' [chords]
    vx: float             # v_x' [chords per period]
    y: float              # y' (heave) [chords]
    vy: float             # v_y' [chords per period]
    lift: tuple           # (x, y) dimensionless lift per unit span [rho l^3 f^2]
    drag: tuple           # (x, y) dimensionless drag per unit span
    position_m: tuple     # (x, z) [m]
    velocity_m_s: tuple   # (x, z) [m/s]
    lift_n: tuple         # (x, z) [N], whole span
    drag_n: tuple         # (x, z) [N], whole span

    @property
    def aero_n(self):
        """Total aerodynamic force (lift + drag) (x, z) [N]."""
        return (self.lift_n[0] + self.drag_n[0], self.lift_n[1] + self.drag_n[1])


@dataclasses.dataclass(frozen=True)
class RigEvent:
    """Something that took effect at a step: 'amplitude' or 'reset'."""

    kind: str
    steps: int
    stamp_ns: int


class LiveRig:
    """The heaving plate advanced in fixed steps, with live parameter changes (see module doc).

    ``settings`` is a :class:`flapping_ros.rig.settings.SimSettings`; its ``dt`` and rig
    dimensions are fixed for the rig's life.
    """

    def __init__(self, settings):
        self.dt = settings.dt
        self.steps_per_period = settings.steps_per_period
        self._ns_per_step = self.dt / settings.frequency * 1e9
        self.effective = settings
        self._pending_amplitude = None
        self.reset_pending = False
        self.steps = 0
        self.resets = 0
        self._stepper = FixedStepStepper(settings.mass, settings.amplitude,
                                         settings.re_f, constants=settings.constants,
                                         dt=self.dt, v0=settings.initial_speed)
        self._set_scales(settings)
        self.stroke_average = StrokeAverage()
        self.stroke_average.restart(0, self._stepper.x)

    # --- parameters ---------------------------------------------------------------------
    def _set_scales(self, settings):
        rig = settings.rig
        self._length, self._speed, self._force = rig.length_scale, rig.speed_scale, rig.force_scale
        self._constants = settings.constants

    def request(self, settings):
        """Adopt a new requested parameter set; returns True if anything took effect at once.

        The amplitude waits for the next stroke start (see :attr:`pending_amplitude`).
        Read-only values (dt, rig dimensions) must not differ.
        """
        for name in ('dt', 'chord', 'span', 'frequency', 'density'):
            if getattr(settings, name) != getattr(self.effective, name):
                raise ValueError(f'{name} is fixed for the life of the rig')
        current_amplitude = self.effective.amplitude
        self._pending_amplitude = (settings.amplitude
                                   if settings.amplitude != current_amplitude else None)
        now = settings.replace(amplitude=current_amplitude)
        changed = now != self.effective
        if changed:
            self.effective = now
            self._stepper.mass, self._stepper.re_f = now.mass, now.re_f
            self._stepper.constants = now.constants
            self._set_scales(now)
        return changed

    @property
    def pending_amplitude(self):
        """The amplitude that takes effect at the next stroke start, or None."""
        return self._pending_amplitude

    def request_reset(self):
        """Restore the initial condition at the next stroke start (returns that step)."""
        self.reset_pending = True
        return self.next_stroke_start()

    def next_stroke_start(self):
        """Step count of the next stroke start (strictly after the current step)."""
        return (self.steps // self.steps_per_period + 1) * self.steps_per_period

    # --- time -----------------------------------------------------------------------------
    def stamp_ns(self, steps=None):
        """Simulation time [ns] of a step count (default: the current one)."""
        return int(round((self.steps if steps is None else steps) * self._ns_per_step))

    @property
    def stroke(self):
        """Index of the current stroke (floor of t')."""
        return self.steps // self.steps_per_period

    def advance(self, n):
        """Advance ``n`` steps, stopping at each stroke start on the way; returns RigEvents."""
        events = []
        period = self.steps_per_period
        while n > 0:
            chunk = min(n, period - self.steps % period)
            self._stepper.step(chunk)
            self.steps += chunk
            n -= chunk
            if self.steps % period == 0:
                events.extend(self._stroke_start())
        if not (math.isfinite(self._stepper.vx) and math.isfinite(self._stepper.x)):
            raise FloatingPointError(f'the state became non-finite at t\' = {self._stepper.t}')
        return events

    def _stroke_start(self):
        stroke = self.steps // self.steps_per_period
        self.stroke_average.stroke_start(stroke, self._stepper.x)
        events = []
        if self._pending_amplitude is not None:
            self.effective = self.effective.replace(amplitude=self._pending_amplitude)
            self._stepper.amplitude = self._pending_amplitude
            self._pending_amplitude = None
            events.append(RigEvent('amplitude', self.steps, self.stamp_ns()))
        if self.reset_pending:
            self.reset_pending = False
            self.resets += 1
            self._stepper.reset(v0=self.effective.initial_speed, x0=0.0, t0=float(stroke))
            self.stroke_average.restart(stroke, 0.0)
            events.append(RigEvent('reset', self.steps, self.stamp_ns()))
        return events

    # --- outputs --------------------------------------------------------------------------
    def sample(self):
        """The current state and forces as a PlateSample."""
        st = self._stepper
        amplitude = self.effective.amplitude
        t, x, vx = st.t, st.x, st.vx
        y = heave_position(t, amplitude, ScalarMath)
        vy = heave_velocity(t, amplitude, ScalarMath)
        lift_x, lift_y, drag_x, drag_y = aero_forces(vx, vy, amplitude, st.re_f,
                                                     constants=self._constants, xp=ScalarMath)
        length, speed, force = self._length, self._speed, self._force
        return PlateSample(self.steps, self.stamp_ns(), t, x, vx, y, vy, (lift_x, lift_y),
                         (drag_x, drag_y), (x * length, y * length), (vx * speed, vy * speed),
                         (lift_x * force, lift_y * force), (drag_x * force, drag_y * force))

    def flow_state(self, sample):
        """Attack angle [rad] and instantaneous Reynolds number of a sample (paper section 2.2)."""
        amplitude = self.effective.amplitude
        return (attack_angle(sample.vx, sample.vy, ScalarMath),
                instantaneous_reynolds(sample.vx, sample.vy, amplitude, self.effective.re_f,
                                       xp=ScalarMath))
