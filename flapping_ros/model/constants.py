"""The nine aerodynamic constants of the quasi-steady model (paper section 2.3, eq. 2.4).

This is the only place their values and valid ranges are written down; the ROS node, the
command line and the analyses all build an :class:`AeroConstants` from here.
Angles are in radians (REP-103); the paper's 15 deg and 5 deg are the defaults.
"""
import dataclasses
import math

from flapping_ros.util.errors import FlappingInputError, first_line, require_finite

# name -> (default, lower bound, upper bound, lower bound inclusive, description)
CONSTANT_SPECS = {
    'alpha_s': (math.radians(15.0), 0.0, math.pi / 2, False,
                'stall angle alpha_S [rad] (paper: 15 deg)'),
    'delta_s': (math.radians(5.0), 0.0, math.pi / 2, False,
                'angular width of the stall transition delta_S [rad] (paper: 5 deg)'),
    'c_l_i': (5.0, 0.0, 100.0, True,
              'attached-flow lift slope C_L^I [-] (paper: 5)'),
    'c_d_0_ft': (0.1, 0.0, 100.0, True,
                 'finite-thickness edgewise drag C_D^{0,FT} [-] (paper: 0.1)'),
    'c_d_0_sf': (1.3, 0.0, 100.0, True,
                 'Blasius skin-friction prefactor C_D^{0,SF} [-] (paper: 1.3)'),
    'c_d_i': (5.0, 0.0, 100.0, True,
              'lift-induced drag prefactor C_D^I [-] (paper: 5)'),
    'c_l_pi4': (1.0, 0.0, 100.0, True,
                'separated-flow peak lift C_L^{pi/4} [-] (paper: 1)'),
    'c_d_pi2_hr': (1.8, 0.0, 100.0, True,
                   'normal-plate drag at high Re C_D^{pi/2,HR} [-] (paper: 1.8)'),
    'c_d_pi2_lr': (20.0, 0.0, 1.0e4, True,
                   'normal-plate low-Re drag numerator C_D^{pi/2,LR} [-] (paper: 20)'),
}

#: The paper's symbols, for tables and figures.
CONSTANT_SYMBOLS = {
    'alpha_s': r'$\alpha_S$', 'delta_s': r'$\delta_S$', 'c_l_i': r'$C_L^I$',
    'c_d_0_ft': r'$C_D^{0,FT}$', 'c_d_0_sf': r'$C_D^{0,SF}$', 'c_d_i': r'$C_D^I$',
    'c_l_pi4': r'$C_L^{\pi/4}$', 'c_d_pi2_hr': r'$C_D^{\pi/2,HR}$',
    'c_d_pi2_lr': r'$C_D^{\pi/2,LR}$',
}


def check_constant(name, value):
    """Return ``value`` as a float if it is a valid value of constant ``name``, else raise."""
    if name not in CONSTANT_SPECS:
        known = ', '.join(CONSTANT_SPECS)
        raise FlappingInputError(f'unknown aerodynamic constant {name!r}; known: {known}')
    _, low, high, low_inclusive, description = CONSTANT_SPECS[name]
    number = require_finite(name, value)
    below = number < low if low_inclusive else number <= low
    if below or number > high:
        bracket = '[' if low_inclusive else '('
        raise FlappingInputError(
            f'{name} = {number:g} is out of range {bracket}{low:g}, {high:g}] ({description})')
    return number


@dataclasses.dataclass(frozen=True)
class AeroConstants:
    """The nine constants of eq. 2.4, validated on construction and immutable.

    Use :meth:`replace` (or ``dataclasses.replace``) for a variant; ``PAPER`` (exported as
    ``flapping_ros.PAPER_CONSTANTS``) holds the paper's values.

    Parameters
    ----------
    alpha_s, delta_s : float
        Stall angle alpha_S and width delta_S of the stall transition [rad].
    c_l_i, c_d_0_ft, c_d_0_sf, c_d_i, c_l_pi4, c_d_pi2_hr, c_d_pi2_lr : float
        C_L^I, C_D^{0,FT}, C_D^{0,SF}, C_D^I, C_L^{pi/4}, C_D^{pi/2,HR}, C_D^{pi/2,LR} [-].

    Raises
    ------
    FlappingInputError
        A value outside its range (:data:`CONSTANT_SPECS`), in one line.

    Examples
    --------
    >>> from flapping_ros import AeroConstants, PAPER_CONSTANTS
    >>> PAPER_CONSTANTS == AeroConstants(), PAPER_CONSTANTS.c_l_pi4
    (True, 1.0)
    >>> PAPER_CONSTANTS.replace(c_l_pi4=1.2).c_l_pi4
    1.2
    >>> AeroConstants(c_l_i=-1.0)                # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flapping_ros.util.errors.FlappingInputError: c_l_i = -1 is out of range [0, 100] (...)
    """

    alpha_s: float = CONSTANT_SPECS['alpha_s'][0]
    delta_s: float = CONSTANT_SPECS['delta_s'][0]
    c_l_i: float = CONSTANT_SPECS['c_l_i'][0]
    c_d_0_ft: float = CONSTANT_SPECS['c_d_0_ft'][0]
    c_d_0_sf: float = CONSTANT_SPECS['c_d_0_sf'][0]
    c_d_i: float = CONSTANT_SPECS['c_d_i'][0]
    c_l_pi4: float = CONSTANT_SPECS['c_l_pi4'][0]
    c_d_pi2_hr: float = CONSTANT_SPECS['c_d_pi2_hr'][0]
    c_d_pi2_lr: float = CONSTANT_SPECS['c_d_pi2_lr'][0]

    def __post_init__(self):
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name,
                               check_constant(field.name, getattr(self, field.name)))

    def replace(self, **changes):
        """Return a copy with some constants changed (validated)."""
        for name in changes:
            check_constant(name, changes[name])
        return dataclasses.replace(self, **changes)

    def as_dict(self):
        """The constants as a plain ``{name: float}`` dict, in the paper's order."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, mapping, source='constants'):
        """Build from a mapping of some or all constants; unknown keys are an error."""
        if not isinstance(mapping, dict):
            raise FlappingInputError(
                f'{source}: expected a mapping of constant names to numbers, '
                f'got {type(mapping).__name__}')
        unknown = sorted(set(mapping) - set(CONSTANT_SPECS))
        if unknown:
            raise FlappingInputError(
                f'{source}: unknown key(s) {", ".join(map(str, unknown))}; '
                f'known: {", ".join(CONSTANT_SPECS)}')
        return cls(**{k: check_constant(k, v) for k, v in mapping.items()})

    @classmethod
    def from_yaml(cls, path):
        """Load from a YAML file holding a mapping ``name: value`` (missing keys: defaults).

        The mapping may be top level or under a key ``aero_constants``.
        """
        data = load_yaml_mapping(path)
        if set(data) == {'aero_constants'}:
            data = data['aero_constants']
        return cls.from_mapping(data, source=str(path))


PAPER = AeroConstants()


def load_yaml_mapping(path):
    """Read a YAML file that must hold a mapping; every failure is a FlappingInputError."""
    import yaml

    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except FileNotFoundError:
        raise FlappingInputError(f'{path}: no such file; check the path') from None
    except IsADirectoryError:
        raise FlappingInputError(f'{path}: is a directory, expected a YAML file') from None
    except yaml.YAMLError as exc:
        raise FlappingInputError(f'{path}: not valid YAML ({first_line(exc)}); fix the file') \
            from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FlappingInputError(f'{path}: cannot be read ({exc})') from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise FlappingInputError(
            f'{path}: expected a YAML mapping of names to values, got {type(data).__name__}')
    return data
