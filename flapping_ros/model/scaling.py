"""Conversions between the dimensionless model and a dimensional rig (SI units, paper section 2.2).

Re_f = rho a f l / mu,  M = (m + m11) / (rho l^2),  A = a / l,
t = t' / f,  x = x' l,  v = v' l f,  force per unit span = F' rho l^3 f^2,  force = that times span.
m and m11 are per unit span [kg/m]; the plate's total mass is m times the span.
"""
import dataclasses

from flapping_ros.util.errors import require_finite, require_positive_finite


@dataclasses.dataclass(frozen=True)
class RigDimensions:
    """The rig's size and fluid, which turn dimensionless outputs into SI values.

    Defaults: a 5 cm x 25 cm plate flapping at 1 Hz in water.

    Parameters
    ----------
    chord : float
        Chord l [m].
    span : float
        Span s [m].
    frequency : float
        Flapping frequency f [Hz].
    density : float
        Fluid density rho [kg/m^3].

    Examples
    --------
    >>> from flapping_ros import RigDimensions
    >>> rig = RigDimensions()
    >>> rig.speed_scale                           # l f [m/s] per chord per period
    0.05
    >>> round(rig.viscosity(1.0, 2500.0), 12)     # mu = rho a f l / Re_f [Pa s]: water
    0.001
    """

    chord: float = 0.05
    span: float = 0.25
    frequency: float = 1.0
    density: float = 1000.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name,
                               require_positive_finite(field.name, getattr(self, field.name)))

    # --- scales -------------------------------------------------------------------------
    @property
    def time_scale(self):
        """1/f [s] per dimensionless time unit (one flapping period)."""
        return 1.0 / self.frequency

    @property
    def length_scale(self):
        """l [m] per dimensionless length unit."""
        return self.chord

    @property
    def speed_scale(self):
        """l f [m/s] per dimensionless speed unit."""
        return self.chord * self.frequency

    @property
    def force_scale(self):
        """rho l^3 f^2 s [N] per dimensionless force (per unit span) unit, for the whole span."""
        return self.density * self.chord ** 3 * self.frequency ** 2 * self.span

    # --- dimensionless inputs -> physical quantities --------------------------------------
    def amplitude_m(self, amplitude):
        """Heave amplitude a = A l [m]."""
        return amplitude * self.chord

    def viscosity(self, amplitude, re_f):
        """Dynamic viscosity mu = rho a f l / Re_f [Pa s] that gives this Re_f."""
        return self.density * self.amplitude_m(amplitude) * self.frequency * self.chord / re_f

    def effective_mass_per_span(self, mass):
        """m + m11 = M rho l^2 [kg/m]."""
        return mass * self.density * self.chord ** 2

    def effective_mass(self, mass):
        """(m + m11) times the span [kg]: the inertia of the horizontal motion."""
        return self.effective_mass_per_span(mass) * self.span


def dimensionless_inputs(chord, frequency, density, viscosity, amplitude_m, plate_mass_per_span,
                         added_mass_per_span=0.0):
    """(M, A, Re_f) of a physical rig, all inputs SI (masses per unit span [kg/m]).

    The edgewise added mass m11 of a thin plate is small; it defaults to 0.
    """
    chord = require_positive_finite('chord', chord)
    frequency = require_positive_finite('frequency', frequency)
    density = require_positive_finite('density', density)
    viscosity = require_positive_finite('viscosity', viscosity)
    amplitude_m = require_positive_finite('amplitude_m', amplitude_m)
    total = require_finite('plate mass + added mass',
                           float(plate_mass_per_span) + float(added_mass_per_span), above=0.0)
    mass = total / (density * chord ** 2)
    amplitude = amplitude_m / chord
    re_f = density * amplitude_m * frequency * chord / viscosity
    return mass, amplitude, re_f

