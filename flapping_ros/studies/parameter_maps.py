"""The parameter maps of Fig. 4 (paper section 4): St, tau', Re_f*(M, A) and A tau'*/M.

* St(M, A, Re_f): terminal state reached from v_x'(0) = 0.01, by the half-stroke return map
  (:func:`flapping_ros.model.return_map.terminal_states_batch`), in chunks on ``workers`` processes.
* tau'(M, A, Re_f): exact Floquet growth/decay time of the stationary state
  (:func:`flapping_ros.model.stability.tau_prime`).
* Re_f*(M, A): where the Floquet tau' changes sign, found numerically for each (M, A) by a
  root solve of ln lambda_0 over Re_f
  (:func:`flapping_ros.model.stability.floquet_critical_re_f`); compare eq. 5.2.
* A tau'*/M at Re_f = 1e5 over (M, A) (eq. 5.3 predicts 2.5).

No ROS import; usable in a notebook.
"""
import dataclasses
import json
import os
import time

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.return_map import terminal_states_batch
from flapping_ros.model.stability import floquet_critical_re_f, tau_prime
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.jsonio import json_ready
from flapping_ros.util.progress import Progress, map_tasks

#: The paper's Fig. 4 inputs.
PAPER_MASSES = (0.1, 1.0, 10.0)
AMPLITUDE_RANGE = (0.1, 10.0)
RE_F_RANGE = (10.0, 1.0e5)
MASS_RANGE = (0.1, 10.0)
TAU_STAR_RE_F = 1.0e5
@dataclasses.dataclass
class ParameterMaps:
    """Fig. 4 data. Arrays of St etc. are shaped (len(masses), len(amplitudes), len(re_f))."""

    masses: np.ndarray
    amplitudes: np.ndarray
    re_f: np.ndarray
    strouhal: np.ndarray          # inf: ends stationary; nan: no fixed point found
    mean_speed: np.ndarray        # U' [chords per period]
    re_u: np.ndarray
    multiplier: np.ndarray        # of the branch reached
    tau_prime: np.ndarray         # exact Floquet tau' [periods]
    map_masses: np.ndarray        # axes of the (M, A) maps, panels (c) and (d)
    map_amplitudes: np.ndarray
    re_f_star: np.ndarray         # (len(map_masses), len(map_amplitudes))
    tau_star_scaled: np.ndarray   # A tau'*/M at Re_f = tau_star_re_f, same shape
    tau_star_re_f: float
    seconds: float                # wall time of the St maps

    def summary(self):
        """Headline numbers of the maps (JSON-ready)."""
        st_top = self.strouhal[:, :, -1]
        finite = np.isfinite(self.re_f_star)
        return {
            'grid': [int(self.masses.size), int(self.amplitudes.size), int(self.re_f.size)],
            'st_at_max_re_f': {'re_f': float(self.re_f[-1]),
                               'min': _finite_stat(np.min, st_top),
                               'max': _finite_stat(np.max, st_top)},
            'stationary_fraction': float(np.mean(np.isinf(self.strouhal))),
            'not_found_fraction': float(np.mean(np.isnan(self.strouhal))),
            're_f_star': {'min': float(np.min(self.re_f_star[finite])) if finite.any() else None,
                          'max': float(np.max(self.re_f_star[finite])) if finite.any() else None},
            'a_tau_star_over_m': {'re_f': self.tau_star_re_f,
                                  'min': _finite_stat(np.min, self.tau_star_scaled),
                                  'max': _finite_stat(np.max, self.tau_star_scaled)},
            'seconds_st_maps': self.seconds,
        }

    def write(self, directory):
        """Write fig4_maps.csv (St, tau' per (M, A, Re_f)), fig4_mass_amplitude.csv, fig4.json."""
        os.makedirs(directory, exist_ok=True)
        m, a, r = np.meshgrid(self.masses, self.amplitudes, self.re_f, indexing='ij')
        columns = [m, a, r, self.strouhal, self.mean_speed, self.re_u, self.multiplier,
                   self.tau_prime]
        header = 'mass,amplitude,re_f,strouhal,mean_speed,re_u,multiplier,tau_prime'
        paths = [os.path.join(directory, 'fig4_maps.csv'),
                 os.path.join(directory, 'fig4_mass_amplitude.csv'),
                 os.path.join(directory, 'fig4.json')]
        np.savetxt(paths[0], np.column_stack([x.ravel() for x in columns]), delimiter=',',
                   header=header, comments='', fmt='%.10g')
        mm, aa = np.meshgrid(self.map_masses, self.map_amplitudes, indexing='ij')
        np.savetxt(paths[1], np.column_stack([mm.ravel(), aa.ravel(), self.re_f_star.ravel(),
                                              self.tau_star_scaled.ravel()]),
                   delimiter=',', header='mass,amplitude,re_f_star,a_tau_star_over_m',
                   comments='', fmt='%.12g')
        with open(paths[2], 'w', encoding='utf-8') as stream:
            json.dump(json_ready(self.summary()), stream, indent=2, allow_nan=False)
        return paths


