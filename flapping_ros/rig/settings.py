"""The live rig's parameters: names, defaults, ranges, descriptions and validation (no ROS).

One table, :data:`SIM_PARAMETERS`, describes every parameter of the ``flapping_sim`` node; the
node turns it into ROS ``ParameterDescriptor``s (:mod:`flapping_ros.ros.sim_parameters`), and
:class:`SimSettings`, a frozen dataclass with one attribute per row of the table, validates a
complete set of values (each value, then the combinations: dt divides a quarter stroke
(:data:`flapping_ros.model.integrate.STEP_RULE`), the RK4 step stable).
The nine aerodynamic constants come from
:data:`flapping_ros.model.constants.CONSTANT_SPECS` (radians)
and the rig's dimensions default to :class:`flapping_ros.model.scaling.RigDimensions`.
Dimensionless inputs follow the paper: M = mass, A = amplitude, Re_f = re_f (section 2.2).
"""
import dataclasses
import types

from flapping_ros.model.constants import CONSTANT_SPECS, AeroConstants, check_constant
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, STEP_RULE, check_step
from flapping_ros.model.return_map import rate_bound
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.rig.frames import check_frame_prefix
from flapping_ros.util.errors import FlappingInputError, require_finite

#: RK4 is stable for a decaying mode when step x rate < 2.785 (real axis); keep a margin.
RK4_STEP_RATE_LIMIT = 2.5
#: Fastest forward speed the stability check allows for, in units of A (St = 2A/U' >= 0.1).
SPEED_CAP_PER_AMPLITUDE = 20.0


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: float (closed range [low, high]; ``integer``: whole numbers only)
    or bool."""

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    read_only: bool = False
    kind: str = 'float'
    integer: bool = False
    low_inclusive: bool = True
    validate: object = None     # kind 'string': a function returning the value or raising


    def check(self, value):
        """Return ``value`` converted to the parameter's type, or raise FlappingInputError."""
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise FlappingInputError(f'{self.name} must be true or false, got {value!r}')
            return value
        if self.kind == 'string':
            if not isinstance(value, str):
                raise FlappingInputError(f'{self.name} must be a string, got {value!r}')
            return self.validate(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FlappingInputError(f'{self.name} must be a number, got {value!r}')
        number = require_finite(self.name, value,
                                hint=f'; allowed [{self.low:g}, {self.high:g}]')
        if self.name in CONSTANT_SPECS:
            return check_constant(self.name, number)
        if not self.low_inclusive and number <= self.low:
            raise FlappingInputError(
                f'{self.name} = {number:g} must be > {self.low:g} (allowed ({self.low:g}, '
                f'{self.high:g}]; {self.description.split(";")[0]})')
        if not self.low <= number <= self.high:
            raise FlappingInputError(
                f'{self.name} = {number:g} is out of range [{self.low:g}, {self.high:g}] '
                f'({self.description.split(";")[0]})')
        if self.integer and not number.is_integer():
            raise FlappingInputError(f'{self.name} must be a whole number, got {value!r}')
        return number


_RIG = RigDimensions()


def _constant_specs():
    for name, (default, low, high, _low_inclusive, description) in CONSTANT_SPECS.items():
        yield ParameterSpec(name, default, f'aerodynamic constant {description}; live, at once',
                            low, high)


#: Every parameter of the node, in the order they are declared and reported.
SIM_PARAMETERS = types.MappingProxyType({spec.name: spec for spec in (
    ParameterSpec('re_f', 1.0e4, 'flapping Reynolds number Re_f = rho a f l / mu [-]; '
                  'live, takes effect at once', 1.0e-2, 1.0e7),
    ParameterSpec('amplitude', 1.0, 'heave amplitude A = a / l [-]; live, takes effect at the '
                  'next stroke start (heave position stays continuous)', 1.0e-3, 100.0),
    ParameterSpec('mass', 1.0, 'dimensionless mass M = (m + m11) / (rho l^2) [-]; '
                  'live, takes effect at once', 1.0e-3, 1.0e4),
    ParameterSpec('real_time_factor', 1.0, 'simulated seconds per wall-clock second [-]; live',
                  1.0e-3, 1.0e4),
    ParameterSpec('initial_speed', PAPER_INITIAL_SPEED, "initial horizontal speed v_x'(0) "
                  '[chords per period] at start and after ~/reset (paper: 0.01); live',
                  -100.0, 100.0),
    ParameterSpec('chord', _RIG.chord, 'plate chord l [m]; read-only', 1.0e-4, 10.0,
                  read_only=True),
    ParameterSpec('span', _RIG.span, 'plate span s [m] (forces are for the whole span); '
                  'read-only', 1.0e-4, 100.0, read_only=True),
    ParameterSpec('frequency', _RIG.frequency, 'flapping frequency f [Hz]; read-only',
                  1.0e-3, 1.0e3, read_only=True),
    ParameterSpec('density', _RIG.density, 'fluid density rho [kg/m^3]; read-only',
                  1.0e-3, 2.0e4, read_only=True),
    ParameterSpec('dt', 1.0e-3, f'fixed RK4 physics step [flapping periods]; {STEP_RULE}; '
                  'read-only', 1.0e-5, 0.05, read_only=True),
    ParameterSpec('publish_rate_hz', 1000.0, 'rate of odom, wrench/* and /clock [Hz, wall '
                  'clock]; live (does not change the trajectory)', 1.0, 2000.0),
    ParameterSpec('diagnostics_rate_hz', 2.0, 'rate of the diagnostics topic [Hz, wall '
                  'clock]; live', 0.1, 50.0),
    ParameterSpec('force_noise_std', 0.0, 'standard deviation of the white Gaussian noise '
                  'added to each x and z component of the published wrench/lift and '
                  'wrench/drag [N] (wrench/aero = their sum); never to the physics; live',
                  0.0, 1.0e3),
    ParameterSpec('force_bias', 0.0, 'bias added to each x and z component of the published '
                  'wrench/lift and wrench/drag [N] (wrench/aero = their sum, so 2 x bias); '
                  'never to the physics; live', -1.0e3, 1.0e3),
    ParameterSpec('noise_seed', 0.0, 'seed of the force noise, a whole number [-]: the noise '
                  'of the state at physics step n is numpy.random.default_rng([noise_seed, '
                  'n]).standard_normal(4), so a re-run reproduces it; live', 0.0,
                  float(2 ** 32 - 1), integer=True),
    ParameterSpec('publish_clock', True, 'publish the simulation time on /clock; read-only '
                  '(false: no /clock publisher exists; turn it off for all but one of several '
                  'rigs side by side)', read_only=True, kind='bool'),
    ParameterSpec('frame_prefix', '', 'prepended as is to the frame ids of every message '
                  '(odom header and child, wrench headers): "rig2/" gives rig2/odom and '
                  'rig2/plate; default: the node namespace without its leading slash plus "/" '
                  '("" at the root); empty or ending in "/", no leading "/"; read-only',
                  read_only=True, kind='string', validate=check_frame_prefix),
    ParameterSpec('pose_covariance', 1.0e-9, 'variance on each diagonal entry of odom\'s pose '
                  'covariance [m^2 for x, y, z; rad^2 for the rotations, whose true value is '
                  'exactly 0: the plate does not rotate]; off-diagonal 0; live', 0.0, 1.0e6,
                  low_inclusive=False),
    ParameterSpec('twist_covariance', 1.0e-9, 'variance on each diagonal entry of odom\'s '
                  'twist covariance [m^2/s^2 for the linear, rad^2/s^2 for the angular '
                  'velocity, whose true value is exactly 0]; off-diagonal 0; live', 0.0, 1.0e6,
                  low_inclusive=False),
    ParameterSpec('markers_rate_hz', 30.0, 'rate of the markers (MarkerArray) and of odom -> '
                  'plate on /tf [Hz, wall clock]; sent from the latest published state, '
                  'outside the physics loop; 0 turns both off; live', 0.0, 100.0),
    ParameterSpec('marker_force_scale', 0.05, 'length of the lift and drag arrows per newton '
                  '[m/N] (arrow = scale x the force published on wrench/lift, wrench/drag); '
                  'live', 0.0, 1.0e3, low_inclusive=False),
    ParameterSpec('trail_strokes', 3.0, 'the path trail marker covers the last this many '
                  'strokes, a whole number [-]; 0: no trail; live', 0.0, 1000.0, integer=True),
    *_constant_specs(),
)})

#: Parameters whose change takes effect only at the next stroke start.
AT_STROKE_START = frozenset({'amplitude'})


class _SettingsMethods:
    """What every :class:`SimSettings` can do besides holding its values (see there)."""

    __slots__ = ()

    def __post_init__(self):
        for spec in SIM_PARAMETERS.values():   # each value, converted to its type
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name)))
        self._check_combinations()

    @classmethod
    def from_mapping(cls, values=None):
        """Settings from ``{name: value}`` (the defaults for names not given).

        Raises
        ------
        FlappingInputError
            For an unknown name or a bad value, with a one-line reason.
        """
        values = dict(values or {})
        unknown = [name for name in values if name not in SIM_PARAMETERS]
        if unknown:
            raise FlappingInputError(
                f'unknown parameter {unknown[0]!r}; known: {", ".join(SIM_PARAMETERS)}')
        return cls(**values)

    def _check_combinations(self):
        dt = check_step(self.dt)     # every stroke start and reversal on a step
        ratio = self.step_rate_product()
        if not ratio <= RK4_STEP_RATE_LIMIT:
            raise FlappingInputError(
                f'dt = {dt:g} is too large for mass = {self.mass:g}, amplitude = '
                f'{self.amplitude:g}, re_f = {self.re_f:g} (step x rate = {ratio:.3g} > '
                f'{RK4_STEP_RATE_LIMIT}, RK4 would be unstable); use a smaller dt or a larger '
                'mass or re_f')

    def step_rate_product(self):
        """dt times the largest linearised rate of eq. 2.3 the plate can meet (RK4 stability)."""
        speed = max(SPEED_CAP_PER_AMPLITUDE * self.amplitude, abs(self.initial_speed))
        return self.dt * float(rate_bound(speed, self.mass, self.amplitude, self.re_f,
                                          constants=self.constants))

    def value(self, name):
        """The value of the parameter called ``name`` (for loops over the table)."""
        if name not in SIM_PARAMETERS:
            raise KeyError(name)
        return getattr(self, name)

    def as_dict(self):
        """All values as a plain dict, in :data:`SIM_PARAMETERS` order."""
        return {name: getattr(self, name) for name in SIM_PARAMETERS}

    def replace(self, **changes):
        """A validated copy with some values changed (FlappingInputError on a bad one)."""
        unknown = [name for name in changes if name not in SIM_PARAMETERS]
        if unknown:
            raise FlappingInputError(
                f'unknown parameter {unknown[0]!r}; known: {", ".join(SIM_PARAMETERS)}')
        return dataclasses.replace(self, **changes)

    def differences(self, other):
        """Names whose values differ between ``self`` and ``other``."""
        return [name for name in SIM_PARAMETERS if getattr(self, name) != getattr(other, name)]

    @property
    def constants(self):
        """The nine aerodynamic constants as an :class:`AeroConstants`."""
        return AeroConstants(**{name: getattr(self, name) for name in CONSTANT_SPECS})

    @property
    def rig(self):
        """The rig's dimensions as a :class:`RigDimensions` (SI conversions)."""
        return RigDimensions(self.chord, self.span, self.frequency, self.density)

    @property
    def steps_per_period(self):
        """Physics steps per flapping period, 1/dt (an integer, a multiple of 4)."""
        return round(1.0 / self.dt)


#: A complete, validated, immutable set of the node's parameter values: a frozen dataclass
#: with one attribute per row of :data:`SIM_PARAMETERS` (``settings.re_f``), built from that
#: table so that it stays the one list of parameters. ``SimSettings()`` holds the defaults,
#: ``SimSettings(re_f=100.0)`` or ``SimSettings.from_mapping({...})`` validated values, and
#: ``settings.replace(re_f=100.0)`` a validated copy; a bad value raises FlappingInputError
#: with a one-line reason.
SimSettings = dataclasses.make_dataclass(
    'SimSettings',
    [(spec.name, object, dataclasses.field(default=spec.default))
     for spec in SIM_PARAMETERS.values()],
    bases=(_SettingsMethods,), frozen=True, namespace={"__module__": __name__})
SimSettings.__doc__ = (
    'A complete, validated, immutable set of the ``flapping_sim`` parameters (one attribute '
    'per row of SIM_PARAMETERS; see the module docstring).')
