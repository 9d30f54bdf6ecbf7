"""Everything the model says about one plate (M, A, Re_f), and St over arrays of plates.

:func:`solve` answers "what does this plate do?": the stability of the stationary state
(Floquet multiplier, tau', paper section 5), the critical Re_f* (eq. 5.2 and exact), every
flight branch (fixed points of the half-stroke map) and the state reached from v_x'(0) = v0.
:func:`strouhal` is the terminal Strouhal number St = 2A/U' for arrays of plates (numpy
broadcasting of M, A and Re_f). Both are plain numpy/scipy (no ROS), and the command
``flapping-ros solve`` prints what :func:`solve` returns.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.return_map import (
    SPEED_RANGE,
    FlightBranch,
    check_solver_inputs,
    terminal_state,
    terminal_states_batch,
)
from flapping_ros.model.stability import (
    critical_re_f,
    critical_re_f_eq_5_2,
    stationary_log_multiplier,
    stationary_multiplier,
    tau_prime,
    tau_prime_eq_5_3,
)
from flapping_ros.util.errors import FlappingInputError


def strouhal(mass: npt.ArrayLike, amplitude: npt.ArrayLike, re_f: npt.ArrayLike, *,
             constants: AeroConstants = PAPER,
             v0: float = PAPER_INITIAL_SPEED) -> float | np.ndarray:
    """Terminal Strouhal number St = 2A/U' of plates started at v_x'(0) = v0.

    The plate moves stroke by stroke from v0 to the nearest fixed point of the half-stroke
    map (:func:`flapping_ros.model.return_map.terminal_states_batch`, the same rule as
    :func:`flapping_ros.model.return_map.terminal_state`); St is 2A over the stroke-averaged
    speed U' of that flight state.

    Parameters
    ----------
    mass : float or array_like
        Dimensionless mass M = (m + m11) / (rho l^2) [-], > 0.
    amplitude : float or array_like
        Dimensionless heave amplitude A = a / l [-], > 0.
    re_f : float or array_like
        Flapping Reynolds number Re_f = rho a f l / mu [-], > 0.
    constants : AeroConstants, optional
        The nine constants of eq. 2.4 (default: the paper's).
    v0 : float, optional
        Initial forward speed v_x'(0) [chords per period] (paper: 0.01); 0 < v0 < 20 A.

    Returns
    -------
    float or numpy.ndarray
        St [-], shaped like the broadcast inputs (a float for scalar inputs). ``inf`` where
        the plate ends stationary (U' = 0), ``nan`` where no state was found.

    Raises
    ------
    FlappingInputError
        An input is not finite and > 0, A/M or Re_f is outside the solver's range, or v0 is
        out of range (one line saying which).

    Examples
    --------
    >>> from flapping_ros import strouhal
    >>> round(strouhal(1.0, 1.0, 1.0e4), 2)
    0.19
    >>> strouhal(1.0, 1.0, 5.0)      # far below Re_f* = 25: the plate stays put
    inf
    >>> strouhal([1.0, 2.0], 1.0, [[5.0], [1.0e4]]).shape
    (2, 2)
    """
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (mass, amplitude, re_f)))
    for m, a, r in zip(*(x.ravel() for x in arrays)):
        check_solver_inputs(m, a, r)
    if not (isinstance(v0, (int, float)) and math.isfinite(v0) and v0 > 0):
        raise FlappingInputError(f'initial speed v0 must be finite and > 0, got {v0!r}')
    shape = arrays[0].shape
    if arrays[0].size == 0:
        return np.empty(shape)
    if v0 >= SPEED_RANGE[1] * float(np.min(arrays[1])):
        raise FlappingInputError(
            f'initial speed v0 = {v0:g} must be below {SPEED_RANGE[1]:g} A '
            f'(= {SPEED_RANGE[1] * float(np.min(arrays[1])):g} for the smallest A)')
    result = terminal_states_batch(*arrays, constants=constants, v0=v0).strouhal
    return float(result) if result.ndim == 0 else np.asarray(result)


@dataclasses.dataclass(frozen=True)
class Solution:
    """Everything :func:`solve` finds for one plate (dimensionless; see :func:`solve`)."""

    mass: float                       #: M [-]
    amplitude: float                  #: A [-]
    re_f: float                       #: Re_f [-]
    v0: float                         #: initial speed v_x'(0) [chords per period]
    constants: AeroConstants          #: the constants of eq. 2.4 used
    stationary_stable: bool           #: half-stroke multiplier of v_x' = 0 below 1
    stationary_multiplier: float      #: lambda_0 [-] (inf if it overflows)
    log_multiplier: float             #: ln lambda_0 [-]
    tau_prime: float                  #: exact growth (> 0) / decay (< 0) time [periods]
    tau_prime_eq_5_3: float           #: the paper's closed form eq. 5.3 [periods]
    re_f_star: float                  #: exact critical Re_f* [-]
    re_f_star_eq_5_2: float           #: the paper's eq. 5.2 [-]
    branches: tuple[FlightBranch, ...]  #: every flight branch, slowest first
    terminal: FlightBranch | None     #: the branch reached from v0 (None: stationary)
    strouhal: float                   #: St = 2A/U' reached from v0 (inf stationary, nan undecided)
    linear_half_strokes: float | None  #: half strokes of linear growth/decay before the map
    undetermined: str | None          #: why no state can be given (None: it can)

    def as_dict(self) -> dict:
        """The JSON-ready dict ``flapping-ros solve --json`` prints."""
        return {
            'inputs': {'mass': self.mass, 'amplitude': self.amplitude, 're_f': self.re_f,
                       'v0': self.v0, 'constants': self.constants.as_dict()},
            'stationary': {
                'stable': self.stationary_stable,
                'multiplier': self.stationary_multiplier,
                'log_multiplier': self.log_multiplier,
                'tau_prime': self.tau_prime,
                'tau_prime_eq_5_3': self.tau_prime_eq_5_3,
            },
            're_f_star': self.re_f_star,
            're_f_star_eq_5_2': self.re_f_star_eq_5_2,
            'branches': [b.as_dict() for b in self.branches],
            'terminal': None if self.terminal is None else self.terminal.as_dict(),
            'strouhal': self.strouhal,
            'linear_half_strokes': self.linear_half_strokes,
            'undetermined': self.undetermined,
        }


def solve(mass: float, amplitude: float, re_f: float, *, constants: AeroConstants = PAPER,
          v0: float = PAPER_INITIAL_SPEED,
          progress: Callable[[str], None] | None = None) -> Solution:
    """Stability, Re_f*, every flight branch and the terminal state of one plate.

    Parameters
    ----------
    mass : float
        Dimensionless mass M = (m + m11) / (rho l^2) [-], > 0.
    amplitude : float
        Dimensionless heave amplitude A = a / l [-], > 0.
    re_f : float
        Flapping Reynolds number Re_f = rho a f l / mu [-], > 0.
    constants : AeroConstants, optional
        The nine constants of eq. 2.4 (default: the paper's).
    v0 : float, optional
        Initial forward speed v_x'(0) [chords per period] (paper: 0.01), > 0.
    progress : callable, optional
        Called with one line of text at each stage of the branch search (None: silent).

    Returns
    -------
    Solution
        Frozen dataclass: stationary stability (multiplier lambda_0 [-], tau' [periods],
        eq. 5.3), Re_f* [-] (exact and eq. 5.2), ``branches`` (each with U' [chords per
        period], St [-], Re_U [-], multiplier, stability), ``terminal`` and ``strouhal``
        reached from v0. :meth:`Solution.as_dict` gives the CLI's JSON.

    Raises
    ------
    FlappingInputError
        An input is not finite and > 0, or A/M or Re_f is outside the solver's range.

    Examples
    --------
    >>> from flapping_ros import solve
    >>> s = solve(1.0, 1.0, 1.0e4)
    >>> s.stationary_stable, round(s.re_f_star_eq_5_2, 9)   # unstable above Re_f* = 25
    (False, 25.0)
    >>> [b.stable for b in s.branches]
    [True]
    >>> s.strouhal == s.terminal.strouhal
    True
    """
    state = terminal_state(mass, amplitude, re_f, constants=constants, v0=v0,
                           progress=progress)
    mass, amplitude, re_f = check_solver_inputs(mass, amplitude, re_f)
    return Solution(
        mass=mass, amplitude=amplitude, re_f=re_f, v0=float(v0), constants=constants,
        stationary_stable=state.stationary_stable,
        stationary_multiplier=stationary_multiplier(mass, amplitude, re_f, constants=constants),
        log_multiplier=float(stationary_log_multiplier(mass, amplitude, re_f,
                                                       constants=constants)),
        tau_prime=tau_prime(mass, amplitude, re_f, constants=constants),
        tau_prime_eq_5_3=float(tau_prime_eq_5_3(mass, amplitude, re_f, constants=constants)),
        re_f_star=critical_re_f(constants=constants),
        re_f_star_eq_5_2=critical_re_f_eq_5_2(constants=constants),
        branches=tuple(state.all_branches), terminal=state.branch, strouhal=state.strouhal,
        linear_half_strokes=state.linear_half_strokes, undetermined=state.undetermined)
