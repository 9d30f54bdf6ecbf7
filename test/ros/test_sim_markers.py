"""The rig's 3-D view over real DDS: MarkerArray on ``markers``, and ``odom -> plate`` on /tf.

One rig process per test (``launch`` fixture, own ROS_DOMAIN_ID), watched by a RigProbe that
also takes the markers. References: odom and the wrenches the same rig published at the same
stamps, the rig's state recomputed in this process (LiveRig, deterministic fixed steps), and
the trail window counted from the received stamps.

tf2_msgs is not on PyPI: where it is not importable (the project's venv) the rig must say so
in one line and have no /tf publisher; where it is (a ROS install) the /tf branch below checks
the transforms against odom. Only the first branch can run in the venv.
"""
import importlib.util
import math
import types

import numpy as np
import pytest
from test_sim_node import RigProbe, start_rig
from visualization_msgs.msg import Marker, MarkerArray

from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.markers import PLATE_THICKNESS_PER_CHORD, plate_pose
from flapping_ros.rig.settings import SimSettings
from flapping_ros.ros.markers import DRAG_ID, LIFT_ID, PLATE_ID, TRAIL_ID
from flapping_ros.ros.tf_broadcast import TF_OFF_REASON, load_tf_message, transform_stamped

pytestmark = [pytest.mark.ros, pytest.mark.live]

SECOND = 1_000_000_000
HAVE_TF2 = importlib.util.find_spec('tf2_msgs') is not None
CHORD, SPAN, RTF, STROKES = 0.08, 0.3, 2.0, 2
RIG = ('publish_rate_hz:=200.0', f'real_time_factor:={RTF}', 'markers_rate_hz:=20.0',
       f'trail_strokes:={STROKES}', 'marker_force_scale:=0.2', 'force_noise_std:=0.01',
       'force_bias:=0.003', f'chord:={CHORD}', f'span:={SPAN}')


def ns_of(stamp):
    return stamp.sec * SECOND + stamp.nanosec


def xyz(point):
    return (point.x, point.y, point.z)


