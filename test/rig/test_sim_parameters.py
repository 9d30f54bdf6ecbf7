"""The live rig's ROS-free parts: parameter validation, pacing, physics schedule, stroke average.

Trajectories are compared with scipy ``solve_ivp`` runs at rtol 1e-10 (integrate.reference_run),
piecewise where a parameter changes; the pacing with exact integer arithmetic.
"""
import math
import random

import numpy as np
import pytest

from flapping_ros.model.constants import CONSTANT_SPECS, PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, reference_run
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.frames import default_frame_prefix
from flapping_ros.rig.pacing import CATCH_UP_LIMIT, RealTimeSchedule
from flapping_ros.rig.settings import SIM_PARAMETERS, SimSettings
from flapping_ros.rig.stroke_average import StrokeAverage
from flapping_ros.util.errors import FlappingInputError


# --- parameters -----------------------------------------------------------------------------
def test_defaults_are_the_papers_and_the_rig_dimensions():
    s = SimSettings()
    for name, spec in CONSTANT_SPECS.items():
        assert getattr(s, name) == spec[0]
    assert s.constants == PAPER
    assert s.rig == RigDimensions()
    assert s.initial_speed == 0.01 == PAPER_INITIAL_SPEED
    assert (s.mass, s.amplitude) == (1.0, 1.0)
    assert s.steps_per_period == 1000
    for spec in SIM_PARAMETERS.values():
        if spec.kind == 'float':
            assert spec.low <= spec.default <= spec.high, spec.name
        assert spec.description


@pytest.mark.parametrize('namespace, prefix', [
    ('/', ''), ('', ''), ('/rig2', 'rig2/'), ('/a/b', 'a/b/'), ('/rig2/', 'rig2/')])
def test_frame_prefix_follows_the_namespace(namespace, prefix):
    assert default_frame_prefix(namespace) == prefix
    assert SimSettings(frame_prefix=prefix).frame_prefix == prefix


def test_covariances_and_frame_prefix_defaults():
    s = SimSettings()
    assert (s.pose_covariance, s.twist_covariance, s.frame_prefix) == (1e-9, 1e-9, '')
    assert SimSettings().replace(pose_covariance=1e-300).pose_covariance == 1e-300
    assert SIM_PARAMETERS['frame_prefix'].read_only and SIM_PARAMETERS['publish_clock'].read_only


@pytest.mark.parametrize('name, value, words', [
    ('re_f', math.nan, 'finite'), ('re_f', math.inf, 'finite'), ('re_f', -math.inf, 'finite'),
    ('re_f', -1.0, 'out of range'), ('re_f', 0.0, 'out of range'), ('re_f', 2e7, 'out of range'),
    ('re_f', 'fast', 'number'), ('re_f', True, 'number'), ('re_f', None, 'number'),
    ('amplitude', 0.0, 'out of range'), ('mass', -3.0, 'out of range'),
    ('publish_rate_hz', 0.5, 'out of range'), ('publish_clock', 1, 'true or false'),
    ('alpha_s', 0.0, 'out of range'), ('delta_s', 2.0, 'out of range'),
    ('c_d_pi2_lr', -1.0, 'out of range'),
    ('dt', 0.003, 'does not divide a quarter stroke'), ('dt', 1 / 30, 'quarter stroke'),
    ('mass', 1e-3, 'too large'),            # RK4 step unstable for so light a plate
    ('re_f_typo', 1.0, 'unknown parameter'),
    ('pose_covariance', 0.0, 'must be > 0'), ('twist_covariance', -1e-9, 'must be > 0'),
    ('pose_covariance', math.nan, 'finite'), ('twist_covariance', 2e6, 'out of range'),
    ('frame_prefix', '/rig2/', 'must not start with "/"'), ('frame_prefix', 'rig2', 'end with'),
    ('frame_prefix', 'a//', '"//"'), ('frame_prefix', 'my rig/', 'whitespace'),
    ('frame_prefix', 3.0, 'must be a string'),
])
def test_bad_values_raise_one_clear_line(name, value, words):
    with pytest.raises(FlappingInputError) as info:
        SimSettings().replace(**{name: value})
    message = str(info.value)
    assert words in message and '\n' not in message
    assert name.split('_typo')[0] in message


def test_integers_are_accepted_as_floats_and_lower_bounds_follow_the_constants():
    s = SimSettings().replace(re_f=100, publish_rate_hz=250)
    assert s.re_f == 100.0 and isinstance(s.re_f, float)
    assert SimSettings().replace(c_l_i=0.0).c_l_i == 0.0     # inclusive lower bound
    assert SimSettings().replace(dt=0.002).steps_per_period == 500
    # A light plate is fine with a finer step:
    assert SimSettings().replace(dt=2e-4, mass=1e-3).mass == 1e-3


