"""The paper's reproduction: computes Figs. 2-5, Table 1 and the bifurcation analysis and
writes their PNG figures, CSV tables and ``paper_results.json`` (no ROS, no command line).

``PaperRun(PaperConfig(out='out/paper', figures=('table1',))).run()`` returns the summary that
``flapping-ros paper`` prints (:func:`format_summary`); the command (flapping_ros.cli.paper)
only turns its options into a :class:`PaperConfig`.
"""
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.stability import critical_re_f_eq_5_2, tau_prime_star_eq_5_3
from flapping_ros.paper.reference_values import PAPER_VALUES, paper_value
from flapping_ros.util.jsonio import json_ready
from flapping_ros.util.output_directory import prepare_output_directory

#: What the pipeline can produce, in the order it computes them.
FIGURES = ('fig2', 'fig3', 'bifurcation', 'fig4', 'fig5', 'table1')


@dataclasses.dataclass
class PaperConfig:
    """What to compute and where (the defaults are the command's, but one worker and no
    progress bars).

    Ranges are (low, high) pairs; ``grid`` and ``fold_grid`` are points per axis (fold_grid 0:
    no fold map); ``t_end`` [periods]; ``workers`` None: one per core.
    """

    out: str = os.path.join('out', 'paper')
    figures: tuple = FIGURES
    c: object = PAPER
    mass: float = 1.0
    amplitude: float = 1.0
    re_f_range: tuple = (10.0, 1.0e5)
    grid: int = 64
    map_masses: tuple = (0.1, 1.0, 10.0)
    amplitude_range: tuple = (0.1, 10.0)
    mass_range: tuple = (0.1, 10.0)
    fold_grid: int = 12
    sweep_values: np.ndarray = dataclasses.field(
        default_factory=lambda: 15.0 + 0.5 * np.arange(31))
    t_end: float = 40.0
    sensitivity_re_f: float = 1.0e5
    perturbation: float = 0.1
    v0: float = PAPER_INITIAL_SPEED
    workers: int | None = 1
    progress: bool = False


