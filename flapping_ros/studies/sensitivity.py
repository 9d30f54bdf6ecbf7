"""Sensitivity of Re_f*, tau'*, St* to the nine aerodynamic constants (the paper's Fig. 5).

S_{Q,p} = |dQ/dp p0/Q0|, estimated two-sidedly from perturbations p = p0 (1 +- step) (the paper:
step = 10 %): the average of the two one-sided difference quotients, i.e. the central
difference S = |(Q+ - Q-) / (2 step Q0)|. Both one-sided scores are kept as well.

Outputs at M = A = 1 (defaults) and Re_f = 1e5:
* Re_f*: sign change of the exact Floquet tau' over Re_f
  (:func:`flapping_ros.model.stability.floquet_critical_re_f`),
* tau'*: Floquet tau'(M, A, Re_f) (:func:`flapping_ros.model.stability.tau_prime`),
* St*: terminal Strouhal number reached from v_x'(0) = 0.01 by the half-stroke return map
  (:func:`flapping_ros.model.return_map.terminal_states_batch`).
"""
import dataclasses
import math

import numpy as np

from flapping_ros.model.constants import CONSTANT_SYMBOLS, PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.return_map import terminal_states_batch
from flapping_ros.model.stability import floquet_critical_re_f, tau_prime
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.progress import Progress, map_tasks

#: The order of Fig. 5: attached flow, stall, separated flow.
PAPER_ORDER = ('c_l_i', 'c_d_0_ft', 'c_d_0_sf', 'c_d_i', 'alpha_s', 'delta_s', 'c_l_pi4',
               'c_d_pi2_hr', 'c_d_pi2_lr')
OUTPUTS = ('re_f_star', 'tau_star', 'st_star')
OUTPUT_SYMBOLS = {'re_f_star': r"$Re_f^*$", 'tau_star': r"$\tau'^*$", 'st_star': r'$St^*$'}


def outputs(mass=1.0, amplitude=1.0, re_f=1.0e5, *, constants=PAPER, v0=PAPER_INITIAL_SPEED):
    """(Re_f*, tau'*, St*) for ``constants``: floquet Re_f*, tau' and St at (M, A, Re_f)."""
    st = float(terminal_states_batch(mass, amplitude, re_f, constants=constants, v0=v0).strouhal)
    return (float(floquet_critical_re_f(mass, amplitude, constants=constants)),
            float(tau_prime(mass, amplitude, re_f, constants=constants)), st)


def _outputs_task(constants, mass, amplitude, re_f, v0):
    return outputs(mass, amplitude, re_f, constants=constants, v0=v0)


@dataclasses.dataclass
class SensitivityResult:
    """Scores per output and constant, from the outputs at p0, p0 (1 - step) and p0 (1 + step)."""

    step: float
    nominal: dict            # output -> Q0
    minus: dict              # output -> {param: Q(p0 (1 - step))}
    plus: dict               # output -> {param: Q(p0 (1 + step))}
    mass: float
    amplitude: float
    re_f: float

    def one_sided(self, output, param):
        """(S-, S+): the signed one-sided scores (Q0 - Q-) / (step Q0), (Q+ - Q0) / (step Q0)."""
        q0 = self.nominal[output]
        return ((q0 - self.minus[output][param]) / (self.step * q0),
                (self.plus[output][param] - q0) / (self.step * q0))

    def score(self, output, param):
        """S_{Q,p}: the two-sided (central-difference) score."""
        low, high = self.one_sided(output, param)
        return abs(0.5 * (low + high))

    def scores(self):
        return {q: {p: self.score(q, p) for p in PAPER_ORDER} for q in OUTPUTS}

    def as_dict(self):
        return {'step': self.step, 'mass': self.mass, 'amplitude': self.amplitude,
                're_f': self.re_f, 'nominal': self.nominal, 'scores': self.scores()}

    def write_csv(self, path, *, constants=PAPER):
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write('output,parameter,symbol,p0,q0,q_minus,q_plus,s_minus,s_plus,score\n')
            for q in OUTPUTS:
                for p in PAPER_ORDER:
                    low, high = self.one_sided(q, p)
                    stream.write(f'{q},{p},"{CONSTANT_SYMBOLS[p]}",{getattr(constants, p):.10g},'
                                 f'{self.nominal[q]:.12g},{self.minus[q][p]:.12g},'
                                 f'{self.plus[q][p]:.12g},{low:.8g},{high:.8g},'
                                 f'{self.score(q, p):.8g}\n')
        return path


def perturbed(base, param, factor):
    """The constants ``base`` with one constant multiplied by ``factor`` (validated)."""
    try:
        return base.replace(**{param: getattr(base, param) * factor})
    except FlappingInputError as error:
        raise FlappingInputError(f'sensitivity: {param} x {factor:g} is not allowed ({error})') \
            from None


def sensitivity_scores(mass=1.0, amplitude=1.0, re_f=1.0e5, *, constants=PAPER, step=0.1,
                       v0=PAPER_INITIAL_SPEED, workers=1, progress=False):
    """All S_{Q,p} of Fig. 5 (19 model evaluations).

    On ``workers`` processes (default 1: this process; None: every core); a progress bar on
    stderr if ``progress``.
    """
    if not (math.isfinite(step) and 0.0 < step < 1.0):
        raise FlappingInputError(f'sensitivity step must be in (0, 1), got {step!r}')
    cases = [constants] + [perturbed(constants, p, 1.0 + s)
                           for p in PAPER_ORDER for s in (-step, step)]
    bar = Progress(len(cases), 'Fig. 5 sensitivity', enabled=progress)
    try:
        values = map_tasks(_outputs_task, [(k, mass, amplitude, re_f, v0) for k in cases],
                           workers=workers, progress=bar)
    finally:
        bar.close()
    values = np.array(values)
    nominal = dict(zip(OUTPUTS, values[0]))
    minus = {q: {p: values[1 + 2 * i, j] for i, p in enumerate(PAPER_ORDER)}
             for j, q in enumerate(OUTPUTS)}
    plus = {q: {p: values[2 + 2 * i, j] for i, p in enumerate(PAPER_ORDER)}
            for j, q in enumerate(OUTPUTS)}
    return SensitivityResult(step, {k: float(v) for k, v in nominal.items()},
                             {q: {p: float(v) for p, v in d.items()} for q, d in minus.items()},
                             {q: {p: float(v) for p, v in d.items()} for q, d in plus.items()},
                             float(mass), float(amplitude), float(re_f))