# --- pacing ---------------------------------------------------------------------------------
def test_schedule_follows_wall_time_times_rtf_without_drift():
    rate = 1000.0 * 3.0   # f / dt = 1000 steps per sim second, RTF 3
    schedule = RealTimeSchedule(1000.0, 3.0, wall=100.0)
    rng = random.Random(1)
    wall = 100.0
    for _ in range(20000):                       # irregular ticks over ~1000 s
        wall += rng.uniform(0.0, 0.1)
        assert schedule.due(wall) == math.floor((wall - 100.0) * rate + 1e-6)
    assert schedule.due(100.0 + 3600.0) == 3600 * 3000


def test_schedule_rate_change_is_continuous_and_backlog_is_dropped_only_beyond_max_lag():
    schedule = RealTimeSchedule(1000.0, 1.0, wall=0.0, max_lag=1.0)
    assert schedule.due(2.0) == 2000
    schedule.set_real_time_factor(10.0, wall=2.0, steps=2000)
    assert schedule.due(2.0) == 2000 and schedule.due(2.5) == 7000
    assert schedule.lag(2.5, 6000) == pytest.approx(0.1)
    assert schedule.settle(2.5, 6000) == 0 and schedule.due(2.5) == 7000   # caught up later
    assert schedule.settle(4.0, 6000) == 22000 - 6000                      # 1.6 s behind
    assert schedule.dropped_steps == 16000 and schedule.due(4.0) == 6000
    assert schedule.due(4.1) == 7000


# --- physics schedule -------------------------------------------------------------------------
def reference_piecewise(pieces, v0, times):
    """solve_ivp through pieces [(t_start, t_end, mass, amplitude, re_f)], states at ``times``."""
    x, v, out = 0.0, v0, {}
    for t_start, t_end, mass, amplitude, re_f in pieces:
        inside = [t for t in times if t_start < t <= t_end]
        result = reference_run(mass, amplitude, re_f, t_end, v0=v, x0=x, t0=t_start,
                               t_eval=sorted(set(inside + [t_end])))
        for t, xi, vi in zip(result.t, result.y[0], result.y[1]):
            out[round(t, 9)] = (xi, vi)
        x, v = result.y[0, -1], result.y[1, -1]
    return np.array([out[round(t, 9)] for t in times])


def advance_to(rig, steps):
    events = rig.advance(steps - rig.steps)
    return events


def test_fixed_steps_match_solve_ivp_through_re_f_and_amplitude_changes():
    settings = SimSettings().replace(initial_speed=2.0)
    rig = LiveRig(settings)
    times, states = [], []

    def record():
        s = rig.sample()
        times.append(s.t)
        states.append((s.x, s.vx))

    advance_to(rig, 700)
    record()
    assert rig.request(settings.replace(re_f=300.0))       # at once, at t' = 0.7
    advance_to(rig, 1300)
    record()
    assert not rig.request(settings.replace(re_f=300.0, amplitude=0.5))  # waits
    assert rig.pending_amplitude == 0.5 and rig.effective.amplitude == 1.0
    advance_to(rig, 1999)
    record()
    assert rig.effective.amplitude == 1.0
    events = advance_to(rig, 2000)
    assert [(e.kind, e.steps, e.stamp_ns) for e in events] == [('amplitude', 2000, 2 * 10**9)]
    assert rig.effective.amplitude == 0.5 and rig.pending_amplitude is None
    assert abs(rig.sample().position_m[1]) < 1e-15          # heave continuous: y = 0 there
    advance_to(rig, 3500)
    record()
    expected = reference_piecewise([(0.0, 0.7, 1.0, 1.0, 1e4), (0.7, 2.0, 1.0, 1.0, 300.0),
                                    (2.0, 3.5, 1.0, 0.5, 300.0)], 2.0, times)
    np.testing.assert_allclose(np.array(states), expected, rtol=1e-8, atol=1e-9)


def test_reset_restores_the_initial_condition_at_the_next_stroke_start():
    settings = SimSettings().replace(initial_speed=0.5)
    rig = LiveRig(settings)
    advance_to(rig, 2300)
    assert rig.request_reset() == 3000 and rig.reset_pending
    events = advance_to(rig, 3000)
    assert [e.kind for e in events] == ['reset'] and rig.resets == 1
    s = rig.sample()
    assert (s.x, s.vx, s.t) == (0.0, 0.5, 3.0)
    advance_to(rig, 4000)
    s = rig.sample()
    # The forcing is 1-periodic, so the stroke after the reset is the paper's first stroke.
    expected = reference_piecewise([(0.0, 1.0, 1.0, 1.0, 1e4)], 0.5, [1.0])[0]
    np.testing.assert_allclose((s.x, s.vx), expected, rtol=1e-7)
    assert rig.stroke_average.mean_speed == s.x     # U' of the first stroke after the reset


