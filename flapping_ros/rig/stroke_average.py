"""Running stroke-averaged speed and Strouhal number of the live rig (no ROS).

The stroke average over stroke k is U'_k = x'(k + 1) - x'(k) (one stroke lasts one
dimensionless time unit), and the running estimate of the Strouhal number is St = 2A / U'
(paper section 3: St = 2 a f / U). The rig reports them at every stroke start, where its
fixed steps land exactly, so no interpolation is involved.
"""
import math


class StrokeAverage:
    """Stroke-averaged speed U' [chords per period] from x' at consecutive stroke starts."""

    __slots__ = ('_stroke', '_x', 'mean_speed', 'strokes')

    def __init__(self):
        self.restart(None, 0.0)

    def restart(self, stroke, x):
        """Forget the history (start, reset): stroke ``stroke`` starts at position x'."""
        self._stroke, self._x = stroke, float(x)
        self.mean_speed = math.nan   # U' of the last complete stroke (nan until there is one)
        self.strokes = 0             # complete strokes averaged since the restart

    def stroke_start(self, stroke, x):
        """Stroke ``stroke`` starts at x'; returns U' of the stroke that just ended (or nan)."""
        if self._stroke is not None and stroke == self._stroke + 1:
            self.mean_speed = float(x) - self._x
            self.strokes += 1
        else:
            self.mean_speed = math.nan
        self._stroke, self._x = stroke, float(x)
        return self.mean_speed

    def strouhal(self, amplitude):
        """St = 2A / |U'| (inf when the plate does not advance, nan before one stroke)."""
        if math.isnan(self.mean_speed):
            return math.nan
        speed = abs(self.mean_speed)
        return 2.0 * amplitude / speed if speed > 0.0 else math.inf
