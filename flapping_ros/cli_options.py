"""Command-line options shared by the subcommands: the nine constants and M, A, Re_f."""
from .constants import CONSTANT_SPECS, PAPER, AeroConstants
from .errors import FlappingInputError


def add_constants_arguments(parser):
    """Add ``--constants FILE.yaml`` and ``--set NAME=VALUE`` (repeatable) to ``parser``."""
    group = parser.add_argument_group('aerodynamic constants (default: the paper\'s)')
    group.add_argument('--constants', metavar='FILE',
                       help='YAML file of constants (e.g. config/aero_constants.yaml)')
    group.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                       help='override one constant, e.g. --set c_l_pi4=1.2 (angles in rad); '
                            'names: ' + ', '.join(CONSTANT_SPECS))


def constants_from_args(args):
    """The AeroConstants selected by ``--constants`` and ``--set`` (validated)."""
    constants = AeroConstants.from_yaml(args.constants) if args.constants else PAPER
    changes = {}
    for item in args.set:
        name, sep, value = item.partition('=')
        if not sep:
            raise FlappingInputError(f'--set expects NAME=VALUE, got {item!r}')
        try:
            changes[name.strip()] = float(value)
        except ValueError:
            raise FlappingInputError(f'--set {name.strip()}: {value!r} is not a number') from None
    return constants.replace(**changes) if changes else constants


def positive_float(text):
    """argparse type: a finite number > 0 (one-line error otherwise)."""
    import argparse
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f'{text!r} must be finite and > 0')
    return value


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
