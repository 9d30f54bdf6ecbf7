"""Strict JSON for results with non-finite floats and numpy scalars (no ROS import)."""


def json_ready(value):
    """Copy of ``value`` for strict JSON: non-finite floats become "inf", "-inf" or "nan"."""
    import math

    import numpy as np

    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        if math.isnan(value):
            return 'nan'
        if math.isinf(value):
            return 'inf' if value > 0 else '-inf'
        return value
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def dumps_json(value):
    """Strict JSON text (no NaN/Infinity literals) for ``--json`` output."""
    import json

    return json.dumps(json_ready(value), indent=2, allow_nan=False)
