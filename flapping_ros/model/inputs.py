"""Validation of the model's three dimensionless inputs M, A, Re_f (no ROS import)."""
from flapping_ros.util.errors import require_positive_finite


def check_inputs(mass, amplitude, re_f):
    """Validate the three dimensionless inputs; returns them as floats."""
    return (require_positive_finite('mass M', mass),
            require_positive_finite('amplitude A', amplitude),
            require_positive_finite('re_f', re_f))