def test_states_do_not_depend_on_how_the_steps_are_chunked():
    settings = SimSettings().replace(re_f=1000.0)
    one, many = LiveRig(settings), LiveRig(settings)
    one.advance(2500)
    rng = random.Random(7)
    while many.steps < 2500:
        many.advance(min(rng.randint(1, 97), 2500 - many.steps))
    assert (one.sample().x, one.sample().vx) == (many.sample().x, many.sample().vx)


def test_si_outputs_use_the_rig_scales():
    settings = SimSettings().replace(initial_speed=3.0, mass=2.0)
    rig = LiveRig(settings)
    rig.advance(123)
    s, dims = rig.sample(), settings.rig
    assert s.position_m == (s.x * dims.chord, s.y * dims.chord)
    assert s.velocity_m_s == pytest.approx((s.vx * dims.speed_scale, s.vy * dims.speed_scale))
    assert s.stamp_ns == 123 * 10**6
    # Newton: horizontal aero force [N] / ((m + m11) span) = dv_x/dt [m/s^2], dv_x/dt from a
    # central difference of the solve_ivp reference around t' = 0.123.
    h = 1e-4
    ref = reference_run(2.0, 1.0, 1e4, 0.123 + h, v0=3.0, t_eval=[0.123 - h, 0.123 + h])
    accel = (ref.y[1, 1] - ref.y[1, 0]) / (2 * h) * dims.chord * dims.frequency ** 2
    assert s.aero_n[0] / dims.effective_mass(2.0) == pytest.approx(accel, rel=1e-6)


def test_stroke_average_and_strouhal():
    avg = StrokeAverage()
    avg.restart(0, 0.0)
    assert math.isnan(avg.strouhal(1.0))
    for k in range(1, 5):
        avg.stroke_start(k, 10.0 * k + 0.3 * math.sin(2 * math.pi * k))   # U' = 10
    assert avg.mean_speed == pytest.approx(10.0) and avg.strokes == 4
    assert avg.strouhal(1.0) == pytest.approx(0.2)
    avg.stroke_start(7, 100.0)                       # not the next stroke: no average
    assert math.isnan(avg.mean_speed)
    avg.restart(7, 0.0)
    avg.stroke_start(8, 0.0)
    assert avg.strouhal(1.0) == math.inf


# --- the pacing loop's decisions (Pacer, on a fake wall clock) ---------------------------------
def _pacer(publish_rate_hz=100.0):
    from flapping_ros.rig.pacing import Pacer
    rig = LiveRig(SimSettings(publish_rate_hz=publish_rate_hz))   # dt 1e-3, f 1 Hz: 1000 steps/s
    wall = [0.0]
    return Pacer(rig, 0.0, step_cost=1e-9, clock=lambda: wall[0]), rig, wall


def test_pacer_publishes_each_tick_at_the_step_due_at_its_deadline():
    pacer, rig, wall = _pacer()
    stamps = []
    for k in range(50):          # woken up 3 ms late on every tick: stamps still on the grid
        wall[0] = 0.01 * k + 0.003
        tick = pacer.tick(wall[0])
        assert tick.dropped is None and tick.deadline == pytest.approx(0.01 * k)
        stamps.append(tick.sample.steps)
        assert pacer.tick(wall[0]).sample is None     # the next tick is not due yet
    assert stamps == [10 * k for k in range(50)]      # 10 steps per 10 ms tick, exactly


def test_pacer_catches_up_a_short_stall_and_drops_a_long_one():
    pacer, rig, wall = _pacer()
    wall[0] = 0.0
    pacer.tick(0.0)
    wall[0] = 0.5            # a 0.5 s stall (< CATCH_UP_LIMIT): every missed tick, in order
    steps = [pacer.tick(0.5).sample.steps for _ in range(50)]
    assert steps == [10 * k for k in range(1, 51)] and pacer.schedule.dropped_steps == 0
    assert pacer.tick(0.5).sample is None
    wall[0] = 0.5 + CATCH_UP_LIMIT + 0.5     # beyond the limit: given up, counted, no jump
    tick = pacer.tick(wall[0])
    lag, stamp_ns, dropped = tick.dropped
    # Due at 2.0 s: step 2000; the rig stands at 500: 1.5 s behind, 1500 steps given up.
    assert lag == pytest.approx(1.5, abs=1e-9) and tick.sample is None
    assert stamp_ns == rig.stamp_ns() and dropped == pacer.schedule.dropped_steps == 1500
    assert pacer.window.dropped == 1500 and rig.steps == 500
    assert pacer.tick(wall[0]).sample is None         # (the state at 500 went out already)
    wall[0] += 0.01
    assert pacer.tick(wall[0]).sample.steps == 510    # on from where it stood: no stamp skipped


def test_pacer_has_no_ticks_while_paused():
    pacer, rig, wall = _pacer()
    pacer.tick(0.0)
    wall[0] = 0.305
    assert pacer.tick(0.305, paused=True).sample is None and rig.steps == 0
    assert pacer.grid.deadline > 0.305
