"""Measurements to calibrate against, read from CSV and validated (one line per problem).

Two kinds (issue 10):

* force coefficients: columns ``alpha_deg, re, c_l, c_d`` and optionally ``sigma_c_l,
  sigma_c_d`` (standard deviations of the measurement, same units as the coefficients);
* free-flight speeds: columns ``mass, amplitude, re_f`` and exactly one of ``u_prime``
  (U' = U / (l f), stroke-averaged speed) or ``strouhal`` (St = 2A/U'), optionally ``sigma``
  (standard deviation of that column).

Every value must be finite. alpha_deg must lie in [0, 90]; re, mass, amplitude, re_f,
strouhal and the sigmas must be > 0; c_d and u_prime >= 0. c_l may be negative (a measured
lift near 0 or 90 deg scatters around zero). A missing or unknown column, an empty file, or a
row of the wrong length is an error naming the file and line.
"""
import csv
import dataclasses
import math

import numpy as np

from flapping_ros.util.errors import FlappingInputError

COEFFICIENT_COLUMNS = ('alpha_deg', 're', 'c_l', 'c_d')
COEFFICIENT_OPTIONAL = ('sigma_c_l', 'sigma_c_d')
FLIGHT_COLUMNS = ('mass', 'amplitude', 're_f')
FLIGHT_TARGETS = ('u_prime', 'strouhal')
FLIGHT_OPTIONAL = ('sigma',)

# column -> (lower bound, inclusive)
_LOWER = {'alpha_deg': (0.0, True), 're': (0.0, False), 'c_d': (0.0, True),
          'sigma_c_l': (0.0, False), 'sigma_c_d': (0.0, False), 'mass': (0.0, False),
          'amplitude': (0.0, False), 're_f': (0.0, False), 'u_prime': (0.0, True),
          'strouhal': (0.0, False), 'sigma': (0.0, False)}


@dataclasses.dataclass(frozen=True)
class CoefficientData:
    """Measured C_L, C_D at attack angles alpha [rad] and Reynolds numbers Re."""

    alpha: np.ndarray               # [rad], in [0, pi/2]
    re: np.ndarray                  # [-]
    c_l: np.ndarray                 # [-]
    c_d: np.ndarray                 # [-]
    sigma_c_l: 'np.ndarray | None'  # [-] or None (unknown: scaled by the residual variance)
    sigma_c_d: 'np.ndarray | None'
    source: str = 'data'

    def __len__(self):
        return int(self.alpha.size)

    @property
    def has_sigmas(self):
        return self.sigma_c_l is not None


@dataclasses.dataclass(frozen=True)
class FlightData:
    """Measured terminal speeds of free-flying plates at (M, A, Re_f)."""

    mass: np.ndarray
    amplitude: np.ndarray
    re_f: np.ndarray
    target: str                 # 'u_prime' or 'strouhal'
    value: np.ndarray           # the measured U' or St
    sigma: 'np.ndarray | None'  # same units as value, or None
    source: str = 'data'

    def __len__(self):
        return int(self.mass.size)

    @property
    def has_sigmas(self):
        return self.sigma is not None


def read_table(path):
    """(header, rows as lists of str, first data line number) of a CSV file; errors in one line."""
    try:
        with open(path, newline='', encoding='utf-8') as stream:
            lines = [row for row in csv.reader(stream)]
    except FileNotFoundError:
        raise FlappingInputError(f'{path}: no such file; check the path') from None
    except IsADirectoryError:
        raise FlappingInputError(f'{path}: is a directory, expected a CSV file') from None
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise FlappingInputError(f'{path}: cannot be read as CSV ({error})') from None
    numbered = [(i + 1, row) for i, row in enumerate(lines)
                if row and not (len(row) == 1 and not row[0].strip())
                and not row[0].lstrip().startswith('#')]
    if not numbered:
        raise FlappingInputError(f'{path}: empty; expected a header line and data rows')
    header = [name.strip() for name in numbered[0][1]]
    if len(set(header)) != len(header):
        raise FlappingInputError(f'{path}: repeated column names in the header {header}')
    return header, numbered[1:]


def _columns(path, header, rows, allowed):
    data = {name: [] for name in header}
    for line, row in rows:
        if len(row) != len(header):
            raise FlappingInputError(
                f'{path}:{line}: {len(row)} values, the header has {len(header)} columns')
        for name, text in zip(header, row):
            try:
                value = float(text)
            except ValueError:
                raise FlappingInputError(
                    f'{path}:{line}: {name} = {text.strip()!r} is not a number') from None
            if not math.isfinite(value):
                raise FlappingInputError(
                    f'{path}:{line}: {name} = {text.strip()} is not finite; remove the row or '
                    'give a value')
            low = _LOWER.get(name)
            if low is not None and (value < low[0] if low[1] else value <= low[0]):
                sign = '>= 0' if low[1] else '> 0'
                raise FlappingInputError(f'{path}:{line}: {name} = {value:g} must be {sign}')
            if name == 'alpha_deg' and value > 90.0:
                raise FlappingInputError(
                    f'{path}:{line}: alpha_deg = {value:g} is outside [0, 90] deg (fold the '
                    'attack angle onto [0, 90] first: lift is odd, drag even)')
            data[name].append(value)
    if not rows:
        raise FlappingInputError(f'{path}: no data rows below the header')
    return {name: np.array(values) for name, values in data.items()}


def _check_header(path, header, required, optional, one_of=()):
    missing = [name for name in required if name not in header]
    if missing:
        raise FlappingInputError(
            f'{path}: missing column(s) {", ".join(missing)}; expected '
            f'{", ".join(required + one_of)} (optional: {", ".join(optional)})')
    extra = [name for name in header if name not in required + optional + one_of]
    if extra:
        raise FlappingInputError(
            f'{path}: unknown column(s) {", ".join(extra)}; allowed: '
            f'{", ".join(required + one_of + optional)}')


def load_coefficient_csv(path):
    """Read and validate a force-coefficient CSV (see module docstring).

    Returns
    -------
    CoefficientData
        alpha converted to radians.
    """
    header, rows = read_table(path)
    _check_header(path, header, COEFFICIENT_COLUMNS, COEFFICIENT_OPTIONAL)
    sigmas = [name for name in COEFFICIENT_OPTIONAL if name in header]
    if len(sigmas) == 1:
        raise FlappingInputError(
            f'{path}: give both sigma_c_l and sigma_c_d or neither (found only {sigmas[0]})')
    cols = _columns(path, header, rows, COEFFICIENT_COLUMNS + COEFFICIENT_OPTIONAL)
    return CoefficientData(np.radians(cols['alpha_deg']), cols['re'], cols['c_l'], cols['c_d'],
                           cols.get('sigma_c_l'), cols.get('sigma_c_d'), str(path))


def load_flight_csv(path):
    """Read and validate a free-flight CSV (see module docstring).

    Returns
    -------
    FlightData
    """
    header, rows = read_table(path)
    targets = [name for name in FLIGHT_TARGETS if name in header]
    if len(targets) != 1:
        found = ' and '.join(targets) if targets else 'neither'
        raise FlappingInputError(
            f'{path}: give exactly one of the columns u_prime or strouhal (found {found})')
    _check_header(path, header, FLIGHT_COLUMNS, FLIGHT_OPTIONAL, tuple(targets))
    cols = _columns(path, header, rows, FLIGHT_COLUMNS + FLIGHT_TARGETS + FLIGHT_OPTIONAL)
    return FlightData(cols['mass'], cols['amplitude'], cols['re_f'], targets[0],
                      cols[targets[0]], cols.get('sigma'), str(path))
