"""The numbers behind Figs. 2 and 3 of the paper (coefficients, trajectories, terminal states).

Every function calls the model core (coefficients, integrate, return_map, stability); nothing
here re-states an equation. Plain numpy/scipy, no ROS.
"""
import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from flapping_ros.model.coefficients import (
    attached_drag,
    attached_lift,
    drag_coefficient,
    lift_coefficient,
    separated_drag,
    separated_lift,
)
from flapping_ros.model.constants import PAPER
from flapping_ros.model.growth_fit import fit_growth, fitted_tau_prime
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, reference_run
from flapping_ros.model.return_map import terminal_states_batch
from flapping_ros.model.stability import tau_prime
from flapping_ros.util.progress import Progress, map_tasks

#: The Re_f of Fig. 3(a, b).
TRAJECTORY_RE_F = (10.0, 1.0e2, 1.0e3, 1.0e4, 1.0e5)
#: Re of Fig. 2(d, e) and the Re of the curves of Fig. 2(f).
TRANSECT_RE = 1.0e3
RATIO_RE = (1.0e1, 1.0e2, 1.0e3, 1.0e4, 1.0e5)


# --- Fig. 2 -------------------------------------------------------------------------------
@dataclasses.dataclass
class CoefficientMaps:
    """C_L, C_D over alpha [rad] x Re, shaped (len(re), len(alpha))."""

    alpha: np.ndarray
    re: np.ndarray
    lift: np.ndarray
    drag: np.ndarray


def coefficient_maps(*, constants=PAPER, n_alpha=181, n_re=161, re_range=(10.0, 1.0e5)):
    """Fig. 2(b, c): eq. 2.4 on alpha in [0, 90 deg] and log-spaced Re."""
    alpha = np.linspace(0.0, 0.5 * math.pi, n_alpha)
    re = np.geomspace(*re_range, n_re)
    aa, rr = np.meshgrid(alpha, re)
    return CoefficientMaps(alpha, re, lift_coefficient(aa, rr, constants=constants),
                           drag_coefficient(aa, rr, constants=constants))


def transects(*, constants=PAPER, re=TRANSECT_RE, n_alpha=361):
    """Fig. 2(d, e): C_L, C_D at one Re with the attached and separated forms of eq. 2.4."""
    alpha = np.linspace(0.0, 0.5 * math.pi, n_alpha)
    return {
        're': float(re), 'alpha': alpha,
        'lift': lift_coefficient(alpha, re, constants=constants),
        'drag': drag_coefficient(alpha, re, constants=constants),
        'lift_attached': attached_lift(alpha, constants=constants),
        'lift_separated': separated_lift(alpha, constants=constants),
        'drag_attached': attached_drag(alpha, re, constants=constants),
        'drag_separated': separated_drag(alpha, re, constants=constants),
    }


def equilibrium_angles(re, *, constants=PAPER, n_scan=2000):
    """Fig. 2(f): attack angles in (0, 90 deg) [rad] where C_L/C_D = cot(alpha) at this Re.

    Roots of C_L sin(alpha) - C_D cos(alpha) (the horizontal force balance of the paper's
    equilibrium analysis at steady v_y); the trivial root alpha = 90 deg (stationary) is left
    out.
    """
    def balance(alpha):
        return (lift_coefficient(alpha, re, constants=constants) * np.sin(alpha)
                - drag_coefficient(alpha, re, constants=constants) * np.cos(alpha))

    grid = np.linspace(1e-4, 0.5 * math.pi - 1e-4, n_scan)
    values = balance(grid)
    roots = []
    for i in np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]:
        roots.append(brentq(balance, grid[i], grid[i + 1], xtol=1e-14))
    return np.array(roots)


# --- Fig. 3 -------------------------------------------------------------------------------
def _trajectory(mass, amplitude, re_f, t_end, v0, c, per_period):
    t_eval = np.linspace(0.0, t_end, int(round(t_end * per_period)) + 1)
    run = reference_run(mass, amplitude, re_f, t_end, v0=v0, constants=c, t_eval=t_eval)
    return run.t, run.y[0], run.y[1]


@dataclasses.dataclass
class Trajectories:
    """Fig. 3(a, b): brute-force runs (solve_ivp, rtol 1e-10) from v_x'(0) = v0."""

    re_f: np.ndarray
    t: list
    x: list
    v: list
    fits: list               # GrowthFit per Re_f (early-time line through ln v_x')


def trajectories(mass=1.0, amplitude=1.0, re_f=TRAJECTORY_RE_F, t_end=30.0, *, constants=PAPER,
                 v0=PAPER_INITIAL_SPEED, per_period=40, workers=1, progress=False):
    """Reference runs for each Re_f and their early-time growth fits.

    On ``workers`` processes (default 1: this process; None: every core); a progress bar on
    stderr if ``progress``.
    """
    re_f = np.asarray(re_f, dtype=float)
    tasks = [(mass, amplitude, float(r), t_end, v0, constants, per_period) for r in re_f[::-1]]
    bar = Progress(len(tasks), 'Fig. 3 trajectories', enabled=progress)
    try:
        runs = map_tasks(_trajectory, tasks, workers=workers, progress=bar)[::-1]
    finally:
        bar.close()
    fits = [fit_growth(t, v) for t, _, v in runs]
    return Trajectories(re_f, [r[0] for r in runs], [r[1] for r in runs], [r[2] for r in runs],
                        fits)


def _fit_task(mass, amplitude, re_f, c, v0):
    return fitted_tau_prime(mass, amplitude, re_f, constants=c, v0=v0).tau_prime


@dataclasses.dataclass
class TerminalCurve:
    """Fig. 3(c, e, f) against Re_f: terminal states (return map) and tau' (Floquet, fits)."""

    re_f: np.ndarray
    strouhal: np.ndarray
    re_u: np.ndarray
    mean_speed: np.ndarray
    tau_prime: np.ndarray          # exact Floquet
    fit_re_f: np.ndarray           # where brute-force fits were made (the paper's way)
    fit_tau_prime: np.ndarray

    def write_csv(self, path):
        np.savetxt(path, np.column_stack([self.re_f, self.strouhal, self.re_u, self.mean_speed,
                                          self.tau_prime]),
                   delimiter=',', header='re_f,strouhal,re_u,mean_speed,tau_prime_floquet',
                   comments='', fmt='%.12g')
        return path


def terminal_curve(mass=1.0, amplitude=1.0, re_f_range=(10.0, 1.0e5), *, n=121, constants=PAPER,
                   v0=PAPER_INITIAL_SPEED, n_fits=13, workers=1, progress=False):
    """St, Re_U (from v_x'(0) = v0) and tau' over log-spaced Re_f; tau' also fitted to runs."""
    re_f = np.geomspace(*re_f_range, n)
    batch = terminal_states_batch(mass, amplitude, re_f, constants=constants, v0=v0)
    fit_re_f = np.geomspace(*re_f_range, n_fits)
    bar = Progress(n_fits, 'Fig. 3 tau\' fits', enabled=progress)
    try:
        fitted = map_tasks(_fit_task,
                           [(mass, amplitude, float(r), constants, v0) for r in fit_re_f],
                           workers=workers, progress=bar)
    finally:
        bar.close()
    return TerminalCurve(re_f, np.asarray(batch.strouhal), np.asarray(batch.re_u),
                         np.asarray(batch.mean_speed),
                         np.asarray(tau_prime(mass, amplitude, re_f, constants=constants)),
                         fit_re_f,
                         np.asarray(fitted, dtype=float))
