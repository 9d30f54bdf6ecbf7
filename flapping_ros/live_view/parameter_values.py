"""Parameter values between the rig's ROS parameters and Foxglove's ``Parameter`` (no ROS import).

The ROS side is given as plain ``(kind, value)`` pairs with ``kind`` one of rcl_interfaces'
ParameterType names without the prefix (``'bool'``, ``'integer'``, ``'double'``, ``'string'``,
``'double_array'`` ...); the ROS adapter converts those to and from ``ParameterValue``
messages. A Foxglove value of a kind the ROS side cannot hold is refused with a reason.
"""
import math

import foxglove
from foxglove import ParameterType

#: rcl_interfaces/ParameterType ids (the index) -> kind names.
KINDS = ('not_set', 'bool', 'integer', 'double', 'string', 'byte_array', 'bool_array',
         'integer_array', 'double_array', 'string_array')
#: The ParameterValue field holding each kind's value (same index).
VALUE_FIELDS = (None, 'bool_value', 'integer_value', 'double_value', 'string_value',
                'byte_array_value', 'bool_array_value', 'integer_array_value',
                'double_array_value', 'string_array_value')
#: kind -> the Python type of its values (arrays: of their elements).
_SCALARS = {'bool': bool, 'integer': int, 'double': float, 'string': str}


def to_foxglove(name, kind, value):
    """A Foxglove ``Parameter`` for a ROS parameter ``name`` of ``kind`` holding ``value``.

    Doubles carry the Float64 type hint (a whole-valued double stays a double in the app);
    a parameter that is not set (``kind`` 'not_set') is sent without a value.
    """
    if kind == 'not_set' or value is None:
        return foxglove.Parameter(name)
    if kind == 'double':
        return foxglove.Parameter(name, value=float(value), type=ParameterType.Float64)
    if kind == 'double_array':
        return foxglove.Parameter(name, value=[float(v) for v in value],
                                  type=ParameterType.Float64Array)
    if kind == 'byte_array':
        return foxglove.Parameter(name, value=bytes(value), type=ParameterType.ByteArray)
    if kind.endswith('_array'):
        return foxglove.Parameter(name, value=list(value))
    return foxglove.Parameter(name, value=value)


def from_foxglove(parameter):
    """``(kind, value)`` of a Foxglove ``Parameter`` as the app sent it.

    Raises ValueError (one line: what is wrong) for values ROS parameters cannot hold:
    dicts, mixed or nested arrays, non-finite numbers are allowed (ROS holds them) but
    integers beyond 64 bits are not.
    """
    value = parameter.get_value()
    hint = parameter.type
    if value is None:
        raise ValueError(f'{parameter.name}: no value given (unsetting a parameter is not '
                         'supported by the rig)')
    if isinstance(value, bool):
        return 'bool', value
    if isinstance(value, int):
        if hint == ParameterType.Float64:
            return 'double', float(value)
        if not -2 ** 63 <= value < 2 ** 63:
            raise ValueError(f'{parameter.name}: integer {value} does not fit in 64 bits')
        return 'integer', value
    if isinstance(value, float):
        return 'double', value
    if isinstance(value, bytes):
        return 'byte_array', value
    if isinstance(value, str):
        return 'string', value
    if isinstance(value, list):
        if hint == ParameterType.Float64Array or (
                value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                              for v in value) and any(isinstance(v, float) for v in value)):
            return 'double_array', [float(v) for v in value]
        for kind, python_type in _SCALARS.items():
            if value and all(type(v) is python_type for v in value):
                return kind + '_array', list(value)
        raise ValueError(f'{parameter.name}: an array must be non-empty and of one type '
                         '(bool, integer, double or string)')
    raise ValueError(f'{parameter.name}: a {type(value).__name__} value cannot be a ROS '
                     'parameter')


def decoded_value(fields, prefix='value.'):
    """``(kind, value)`` of a ParameterValue decoded by :mod:`flapping_ros.bag.cdr` (flat
    ``'value.type'``, ``'value.double_value'`` ... keys)."""
    type_id = fields.get(prefix + 'type', 0)
    if not 0 < type_id < len(KINDS):
        return 'not_set', None
    value = fields.get(prefix + VALUE_FIELDS[type_id])
    return KINDS[type_id], list(value) if isinstance(value, (tuple, list)) else value


def finite_or_none(value):
    """``value`` as a float, or None where JSON cannot carry it (nan, inf, not a number)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None