class MarkerProbe(RigProbe):
    """A RigProbe that also keeps every MarkerArray (and /tf where tf2_msgs exists)."""

    def __init__(self, domain_id):
        super().__init__(domain_id)
        self.markers, self.tf = [], []
        self.node.create_subscription(MarkerArray, 'markers', self.markers.append, 50)
        if HAVE_TF2:
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from tf2_msgs.msg import TFMessage
            self.node.create_subscription(
                TFMessage, '/tf', self.tf.append,
                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def by_stamp(self):
        """odom (x, z) and the lift / drag wrenches (fx, fz), each keyed by stamp [ns]."""
        odom = {row[1]: (row[2], row[3]) for row in list(self.odom)}
        forces = {part: {row[1]: (row[3], row[4]) for row in list(self.wrench[part])}
                  for part in ('lift', 'drag')}
        return odom, forces

    def wait_markers(self, count, timeout=30.0):
        """The next ``count`` arrays, once odom and the wrenches of their stamps are here too
        (topics arrive independently)."""
        start = len(self.markers)
        self.wait_until(lambda: len(self.markers) >= start + count, timeout,
                        f'{count} more MarkerArrays')
        arrays = self.markers[start:]
        self.wait_streams(ns_of(arrays[-1].markers[0].header.stamp))
        return arrays

    def seen_from(self):
        """The first stamp from which odom and both wrenches were all received [ns] (each
        subscription of this probe may have matched at a different moment)."""
        return max(self.odom[0][1], self.wrench['lift'][0][1], self.wrench['drag'][0][1])

    def wait_streams(self, stamp, timeout=20.0):
        streams = (self.odom, self.wrench['lift'], self.wrench['drag'])
        self.wait_until(lambda: all(rows and rows[-1][1] >= stamp for rows in streams),
                        timeout, f'odom and wrenches up to {stamp} ns')


@pytest.fixture
def marker_probe(ros_domain):
    made = []
    yield lambda: made.append(MarkerProbe(ros_domain)) or made[-1]
    for item in made:
        item.close()


def check_arrows(markers, probe, scale):
    """Every array's arrows: from the plate's centre along scale x the wrench at its stamp."""
    odom, forces = probe.by_stamp()
    markers = [a for a in markers if ns_of(a.markers[0].header.stamp) >= probe.seen_from()]
    assert len(markers) >= 2
    for array in markers:
        stamp = ns_of(array.markers[0].header.stamp)
        x, z = odom[stamp]
        for marker_id, part in ((LIFT_ID, 'lift'), (DRAG_ID, 'drag')):
            arrow = array.markers[marker_id]
            assert arrow.type == Marker.ARROW and len(arrow.points) == 2
            start, end = xyz(arrow.points[0]), xyz(arrow.points[1])
            assert start == (x, 0.0, z)
            fx, fz = forces[part][stamp]
            np.testing.assert_allclose(np.subtract(end, start), [scale * fx, 0.0, scale * fz],
                                       rtol=1e-9, atol=1e-15)


def trail_stamps(array, odom_by_position):
    return [odom_by_position[xyz(p)] for p in array.markers[TRAIL_ID].points]


def check_trail(markers, probe, strokes):
    """Each trail sent holds the plate's positions over exactly the last ``strokes`` strokes
    (one per array sent, whether that array carried the trail or not)."""
    odom, _ = probe.by_stamp()
    by_position = {(x, 0.0, z): stamp for stamp, (x, z) in odom.items()}
    received = sorted({ns_of(a.markers[0].header.stamp) for a in probe.markers})
    window = strokes * SECOND          # f = 1 Hz: one stroke per simulated second
    seen_from = max(received[0], probe.seen_from())
    checked = 0
    for array in markers:
        stamp = ns_of(array.markers[0].header.stamp)
        if len(array.markers) <= TRAIL_ID or stamp - window <= seen_from:
            continue            # (the window reaches back before the first array or odom seen)
        stamps = trail_stamps(array, by_position)   # (KeyError: a point that is not odom's)
        assert stamps == sorted(set(stamps)) and stamps[-1] == stamp
        assert stamps[0] >= stamp - window
        inside = [s for s in received if stamp - window <= s <= stamp]
        assert set(inside) <= set(stamps), 'a state sent in the window is missing'
        before = [s for s in received if s < stamps[0]]
        assert before and before[-1] < stamp - window, 'the trail stops short of N strokes'
        assert array.markers[TRAIL_ID].type == Marker.LINE_STRIP
        checked += 1
    assert checked >= 3, f'only {checked} trails checked'


def test_markers_follow_odom_the_wrenches_and_the_last_strokes(launch, marker_probe):
    p = marker_probe()
    rig = start_rig(launch, *RIG)
    p.wait_ready()
    p.wait_markers(1)

    def span():   # simulated time covered by the arrays received [s]
        return ns_of(p.markers[-1].markers[0].header.stamp) - ns_of(
            p.markers[0].markers[0].header.stamp)
    p.wait_until(lambda: span() > (STROKES + 2.5) * SECOND, 40,
                 f'markers over {STROKES + 2.5} strokes')
    first = list(p.markers)
    p.wait_streams(ns_of(first[-1].markers[0].header.stamp))
    odom, _ = p.by_stamp()
    first = [a for a in first if ns_of(a.markers[0].header.stamp) >= p.seen_from()]
    assert len(first) >= 20
    # The plate: a thin box with the rig's chord and span at odom's pose of the same stamp.
    assert sum(len(a.markers) == 4 for a in first) >= len(first) // 4 - 1   # 20 Hz / 5 Hz
    for array in first:
        assert [m.id for m in array.markers] in ([PLATE_ID, LIFT_ID, DRAG_ID],
                                                 [PLATE_ID, LIFT_ID, DRAG_ID, TRAIL_ID])
        assert {m.header.frame_id for m in array.markers} == {'odom'}
        plate = array.markers[PLATE_ID]
        stamp = ns_of(plate.header.stamp)
        assert all(ns_of(m.header.stamp) == stamp for m in array.markers)
        x, z = odom[stamp]
        assert plate.type == Marker.CUBE and xyz(plate.pose.position) == (x, 0.0, z)
        o = plate.pose.orientation
        assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
        assert xyz(plate.scale) == pytest.approx((CHORD, SPAN, PLATE_THICKNESS_PER_CHORD * CHORD),
                                                 rel=1e-12)
        assert plate.scale.z < 0.1 * CHORD
    check_arrows(first, p, 0.2)
    check_trail(first, p, STROKES)
    # TF: the transform of a state equals odom's pose at its stamp (the rig's state is
    # recomputed here: same settings, same fixed steps), and the rig's /tf where it exists.
    stamp = ns_of(first[-1].markers[0].header.stamp)
    settings = SimSettings(chord=CHORD, span=SPAN)
    here = LiveRig(settings)
    here.advance(round(stamp / (settings.dt * SECOND)))
    transform = transform_stamped(plate_pose(here.sample()), 'odom', 'plate')
    assert ns_of(transform.header.stamp) == stamp
    t = transform.transform.translation
    assert (t.x, t.y, t.z) == pytest.approx((odom[stamp][0], 0.0, odom[stamp][1]), rel=1e-12,
                                            abs=1e-15)
    assert (transform.header.frame_id, transform.child_frame_id) == ('odom', 'plate')
    if HAVE_TF2:       # (where tf2_msgs imports: not in the project's venv)
        p.wait_until(lambda: len(p.tf) >= 5, 10, 'transforms on /tf')
        sent_tf = [m for m in list(p.tf)
                   if ns_of(m.transforms[0].header.stamp) >= p.odom[0][1]]
        assert len(sent_tf) >= 3
        p.wait_streams(max(ns_of(m.transforms[0].header.stamp) for m in sent_tf))
        odom, _ = p.by_stamp()
        assert TF_OFF_REASON not in rig.output
        for message in sent_tf:
            (sent,) = message.transforms
            s = ns_of(sent.header.stamp)
            tr = sent.transform.translation
            assert (sent.header.frame_id, sent.child_frame_id) == ('odom', 'plate')
            assert (tr.x, tr.y, tr.z) == (odom[s][0], 0.0, odom[s][1])
    else:
        assert rig.output.count(TF_OFF_REASON) == 1, rig.output
        assert p.node.get_publishers_info_by_topic('/tf') == []


def test_bad_marker_parameters_are_refused_and_live_ones_take_effect(launch, marker_probe):
    p = marker_probe()
    rig = start_rig(launch, *RIG)
    p.wait_ready()
    p.wait_markers(3)
    bad = [('markers_rate_hz', -1.0), ('markers_rate_hz', 500.0), ('markers_rate_hz', math.nan),
           ('marker_force_scale', 0.0), ('marker_force_scale', -0.1),
           ('marker_force_scale', 'big'), ('trail_strokes', 2.5), ('trail_strokes', -1.0),
           ('trail_strokes', 1e6)]
    for name, value in bad:
        result = p.set(**{name: value})[0]
        assert not result.successful, (name, value)
        assert result.reason and '\n' not in result.reason and (
            name in result.reason or 'type' in result.reason), result.reason
    assert p.get('markers_rate_hz', 'marker_force_scale', 'trail_strokes') == [20.0, 0.2, 2.0]
    # The rig ran on, markers included, with the old values.
    after = p.wait_markers(3)
    check_arrows(after, p, 0.2)
    # Live: a new arrow scale and a shorter trail at once (from the next array on). (First
    # 1.5 strokes past the first odom received, so a 1-stroke trail lies within odom seen.)
    p.wait_sim_time(p.odom[0][1] * 1e-9 + 1.5)
    assert all(r.successful for r in p.set(marker_force_scale=0.5, trail_strokes=1))
    newer = p.wait_markers(9)[1:]          # (20 Hz: the trail in every 4th)
    check_arrows(newer, p, 0.5)
    odom, _ = p.by_stamp()
    by_position = {(x, 0.0, z): s for s, (x, z) in odom.items()}
    trails = [array for array in newer if len(array.markers) > TRAIL_ID]
    assert len(trails) >= 2
    for array in trails:
        stamps = trail_stamps(array, by_position)
        assert stamps[-1] - stamps[0] <= SECOND and len(stamps) >= 2
    # markers_rate_hz 0: no more markers (while odom runs on), then back on.
    assert p.set(markers_rate_hz=0.0)[0].successful
    count, now = len(p.markers), p.odom[-1][1]
    p.wait_sim_time(now * 1e-9 + 1.0 * RTF)      # 1 s of wall time at 20 Hz: 20 arrays
    assert len(p.markers) <= count + 1           # (at most one already on its way)
    assert p.set(markers_rate_hz=10.0)[0].successful
    assert ns_of(p.wait_markers(2)[-1].markers[0].header.stamp) > now
    assert rig.proc.poll() is None


def test_tf_is_on_exactly_where_tf2_msgs_imports():
    found = types.SimpleNamespace(TFMessage=object())

    def importer(name):
        assert name == 'tf2_msgs.msg'
        return found

    def missing(name):
        raise ModuleNotFoundError(f"No module named '{name.split('.')[0]}'")

    assert load_tf_message(importer) == (found.TFMessage, None)
    message_type, reason = load_tf_message(missing)
    assert message_type is None and reason == TF_OFF_REASON
    assert 'tf2_msgs' in reason and 'ros-jazzy-tf2-msgs' in reason and '\n' not in reason
    message_type, reason = load_tf_message()       # this environment
    assert (message_type is not None) == HAVE_TF2 and (reason is None) == HAVE_TF2
