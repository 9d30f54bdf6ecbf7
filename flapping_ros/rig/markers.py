"""What the rig draws in 3-D: the plate, its force arrows and its path trail (plain data, no ROS).

The ROS adapter (:mod:`flapping_ros.ros.markers`) turns a :class:`MarkerScene` into a
visualization_msgs/MarkerArray, and :mod:`flapping_ros.ros.tf_broadcast` turns a
:class:`PlatePose` into the ``odom -> plate`` transform. Everything is in the fixed frame
``odom`` (REP-103 axes, SI): x forward, y to the left along the span, z up (the paper's heave y).

* The plate: a thin box centred on the plate's position (odom's pose at the same stamp), chord
  l along x, span s along y, thickness :data:`PLATE_THICKNESS_PER_CHORD` x l along z, and the
  identity orientation (the plate stays horizontal, theta = 0).
* Lift and drag: arrows from the plate's centre to centre + ``marker_force_scale`` x force
  [m/N], the forces exactly as the rig publishes them on ``wrench/lift`` and ``wrench/drag``
  (with the sensor noise and bias of :mod:`flapping_ros.rig.sensor_noise`, if any).
* The trail: the plate's positions over the last ``trail_strokes`` strokes, one point per
  marker update (see :class:`PathTrail`).
"""
import collections
import dataclasses

from flapping_ros.rig.sensor_noise import measured_forces

#: Plate thickness drawn, per chord [-] (the model's plate is infinitely thin).
PLATE_THICKNESS_PER_CHORD = 0.04
#: Arrow shaft diameter, head diameter and head length, per chord [-].
ARROW_SHAFT_PER_CHORD, ARROW_HEAD_PER_CHORD, ARROW_HEAD_LENGTH_PER_CHORD = 0.08, 0.2, 0.3
#: Line width of the trail, per chord [-].
TRAIL_WIDTH_PER_CHORD = 0.05
#: Most points a trail keeps (+ 2): a point closer in time than window / MAX_TRAIL_POINTS to
#: the one before it is replaced by the next (the trail still covers the whole window, more
#: coarsely, and ends at the newest state). Serialising a Point costs rclpy a few us, and the
#: whole trail goes out with every MarkerArray: this bounds its cost at a slow real-time factor.
#: (The default, 3 strokes at 30 Hz in real time, is 90 points.)
MAX_TRAIL_POINTS = 300


@dataclasses.dataclass(frozen=True)
class PlatePose:
    """The plate's pose in ``odom`` at one simulation instant.

    ``position`` (x, y, z) [m]; ``orientation`` quaternion (x, y, z, w); ``stamp_ns`` the
    simulation time [ns] of the state it was taken from.
    """

    stamp_ns: int
    position: tuple
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)


@dataclasses.dataclass(frozen=True)
class Arrow:
    """A force arrow: ``start`` and ``end`` (x, y, z) [m] in ``odom``, ``force`` (x, z) [N]."""

    start: tuple
    end: tuple
    force: tuple


@dataclasses.dataclass(frozen=True)
class MarkerScene:
    """Everything drawn for one state (see the module docstring).

    ``plate`` a :class:`PlatePose`; ``plate_size`` (chord, span, thickness) [m]; ``lift`` and
    ``drag`` :class:`Arrow`; ``arrow_size`` (shaft diameter, head diameter, head length) [m];
    ``trail`` a tuple of (x, y, z) [m], oldest first; ``trail_width`` [m].
    """

    plate: PlatePose
    plate_size: tuple
    lift: Arrow
    drag: Arrow
    arrow_size: tuple
    trail: tuple
    trail_width: float


def plate_pose(sample):
    """The plate's pose of a :class:`flapping_ros.rig.engine.PlateSample` (odom's pose).

    Parameters
    ----------
    sample : PlateSample
        A state of the rig; ``position_m`` is (x, z) [m].

    Returns
    -------
    PlatePose
        Position (x, 0, z) [m], identity orientation, the sample's stamp.
    """
    x, z = sample.position_m
    return PlatePose(sample.stamp_ns, (float(x), 0.0, float(z)))


