"""The rig's 3-D view: visualization_msgs/MarkerArray on ``markers`` and ``odom -> plate`` on /tf.

:class:`RigViz` is hooked into the sim node with two calls: it is made once the node's
publishers exist, and the pacing thread hands it each state it published (:meth:`RigViz.note`,
one attribute store). A thread of its own, paced at ``markers_rate_hz`` on the monotonic clock,
turns the latest noted state into markers (:func:`flapping_ros.rig.markers.marker_scene`) and the
transform (:mod:`flapping_ros.ros.tf_broadcast`), so none of it runs in the physics loop. Not a
timer of the node's executor: each executor wake-up costs far more than building and sending one
array (rig CPU on/off measured 1.12 with the timer, see docs/benchmarks.md).

Markers (all in the prefixed ``odom`` frame, stamped with the state's simulation time, namespace
``flapping_rig``): id 0 the plate (CUBE), 1 lift (ARROW), 2 drag (ARROW), 3 the path trail
(LINE_STRIP; DELETE while it has fewer than two points). The trail gains a point with every
array but is sent only in every k-th, k = round(markers_rate_hz / TRAIL_RATE_HZ) (at least 1;
6 at 30 Hz): it is the costly part (rclpy serialises each point), it changes slowly, and
viewers (RViz, Foxglove) keep a marker until one of the same namespace and id replaces it.
"""
import threading
import time

from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from flapping_ros.rig.frames import ODOM_FRAME, PLATE_FRAME, frame_id
from flapping_ros.rig.markers import PathTrail, marker_scene, plate_pose
from flapping_ros.ros.tf_broadcast import TfBroadcaster, load_tf_message

MARKERS_TOPIC = 'markers'
MARKER_NAMESPACE = 'flapping_rig'
PLATE_ID, LIFT_ID, DRAG_ID, TRAIL_ID = range(4)
#: About how often the trail is re-sent [Hz] (see the module docstring).
TRAIL_RATE_HZ = 5.0
#: Markers: reliable, volatile, a few messages of history (a viewer wants the latest).
MARKERS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: (r, g, b, a) of the plate, lift, drag and trail.
COLOURS = {PLATE_ID: (0.55, 0.6, 0.7, 1.0), LIFT_ID: (0.1, 0.75, 0.2, 1.0),
           DRAG_ID: (0.9, 0.2, 0.15, 1.0), TRAIL_ID: (0.95, 0.75, 0.1, 0.9)}
_LIVE = ('markers_rate_hz', 'marker_force_scale', 'trail_strokes')


def _set_point(point, xyz):
    point.x, point.y, point.z = xyz


def marker_array(scene, frame, array=None, with_trail=True):
    """A MarkerArray of a :class:`flapping_ros.rig.markers.MarkerScene` in ``frame``.

    Parameters
    ----------
    scene : MarkerScene
    frame : str
        The fixed frame id (prefixed ``odom``).
    array : MarkerArray, optional
        A previous result to fill in place (its markers are reused).
    with_trail : bool
        False: the trail marker (the last) is left as it was (not to be sent).

    Returns
    -------
    visualization_msgs.msg.MarkerArray
        Four markers, ids PLATE_ID, LIFT_ID, DRAG_ID, TRAIL_ID, stamped with the scene's stamp.
    """
    if array is None:
        array = MarkerArray(markers=[Marker() for _ in range(4)])
        kinds = (Marker.CUBE, Marker.ARROW, Marker.ARROW, Marker.LINE_STRIP)
        for marker_id, (marker, kind) in enumerate(zip(array.markers, kinds)):
            marker.ns, marker.id, marker.type = MARKER_NAMESPACE, marker_id, kind
            marker.color.r, marker.color.g, marker.color.b, marker.color.a = COLOURS[marker_id]
            marker.pose.orientation.w = 1.0
        for marker in array.markers[LIFT_ID:TRAIL_ID]:
            marker.points = [Point(), Point()]
    sec, nanosec = divmod(int(scene.plate.stamp_ns), 1_000_000_000)
    for marker in array.markers[:None if with_trail else TRAIL_ID]:
        marker.header.frame_id = frame
        marker.header.stamp.sec, marker.header.stamp.nanosec = sec, nanosec
        marker.action = Marker.ADD
    plate, lift, drag, trail = array.markers
    _set_point(plate.pose.position, scene.plate.position)
    o = plate.pose.orientation
    o.x, o.y, o.z, o.w = scene.plate.orientation
    _set_point(plate.scale, scene.plate_size)
    for marker, arrow in ((lift, scene.lift), (drag, scene.drag)):
        _set_point(marker.points[0], arrow.start)
        _set_point(marker.points[1], arrow.end)
        _set_point(marker.scale, scene.arrow_size)
    if with_trail:
        trail.points = [Point(x=x, y=y, z=z) for x, y, z in scene.trail]
        trail.scale.x = scene.trail_width
        if len(scene.trail) < 2:     # (a LINE_STRIP needs two points; remove the old one)
            trail.action, trail.points = Marker.DELETE, []
    return array