class PaperRun:
    """Computes what the selected figures need (each piece once) and writes the files."""

    def __init__(self, config, log=None):
        self.cfg = config
        self.log = log or (lambda text: print(text, file=sys.stderr))
        self.files = []
        self.results = {}
        self._cache = {}

    def path(self, name):
        full = os.path.join(self.cfg.out, name)
        self.files.append(full)
        return full

    def _once(self, key, compute):
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    # shared pieces
    def diagram(self):
        from flapping_ros.studies.bifurcation import bifurcation_diagram
        cfg = self.cfg
        return self._once('diagram', lambda: bifurcation_diagram(
            cfg.mass, cfg.amplitude, constants=cfg.c, re_f_max=max(cfg.re_f_range[1], 1e2)))

    def sweep(self):
        from flapping_ros.studies.stepwise_sweeps import stepwise_sweep
        cfg = self.cfg
        return self._once('sweep', lambda: stepwise_sweep(
            cfg.mass, cfg.amplitude, cfg.sweep_values, constants=cfg.c, v0=cfg.v0,
            workers=cfg.workers, progress=cfg.progress))

    def curve(self):
        from flapping_ros.paper.data import terminal_curve
        cfg = self.cfg
        return self._once('curve', lambda: terminal_curve(
            cfg.mass, cfg.amplitude, cfg.re_f_range, constants=cfg.c, v0=cfg.v0,
            workers=cfg.workers, progress=cfg.progress))

    def fold_map(self):
        from flapping_ros.studies.bifurcation import fold_map
        cfg = self.cfg
        if cfg.fold_grid < 1:
            return None
        return self._once('fold_map', lambda: fold_map(
            np.geomspace(*cfg.mass_range, cfg.fold_grid),
            np.geomspace(*cfg.amplitude_range, cfg.fold_grid), constants=cfg.c, workers=cfg.workers,
            progress=cfg.progress))

    def sensitivity(self):
        from flapping_ros.studies.sensitivity import sensitivity_scores
        cfg = self.cfg
        return self._once('sensitivity', lambda: sensitivity_scores(
            cfg.mass, cfg.amplitude, cfg.sensitivity_re_f, constants=cfg.c, step=cfg.perturbation,
            v0=cfg.v0, workers=cfg.workers, progress=cfg.progress))

    def headline(self):
        """Re_f*, tau'*, St* at the configured M, A (cheap; no figure needed)."""
        from flapping_ros.studies.sensitivity import outputs
        cfg = self.cfg
        return self._once('headline', lambda: dict(zip(
            ('re_f_star', 'tau_star', 'st_star'),
            outputs(cfg.mass, cfg.amplitude, cfg.sensitivity_re_f, constants=cfg.c, v0=cfg.v0))))

    # figures
    def fig2(self):
        from flapping_ros.model.coefficients import drag_coefficient, lift_coefficient
        from flapping_ros.paper.data import (
            RATIO_RE,
            coefficient_maps,
            equilibrium_angles,
            transects,
        )
        from flapping_ros.paper.figures import plot_fig2
        c = self.cfg.c
        maps = coefficient_maps(constants=c)
        transect = transects(constants=c)
        alpha = np.linspace(1e-3, 0.5 * math.pi, 721)
        curves, rows = [], []
        for re in RATIO_RE:
            eq = equilibrium_angles(re, constants=c)
            curves.append((re, alpha, lift_coefficient(alpha, re, constants=c)
                           / drag_coefficient(alpha, re, constants=c), eq))
            rows.extend((re, math.degrees(a), 0.5 * math.tan(a)) for a in eq)
        plot_fig2(maps, transect, curves, constants=c, path=self.path('fig2_coefficients.png'))
        keys = ['alpha', 'lift', 'drag', 'lift_attached', 'lift_separated', 'drag_attached',
                'drag_separated']
        np.savetxt(self.path('fig2_transects.csv'), np.column_stack(
            [np.degrees(transect['alpha'])] + [transect[k] for k in keys[1:]]), delimiter=',',
            header='alpha_deg,' + ','.join(keys[1:]), comments='', fmt='%.10g')
        np.savetxt(self.path('fig2_equilibria.csv'), np.array(rows).reshape(-1, 3),
                   delimiter=',', header='re,alpha_deg,strouhal_tan_alpha_over_2', comments='',
                   fmt='%.10g')
        self.results['fig2_equilibria'] = [{'re': r, 'alpha_deg': a, 'strouhal': s}
                                           for r, a, s in rows]

    def fig3(self):
        from flapping_ros.paper.data import TRAJECTORY_RE_F, trajectories
        from flapping_ros.paper.figures import plot_fig3
        cfg = self.cfg
        re_f = [r for r in TRAJECTORY_RE_F if cfg.re_f_range[0] <= r <= cfg.re_f_range[1]] or \
            list(np.geomspace(*cfg.re_f_range, 5))
        traj = trajectories(cfg.mass, cfg.amplitude, re_f, cfg.t_end, constants=cfg.c, v0=cfg.v0,
                            workers=cfg.workers, progress=cfg.progress)
        curve, sweep, diagram = self.curve(), self.sweep(), self.diagram()
        plot_fig3(traj, curve, sweep, diagram, diagram.re_f_star,
                  path=self.path('fig3_dynamics.png'))
        with open(self.path('fig3_trajectories.csv'), 'w', encoding='utf-8') as stream:
            stream.write('re_f,t,x,v_x\n')
            for r, t, x, v in zip(traj.re_f, traj.t, traj.x, traj.v):
                for row in zip(t, x, v):
                    stream.write(f'{r:g},{row[0]:.6g},{row[1]:.12g},{row[2]:.12g}\n')
        curve.write_csv(self.path('fig3_terminal.csv'))
        np.savetxt(self.path('fig3_tau_fits.csv'), np.column_stack(
            [curve.fit_re_f, curve.fit_tau_prime]), delimiter=',',
            header='re_f,tau_prime_fit', comments='', fmt='%.12g')
        sweep.write_csv(self.path('fig3_sweeps.csv'))
        self.results['fig3'] = {
            'early_time_fits': [{'re_f': float(r), 'tau_prime_fit': f.tau_prime}
                                for r, f in zip(traj.re_f, traj.fits)],
            'sweep': sweep.summary()}

    def fig4(self):
        from flapping_ros.paper.figures import plot_fig4
        from flapping_ros.studies.parameter_maps import compute_parameter_maps
        cfg = self.cfg
        n = cfg.grid
        maps = compute_parameter_maps(
            masses=cfg.map_masses, amplitudes=np.geomspace(*cfg.amplitude_range, n),
            re_f=np.geomspace(*cfg.re_f_range, n), map_masses=np.geomspace(*cfg.mass_range, n),
            map_amplitudes=np.geomspace(*cfg.amplitude_range, n), constants=cfg.c, v0=cfg.v0,
            tau_star_re_f=cfg.sensitivity_re_f, workers=cfg.workers, progress=cfg.progress)
        fold = self._cache.get('fold_map')   # panel (e) if the bifurcation stage made it
        plot_fig4(maps, fold, path=self.path('fig4_parameter_maps.png'))
        for name in maps.write(cfg.out):
            self.files.append(name)
        self.results['fig4'] = maps.summary()

    def fig5(self):
        from flapping_ros.paper.figures import plot_fig5
        result = self.sensitivity()
        plot_fig5(result, path=self.path('fig5_sensitivity.png'))
        result.write_csv(self.path('fig5_sensitivity.csv'), constants=self.cfg.c)
        self.results['fig5'] = result.as_dict()

    def bifurcation(self):
        from flapping_ros.paper.figures import plot_bifurcation
        diagram, sweep, fold = self.diagram(), self.sweep(), self.fold_map()
        plot_bifurcation(diagram, sweep, fold, path=self.path('bifurcation.png'))
        diagram.write_csv(self.path('bifurcation_branches.csv'))
        if fold is not None:
            fold.write_csv(self.path('fold_map.csv'))
        summary = diagram.summary()
        summary['stepwise_sweep'] = sweep.summary()
        if fold is not None:
            finite = fold.re_f[np.isfinite(fold.re_f)]
            summary['fold_map'] = {'grid': list(fold.re_f.shape),
                                   'min': float(finite.min()) if finite.size else None,
                                   'max': float(finite.max()) if finite.size else None}
        self.results['bifurcation'] = summary

    def table1(self):
        values = self.headline()
        rows = []
        for key, label in (('re_f_star', 'Re_f*'), ('st_star', 'St*'), ('tau_star', "tau'*")):
            ours = values[key]
            previous = PAPER_VALUES[key]['previous'] or [('', '')]
            for k, (value, ref) in enumerate(previous):
                rows.append((label if k == 0 else '', f'{ours:.4g}' if k == 0 else '',
                             str(paper_value(key)) if k == 0 else '', value, ref))
        if 'diagram' in self._cache or 'bifurcation' in self.cfg.figures \
                or 'fig3' in self.cfg.figures:
            fold = self.diagram().fold
            rows.append(('lower hysteresis edge', f'{fold.re_f:.4f} (fold)' if fold else 'none',
                         str(paper_value('hysteresis_lower_edge')), '', ''))
        header = ('Quantity', 'This project', 'Paper (current study)', 'Previous study',
                  'Reference')
        with open(self.path('table1.csv'), 'w', encoding='utf-8') as stream:
            stream.write(','.join(header) + '\n')
            for row in rows:
                stream.write(','.join(f'"{x}"' for x in row) + '\n')
        with open(self.path('table1.md'), 'w', encoding='utf-8') as stream:
            stream.write('| ' + ' | '.join(header) + ' |\n')
            stream.write('|' + '---|' * len(header) + '\n')
            for row in rows:
                stream.write('| ' + ' | '.join(row) + ' |\n')
        self.results['table1'] = [dict(zip(header, row)) for row in rows]

    def run(self):
        cfg = self.cfg
        prepare_output_directory(cfg.out)
        timings = {}
        for name in FIGURES:
            if name in cfg.figures:
                start = time.monotonic()
                self.log(f'{name} ...')
                getattr(self, name)()
                timings[name] = round(time.monotonic() - start, 2)
                self.log(f'{name} done in {timings[name]:.1f} s')
        head = self.headline()
        # inf when 2 C_L^{pi/4} = C_D^{pi/2,HR}: no growth at any Re_f.
        tau_limit = tau_prime_star_eq_5_3(cfg.mass, cfg.amplitude, constants=cfg.c)
        summary = {
            'inputs': {'mass': cfg.mass, 'amplitude': cfg.amplitude, 're_f_range': cfg.re_f_range,
                       'v0': cfg.v0, 'constants': cfg.c.as_dict(),
                       'changed_constants': {k: v for k, v in cfg.c.as_dict().items()
                                             if v != getattr(PAPER, k)}},
            'headline': {**head, 're_f_star_eq_5_2': critical_re_f_eq_5_2(constants=cfg.c),
                         'tau_star_eq_5_3': tau_limit,
                         'sensitivity_re_f': cfg.sensitivity_re_f},
            **self.results,
            'seconds': timings,
        }
        if 'diagram' in self._cache:
            fold = self._cache['diagram'].fold
            summary['headline']['fold_re_f'] = fold.re_f if fold else None
        if 'sweep' in self._cache:
            s = self._cache['sweep']
            summary['headline']['sweep_take_off'] = s.take_off
            summary['headline']['sweep_landing'] = s.landing
        summary_path = self.path('paper_results.json')
        summary['files'] = list(self.files)
        with open(summary_path, 'w', encoding='utf-8') as stream:
            json.dump(json_ready(summary), stream, indent=2, allow_nan=False)
        return summary


