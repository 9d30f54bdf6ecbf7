"""flapping_ros: a live ROS 2 heaving-plate rig and the quasi-steady model behind it.

Paper: O. Pomerenk and L. Ristroph, "Quasi-steady aerodynamics predicts the dynamics of
flapping locomotion" (equation numbers in docstrings refer to it).

The notebook API is importable from here; the names are loaded lazily (PEP 562), so
``import flapping_ros`` (and the record/replay nodes) imports neither numpy, scipy nor
matplotlib until a name is used::

    >>> from flapping_ros import solve, strouhal, PAPER_CONSTANTS
    >>> round(strouhal(1.0, 1.0, 1.0e4, constants=PAPER_CONSTANTS), 2)
    0.19

Every model function takes the three inputs in the order ``(mass, amplitude, re_f)`` and
the constants as the keyword ``constants=``. See docs/model.md.
"""
from __future__ import annotations

import importlib

__version__ = '0.1.0'

#: public name -> (module, attribute in it)
_PUBLIC = {
    'solve': ('flapping_ros.model.solution', 'solve'),
    'Solution': ('flapping_ros.model.solution', 'Solution'),
    'strouhal': ('flapping_ros.model.solution', 'strouhal'),
    'terminal_state': ('flapping_ros.model.return_map', 'terminal_state'),
    'TerminalState': ('flapping_ros.model.return_map', 'TerminalState'),
    'flight_branches': ('flapping_ros.model.return_map', 'flight_branches'),
    'FlightBranch': ('flapping_ros.model.return_map', 'FlightBranch'),
    'tau_prime': ('flapping_ros.model.stability', 'tau_prime'),
    'critical_re_f': ('flapping_ros.model.stability', 'critical_re_f'),
    'floquet_critical_re_f': ('flapping_ros.model.stability', 'floquet_critical_re_f'),
    'reference_run': ('flapping_ros.model.integrate', 'reference_run'),
    'AeroConstants': ('flapping_ros.model.constants', 'AeroConstants'),
    'PAPER_CONSTANTS': ('flapping_ros.model.constants', 'PAPER'),
    'RigDimensions': ('flapping_ros.model.scaling', 'RigDimensions'),
    'FlappingInputError': ('flapping_ros.util.errors', 'FlappingInputError'),
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    """Import a public name on first use (PEP 562) and cache it in the package."""
    try:
        module, attribute = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}') from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