def force_arrow(start, force, scale):
    """An arrow from ``start`` (x, y, z) [m] along ``force`` (x, z) [N] times ``scale`` [m/N]."""
    fx, fz = force
    end = (start[0] + scale * fx, start[1], start[2] + scale * fz)
    return Arrow(tuple(start), end, (float(fx), float(fz)))


class PathTrail:
    """The plate's positions over the last N strokes (a sliding window in simulation time).

    Points are added in time order; :meth:`add` drops those older than
    ``strokes`` x ``period_ns`` before the newest, so the trail spans (at most) the last N
    strokes, from its oldest kept point to the newest. A new ``epoch`` (the rig's reset count)
    starts a new trail: a reset moves the plate back to x = 0, and no line is drawn across it.
    """

    __slots__ = ('_points', '_epoch', 'period_ns')

    def __init__(self, period_ns):
        self.period_ns = float(period_ns)
        self._points = collections.deque()   # (stamp_ns, (x, y, z))
        self._epoch = None

    def add(self, stamp_ns, position, strokes, epoch=0):
        """Add the position (x, y, z) [m] at ``stamp_ns``; keep the last ``strokes`` strokes.

        A stamp not newer than the newest point is ignored (a paused rig re-sends its state).
        ``strokes`` = 0 empties the trail.
        """
        points = self._points
        if epoch != self._epoch:
            points.clear()
            self._epoch = epoch
        window = strokes * self.period_ns
        if strokes <= 0:
            points.clear()
            return
        if points and stamp_ns <= points[-1][0]:
            return
        if len(points) >= 2 and points[-1][0] - points[-2][0] < window / MAX_TRAIL_POINTS:
            points.pop()   # (the newest is too close to the one before: the new one replaces it)
        points.append((int(stamp_ns), tuple(position)))
        oldest = stamp_ns - window
        while points and points[0][0] < oldest:
            points.popleft()

    def __len__(self):
        return len(self._points)

    @property
    def stamps_ns(self):
        """Stamps of the kept points [ns], oldest first."""
        return [stamp for stamp, _ in self._points]

    @property
    def points(self):
        """The kept positions (x, y, z) [m], oldest first."""
        return tuple(position for _, position in self._points)


def marker_scene(sample, settings, trail, force_scale):
    """The :class:`MarkerScene` of one published state.

    Parameters
    ----------
    sample : PlateSample
        The state (its exact forces and step count).
    settings : SimSettings
        The settings in force at the state: the rig's chord and span [m] and the sensor model
        (``force_noise_std``, ``force_bias``, ``noise_seed``), so the arrows equal the
        published wrenches.
    trail : PathTrail
        The trail, already holding this state's position if it is to be drawn.
    force_scale : float
        Arrow length per newton [m/N] (the ``marker_force_scale`` parameter).

    Returns
    -------
    MarkerScene
    """
    chord, span, scale = settings.chord, settings.span, force_scale
    pose = plate_pose(sample)
    lift, drag, _ = measured_forces(sample.lift_n, sample.drag_n, sample.steps,
                                    settings.force_noise_std, settings.force_bias,
                                    settings.noise_seed)
    return MarkerScene(
        plate=pose, plate_size=(chord, span, PLATE_THICKNESS_PER_CHORD * chord),
        lift=force_arrow(pose.position, lift, scale), drag=force_arrow(pose.position, drag, scale),
        arrow_size=(ARROW_SHAFT_PER_CHORD * chord, ARROW_HEAD_PER_CHORD * chord,
                    ARROW_HEAD_LENGTH_PER_CHORD * chord),
        trail=trail.points, trail_width=TRAIL_WIDTH_PER_CHORD * chord)