def format_summary(summary):
    """The human-readable report of a :meth:`PaperRun.run` summary (what the command prints)."""
    h = summary['headline']
    inp = summary['inputs']

    def num(value, fmt='.6g'):
        if value is None:
            return 'n/a'
        return format(value, fmt) if math.isfinite(value) else str(value)

    changed = ', '.join(f'{k} = {v:g}' for k, v in inp['changed_constants'].items()) or \
        "the paper's"
    lines = [f"M = {inp['mass']:g}, A = {inp['amplitude']:g}, constants: {changed}",
             f"  Re_f* (sign change of Floquet tau')  {num(h['re_f_star'], '.6f')}"
             f"   eq. 5.2: {num(h['re_f_star_eq_5_2'], '.6f')}   paper*: "
             f"{paper_value('re_f_star')}",
             f"  tau'* at Re_f = {h['sensitivity_re_f']:g}           {num(h['tau_star'], '.6f')}"
             f"   eq. 5.3 limit: {num(h['tau_star_eq_5_3'], '.6f')}   paper*: "
             f"{paper_value('tau_star')}",
             f"  St* at Re_f = {h['sensitivity_re_f']:g}             {num(h['st_star'], '.6f')}"
             f"   paper*: {paper_value('st_star')}"]
    if 'fold_re_f' in h:
        lines.append(f"  fold (lowest Re_f with flight)      {num(h['fold_re_f'], '.6f')}"
                     f"   paper* (stepwise): {paper_value('hysteresis_lower_edge')}")
    if 'sweep_take_off' in h:
        def bracket(b):
            return 'not seen' if b is None else f'between {b[0]:g} and {b[1]:g}'
        lines.append(f"  stepwise sweeps: take-off {bracket(h['sweep_take_off'])}, landing "
                     f"{bracket(h['sweep_landing'])}")
    lines.append("(* the paper's values, for its constants at M = A = 1)")
    lines.append(f"wrote {len(summary['files'])} files to "
                 f"{os.path.dirname(summary['files'][-1]) or '.'}")
    return '\n'.join(lines)

