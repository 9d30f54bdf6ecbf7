"""The paper's stepwise Re_f sweeps (Fig. 3d): brute-force integration, each step from the last.

Up sweep: Re_f rises step by step from v_x'(0) = 0.01 (paper section 3); each step starts from
the previous step's final speed and is held until the motion has equilibrated. A plate at rest
is never exactly at rest: a step never starts below the perturbation floor (default 1e-6 A,
far above the integrator's AbsTol 1e-9, so growth and decay there are resolved; without it the
resting speed would decay step after step into the integration noise). Down sweep:
from the top Re_f down. The two sweeps differ inside the hysteresis window; their edges
bracket the fold of the flight branch (lower edge) and Re_f* (upper edge), which
:mod:`flapping_ros.studies.bifurcation` locates exactly.

Each step is :func:`flapping_ros.model.integrate.run_until_settled` (solve_ivp, LSODA, the paper's
RelTol 1e-10, whole strokes at a time, until the stroke averages have converged geometrically
or the speed is below the floor and falling); ``max_strokes`` caps each step (reported as
unsettled). The down sweep's first step is
started from v_x'(0) = 0.01 as well; above Re_f* every start reaches the same flight state,
so the two sweeps are independent and run on two cores.
"""
import dataclasses

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.model.inputs import check_inputs
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED, run_until_settled
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.progress import Progress, map_tasks_reporting


@dataclasses.dataclass(frozen=True)
class SweepStep:
    """One held value of Re_f in a sweep (dimensionless)."""

    re_f: float
    state: str              # 'flight', 'stationary' or 'unsettled'
    mean_speed: float       # U' over the last stroke
    strouhal: float         # 2A/U' (inf when stationary)
    re_u: float             # Re_f U'/A (0 when stationary)
    start_speed: float      # v_x'(0) of this step
    final_speed: float      # v_x' at the last stroke start
    strokes: int


def hold(mass, amplitude, re_f, *, v0, constants=PAPER, **options):
    """Hold Re_f from v_x'(0) = v0 until equilibrated (:func:`integrate.run_until_settled`,
    whose ``options`` are rel_tol, floor, max_strokes, chunk, rtol, atol); a SweepStep."""
    run = run_until_settled(mass, amplitude, re_f, v0=v0, constants=constants, **options)
    re_u = 0.0 if run.state == 'stationary' else re_f * run.mean_speed / amplitude
    return SweepStep(float(re_f), run.state, run.mean_speed, run.strouhal, re_u, float(v0),
                     run.final_speed, run.strokes)


def _sweep(mass, amplitude, values, v0, c, options, report=None):
    steps, speed = [], v0
    floor = options['floor']
    for re_f in values:
        step = hold(mass, amplitude, float(re_f), v0=speed, constants=c, **options)
        steps.append(step)
        speed = max(step.final_speed, floor)
        if report is not None:
            report(1)
    return steps


@dataclasses.dataclass
class StepwiseSweep:
    """Both sweeps over the same Re_f values (up: ascending, down: descending)."""

    mass: float
    amplitude: float
    up: list
    down: list

    @staticmethod
    def _edge(steps, from_state, to_state):
        for before, after in zip(steps[:-1], steps[1:]):
            if before.state == from_state and after.state == to_state:
                return (before.re_f, after.re_f)
        return None

    @property
    def take_off(self):
        """(last stationary Re_f, first flight Re_f) of the up sweep: brackets Re_f*."""
        return self._edge(self.up, 'stationary', 'flight')

    @property
    def landing(self):
        """(last flight Re_f, first stationary Re_f) of the down sweep: brackets the fold."""
        return self._edge(self.down, 'flight', 'stationary')

    def summary(self):
        return {'mass': self.mass, 'amplitude': self.amplitude,
                'take_off_bracket': self.take_off, 'landing_bracket': self.landing,
                'unsettled_steps': sum(s.state == 'unsettled' for s in self.up + self.down)}

    def write_csv(self, path):
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write('direction,re_f,state,mean_speed,strouhal,re_u,start_speed,'
                         'final_speed,strokes\n')
            for direction, steps in (('up', self.up), ('down', self.down)):
                for s in steps:
                    stream.write(f'{direction},{s.re_f:.10g},{s.state},{s.mean_speed:.10g},'
                                 f'{s.strouhal:.10g},{s.re_u:.10g},{s.start_speed:.6g},'
                                 f'{s.final_speed:.10g},{s.strokes}\n')
        return path


def stepwise_sweep(mass, amplitude, re_f_values, *, constants=PAPER, v0=PAPER_INITIAL_SPEED,
                   workers=1, progress=False, **options):
    """The paper's up and down sweeps over ``re_f_values`` (sorted here).

    The two sweeps run on ``workers`` processes (default 1: one after the other here; 2 or
    None: side by side); a progress bar on stderr if ``progress``.

    ``options`` go to :func:`hold` (rel_tol, floor, max_strokes, rtol, atol).
    """
    mass, amplitude, _ = check_inputs(mass, amplitude, 1.0)
    options = dict(options)
    options.setdefault('rel_tol', 1e-6)   # a sweep classifies states; 1e-6 is plenty
    if options.get('floor') is None:
        options['floor'] = 1e-6 * amplitude
    values = np.unique(np.asarray(re_f_values, dtype=float))
    if values.size < 2 or not np.all(np.isfinite(values) & (values > 0)):
        raise FlappingInputError('a sweep needs at least two finite Re_f values > 0')
    tasks = [(mass, amplitude, values, v0, constants, options),
             (mass, amplitude, values[::-1], v0, constants, options)]
    bar = Progress(2 * values.size, 'Re_f sweeps', enabled=progress)
    try:
        up, down = map_tasks_reporting(_sweep, tasks, workers=workers, progress=bar)
    finally:
        bar.close()
    return StepwiseSweep(mass, amplitude, up, down)