def _finite_stat(func, values):
    values = np.asarray(values)[np.isfinite(values)]
    return float(func(values)) if values.size else None


def _terminal_chunk(mass, amplitudes, re_f, c, v0):
    batch = terminal_states_batch(mass, amplitudes[:, None], re_f[None, :], constants=c, v0=v0)
    return batch.strouhal, batch.mean_speed, batch.re_u, batch.multiplier


def check_axis(name, values):
    """A non-empty 1-D array of finite positive numbers, or a FlappingInputError."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values) & (values > 0)):
        raise FlappingInputError(f'{name} must be finite numbers > 0, got {values.tolist()}')
    return values


def compute_parameter_maps(masses=PAPER_MASSES, amplitudes=None, re_f=None, map_masses=None,
                           map_amplitudes=None, *, constants=PAPER, v0=PAPER_INITIAL_SPEED,
                           tau_star_re_f=TAU_STAR_RE_F, workers=1, progress=False,
                           rows_per_task=2):
    """All of Fig. 4. Defaults: the paper's M in {0.1, 1, 10}, 64 log-spaced A in [0.1, 10]
    and Re_f in [10, 1e5], and a 64 x 64 (M, A) grid over [0.1, 10]^2 for panels (c), (d).

    The St maps run on ``workers`` processes (default 1: this process; None: all cores) in chunks of
    ``rows_per_task`` amplitudes; ``progress`` shows a text bar on stderr.
    """
    masses = check_axis('masses', masses)
    amplitudes = check_axis('amplitudes', np.geomspace(*AMPLITUDE_RANGE, 64)
                            if amplitudes is None else amplitudes)
    re_f = check_axis('re_f', np.geomspace(*RE_F_RANGE, 64) if re_f is None else re_f)
    map_masses = check_axis('map_masses', np.geomspace(*MASS_RANGE, 64)
                            if map_masses is None else map_masses)
    map_amplitudes = check_axis('map_amplitudes', amplitudes if map_amplitudes is None
                                else map_amplitudes)
    tasks, weights, where = [], [], []
    for i, m in enumerate(masses):
        for start in range(0, amplitudes.size, rows_per_task):
            rows = slice(start, min(start + rows_per_task, amplitudes.size))
            tasks.append((float(m), amplitudes[rows], re_f, constants, v0))
            weights.append(len(amplitudes[rows]) * re_f.size)
            where.append((i, rows))
    # Stiffest (largest A/M, most RK4 steps) first, so the cores finish together.
    order = sorted(range(len(tasks)), key=lambda k: -tasks[k][1].max() / tasks[k][0])
    tasks = [tasks[k] for k in order]
    weights = [weights[k] for k in order]
    where = [where[k] for k in order]
    shape = (masses.size, amplitudes.size, re_f.size)
    fields = [np.full(shape, np.nan) for _ in range(4)]
    start_time = time.monotonic()
    bar = Progress(sum(weights), 'Fig. 4 St maps', enabled=progress)
    try:
        results = map_tasks(_terminal_chunk, tasks, workers=workers, progress=bar,
                            weights=weights)
    finally:
        bar.close()
    seconds = time.monotonic() - start_time
    for (i, rows), result in zip(where, results):
        for field, values in zip(fields, result):
            field[i, rows, :] = values
    strouhal, mean_speed, re_u, multiplier = fields
    tau = tau_prime(masses[:, None, None], amplitudes[None, :, None], re_f[None, None, :],
                    constants=constants)
    mm, aa = np.meshgrid(map_masses, map_amplitudes, indexing='ij')
    re_f_star = floquet_critical_re_f(mm, aa, constants=constants)
    tau_star_scaled = aa * tau_prime(mm, aa, tau_star_re_f, constants=constants) / mm
    return ParameterMaps(masses, amplitudes, re_f, strouhal, mean_speed, re_u, multiplier,
                         np.asarray(tau, dtype=float), map_masses, map_amplitudes, re_f_star,
                         np.asarray(tau_star_scaled, dtype=float), float(tau_star_re_f),
                         seconds)
