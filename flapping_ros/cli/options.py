"""Command-line options shared by the subcommands: the nine constants and M, A, Re_f."""
from flapping_ros.model.constants import CONSTANT_SPECS, PAPER, AeroConstants
from flapping_ros.util.errors import FlappingInputError, require_positive_finite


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

    try:
        return require_positive_finite('value', text)
    except FlappingInputError as error:
        raise argparse.ArgumentTypeError(str(error)) from None

