"""The rig's 3-D scene without ROS: plate box, force arrows, path trail, marker parameters.

References: the rig's own state (LiveRig) for the pose, numpy's default_rng drawn here for the
sensor noise (the contract of rig/sensor_noise), and stamps counted by hand for the trail.
"""
import math

import numpy as np
import pytest

from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.markers import (
    MAX_TRAIL_POINTS,
    PLATE_THICKNESS_PER_CHORD,
    PathTrail,
    marker_scene,
    plate_pose,
)
from flapping_ros.rig.settings import SIM_PARAMETERS, SimSettings
from flapping_ros.util.errors import FlappingInputError

SECOND = 1_000_000_000


def _sample(settings, steps):
    rig = LiveRig(settings)
    rig.advance(steps)
    return rig.sample()


def test_plate_box_has_the_true_chord_and_span_at_the_states_pose():
    settings = SimSettings(chord=0.08, span=0.3)
    sample = _sample(settings, 1234)
    scene = marker_scene(sample, settings, PathTrail(SECOND), 0.1)
    assert scene.plate.stamp_ns == sample.stamp_ns == 1234 * SECOND // 1000
    # odom's pose: (x, 0, z) with z = the heave A l sin(2 pi t'), identity orientation
    assert scene.plate.position == (sample.position_m[0], 0.0, sample.position_m[1])
    assert scene.plate.position[2] == pytest.approx(0.08 * math.sin(2 * math.pi * 1.234),
                                                    abs=1e-15)
    assert scene.plate.orientation == (0.0, 0.0, 0.0, 1.0)
    assert scene.plate_size == (0.08, 0.3, PLATE_THICKNESS_PER_CHORD * 0.08)
    assert scene.plate_size[2] < 0.1 * scene.plate_size[0]        # a thin box


@pytest.mark.parametrize('std, bias', [(0.0, 0.0), (0.02, -0.01)])
def test_arrows_are_the_published_wrenches_times_the_scale(std, bias):
    settings = SimSettings(force_noise_std=std, force_bias=bias, noise_seed=7)
    sample = _sample(settings, 777)
    z = np.random.default_rng([7, 777]).standard_normal(4)     # the sensor's draws (contract)
    lift = (sample.lift_n[0] + std * z[0] + bias, sample.lift_n[1] + std * z[1] + bias)
    drag = (sample.drag_n[0] + std * z[2] + bias, sample.drag_n[1] + std * z[3] + bias)
    scale = 0.25
    scene = marker_scene(sample, settings, PathTrail(SECOND), scale)
    for arrow, force in ((scene.lift, lift), (scene.drag, drag)):
        assert arrow.start == scene.plate.position
        delta = np.subtract(arrow.end, arrow.start)
        np.testing.assert_allclose(delta, [scale * force[0], 0.0, scale * force[1]],
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(arrow.force, force, rtol=1e-12, atol=1e-15)
    assert math.hypot(*lift) > 0 and math.hypot(*drag) > 0


def test_trail_covers_the_last_n_strokes():
    period = SECOND                   # f = 1 Hz
    trail = PathTrail(period)
    step = SECOND // 30               # a 30 Hz marker rate at real time
    stamps = list(range(0, 10 * SECOND, step))
    for stamp in stamps:
        trail.add(stamp, (stamp * 1e-9, 0.0, 0.0), strokes=3)
        kept = trail.stamps_ns
        expected = [s for s in stamps if stamp - 3 * period <= s <= stamp]
        assert kept == expected
    assert trail.points[-1] == (stamps[-1] * 1e-9, 0.0, 0.0)
    assert stamps[-1] - trail.stamps_ns[0] > 3 * period - step   # the whole window
    # Fewer strokes live: trimmed at the next point; 0 strokes: empty.
    trail.add(10 * SECOND, (10.0, 0.0, 0.0), strokes=1)
    assert trail.stamps_ns[0] >= 9 * SECOND and trail.stamps_ns[-1] == 10 * SECOND
    trail.add(11 * SECOND, (11.0, 0.0, 0.0), strokes=0)
    assert trail.points == ()


def test_trail_ignores_repeated_stamps_and_restarts_at_a_reset():
    trail = PathTrail(SECOND)
    trail.add(0, (0.0, 0.0, 0.0), strokes=2)
    trail.add(SECOND // 2, (1.0, 0.0, 0.0), strokes=2)
    trail.add(SECOND // 2, (9.0, 0.0, 0.0), strokes=2)   # paused: the same state again
    assert trail.points == ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    trail.add(SECOND, (0.0, 0.0, 0.5), strokes=2, epoch=1)    # a reset took effect
    assert trail.points == ((0.0, 0.0, 0.5),)


def test_trail_stays_bounded_and_still_covers_the_window():
    trail = PathTrail(SECOND)
    strokes, step = 4, SECOND // 20_000        # far more points than MAX_TRAIL_POINTS
    for k in range(strokes * 20_000 + 5_000):
        trail.add(k * step, (float(k), 0.0, 0.0), strokes=strokes)
        assert len(trail) <= MAX_TRAIL_POINTS + 2
    kept = np.array(trail.stamps_ns)
    assert kept[-1] == (strokes * 20_000 + 4_999) * step              # ends at the newest
    assert kept[-1] - kept[0] >= strokes * SECOND * (1 - 2 / MAX_TRAIL_POINTS)
    assert np.all(np.diff(kept) > 0)


def test_marker_parameters_are_described_and_checked():
    for name in ('markers_rate_hz', 'marker_force_scale', 'trail_strokes'):
        spec = SIM_PARAMETERS[name]
        assert spec.description and spec.low <= spec.default <= spec.high and not spec.read_only
    s = SimSettings()
    assert (s.markers_rate_hz, s.marker_force_scale, s.trail_strokes) == (30.0, 0.05,
                                                                                   3.0)
    assert SimSettings().replace(markers_rate_hz=0, trail_strokes=0).markers_rate_hz == 0.0
    for name, value, words in (
            ('markers_rate_hz', -1.0, 'out of range [0, 100]'),
            ('markers_rate_hz', 1e3, 'out of range'), ('markers_rate_hz', math.nan, 'finite'),
            ('marker_force_scale', 0.0, 'must be > 0'), ('marker_force_scale', -2.0, '> 0'),
            ('marker_force_scale', 'big', 'must be a number'),
            ('trail_strokes', 2.5, 'whole number'), ('trail_strokes', -1.0, 'out of range'),
            ('trail_strokes', 1e4, 'out of range')):
        with pytest.raises(FlappingInputError) as info:
            SimSettings().replace(**{name: value})
        message = str(info.value)
        assert name in message and words in message and '\n' not in message, message


def test_plate_pose_is_the_samples_position():
    sample = _sample(SimSettings(), 250)            # t' = 1/4: the top of the stroke
    pose = plate_pose(sample)
    assert pose.position == (sample.position_m[0], 0.0, sample.position_m[1])
    assert pose.position[2] == pytest.approx(0.05, rel=1e-12)