class RigViz:
    """Markers and TF of one sim node (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The sim node.
    settings : SimSettings
        The start-up settings (frame_prefix, rig dimensions, the three marker parameters).
    """

    def __init__(self, node, settings):
        self._node = node
        prefix = settings.frame_prefix
        self._frame = frame_id(prefix, ODOM_FRAME)
        self._live = {name: settings.value(name) for name in _LIVE}
        self._trail = PathTrail(1e9 / settings.frequency)
        self._latest = None           # (sample, settings, resets) of the last published state
        self._array = None
        self._sends = 0
        self._publisher = node.create_publisher(MarkerArray, MARKERS_TOPIC, MARKERS_QOS)
        message_type, reason = load_tf_message()
        self.tf = (None if message_type is None else
                   TfBroadcaster(node, message_type, self._frame, frame_id(prefix, PLATE_FRAME)))
        self._tf_off = reason     # said once, with the first state (after "rig ready")
        node.add_post_set_parameters_callback(self._on_set)
        self._wake = threading.Event()      # a rate change, or close()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name='flapping_sim_markers',
                                        daemon=True)
        self._thread.start()

    def note(self, sample, settings, resets):
        """(Pacing thread.) The state just published, the settings in force, the reset count."""
        self._latest = (sample, settings, resets)
        if self._tf_off:
            reason, self._tf_off = self._tf_off, None
            self._node.get_logger().info(reason)

    def _on_set(self, parameters):
        changed = {p.name: p.value for p in parameters if p.name in _LIVE}
        if not changed:
            return
        self._live.update(changed)
        if 'markers_rate_hz' in changed:
            self._restart_timer()

    def _restart_timer(self):
        self._wake.set()

    def close(self, timeout=2.0):
        """Stop the markers thread (the node is about to be destroyed)."""
        self._closed = True
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def _run(self):
        next_at = time.monotonic()
        while not self._closed:
            rate = self._live['markers_rate_hz']
            if rate <= 0:
                self._wake.wait()
                self._wake.clear()
                next_at = time.monotonic()
                continue
            next_at += 1.0 / rate
            delay = next_at - time.monotonic()
            if delay < 0:              # late (a stall): go on from now, never in a burst
                next_at, delay = time.monotonic(), 0.0
            if self._wake.wait(delay):
                self._wake.clear()
                next_at = time.monotonic()
                continue
            try:
                self.send()
            except Exception as error:   # noqa: BLE001 (the node is shutting down, or a bug)
                if not self._closed:
                    self._node.get_logger().error(
                        f'markers stopped: {type(error).__name__}: {error}')
                return

    def send(self):
        """Publish the markers and the transform of the latest published state (own thread)."""
        latest = self._latest
        if latest is None:
            return
        sample, settings, resets = latest
        trail = self._trail
        trail.add(sample.stamp_ns, plate_pose(sample).position, int(self._live['trail_strokes']),
                  resets)
        scene = marker_scene(sample, settings, trail, self._live['marker_force_scale'])
        every = max(1, round(self._live['markers_rate_hz'] / TRAIL_RATE_HZ))
        with_trail = self._sends % every == 0
        self._sends += 1
        self._array = marker_array(scene, self._frame, self._array, with_trail)
        self._publisher.publish(self._array if with_trail else
                                MarkerArray(markers=self._array.markers[:TRAIL_ID]))
        if self.tf is not None:
            self.tf.send(scene.plate)
