"""Reproduce the paper's figures and numbers (Figs. 2-5, Table 1) and the bifurcation analysis.

``flapping-ros paper --out DIR`` writes PNG figures, CSV tables and ``paper_results.json``;
any constant (``--set NAME=VALUE``, ``--constants FILE.yaml``), M, A, the Re_f range and the grid
sizes can be changed, and ``--figures`` selects what to compute.
"""
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np

from flapping_ros.cli.options import add_constants_arguments, constants_from_args
from flapping_ros.model.constants import PAPER
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.stability import critical_re_f_eq_5_2, tau_prime_star_eq_5_3
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.jsonio import json_ready

FIGURES = ('fig2', 'fig3', 'bifurcation', 'fig4', 'fig5', 'table1')
#: Table 1 of the paper, and the other headline values its text gives.
PAPER_VALUES = {
    're_f_star': {'paper': 25, 'previous': [('20 to 55', 'Vandenberghe et al. 2004'),
                                            ('15 to 50', 'Alben & Shelley 2005')]},
    'st_star': {'paper': 0.2, 'previous': [('0.2 to 0.4', 'Taylor et al. 2003'),
                                           ('0.21 to 0.25', 'Nudds et al. 2004'),
                                           ('0.15 to 0.2', 'Alben & Shelley 2005')]},
    'tau_star': {'paper': 2.5, 'previous': []},
    'hysteresis_lower_edge': {'paper': 18, 'previous': []},
}


def _one_line_errors(parser):
    """argparse errors as one line (``prog: error: ...``) and exit status 2, like the rest."""
    def error(message):
        print(f'{parser.prog}: error: {" ".join(str(message).split())} (see --help)',
              file=sys.stderr)
        sys.exit(2)
    parser.error = error


def add_arguments(parser):
    _one_line_errors(parser)
    parser.add_argument('--out', default=os.path.join('out', 'paper'),
                        help='output directory (default: %(default)s)')
    parser.add_argument('--figures', nargs='+', default=list(FIGURES), metavar='NAME',
                        help='what to produce, any of: ' + ', '.join(FIGURES) + ' (default: all)')
    parser.add_argument('--mass', '-M', default='1', help='M for Figs. 3, 5 and the bifurcation '
                        'diagram (default: 1)')
    parser.add_argument('--amplitude', '-A', default='1', help='A for Figs. 3, 5 and the '
                        'bifurcation diagram (default: 1)')
    parser.add_argument('--re-f-range', nargs=2, default=['10', '1e5'], metavar=('LO', 'HI'),
                        help='Re_f range of Figs. 3 and 4 (default: 10 1e5)')
    parser.add_argument('--grid', default='64', help='Fig. 4 points per axis per panel '
                        '(default: 64)')
    parser.add_argument('--map-masses', nargs='+', default=['0.1', '1', '10'], metavar='M',
                        help='M of the Fig. 4 (a, b) panels (default: 0.1 1 10)')
    parser.add_argument('--amplitude-range', nargs=2, default=['0.1', '10'], metavar=('LO', 'HI'),
                        help='A range of the maps (default: 0.1 10)')
    parser.add_argument('--mass-range', nargs=2, default=['0.1', '10'], metavar=('LO', 'HI'),
                        help='M range of the (M, A) maps (default: 0.1 10)')
    parser.add_argument('--fold-grid', default='12', help='points per axis of the fold map over '
                        '(M, A) (default: 12; 0: skip it)')
    parser.add_argument('--sweep-range', nargs=2, default=['15', '30'], metavar=('LO', 'HI'),
                        help='Re_f range of the stepwise sweeps (default: 15 30)')
    parser.add_argument('--sweep-step', default='0.5', help='Re_f step of the sweeps '
                        '(default: 0.5)')
    parser.add_argument('--t-end', default='40', help="length of the Fig. 3 runs [periods] "
                        '(default: 40)')
    parser.add_argument('--sensitivity-re-f', default='1e5',
                        help="Re_f of tau'* and St* (default: 1e5)")
    parser.add_argument('--perturbation', default='0.1',
                        help='relative perturbation of the sensitivity analysis (default: 0.1)')
    parser.add_argument('--v0', default=str(PAPER_INITIAL_SPEED),
                        help="initial speed v_x'(0) (default: the paper's 0.01)")
    parser.add_argument('--workers', default=None, help='worker processes (default: all cores)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bars on stderr')
    parser.add_argument('--json', action='store_true', help='print the results as JSON')
    add_constants_arguments(parser)


# --- option checking ----------------------------------------------------------------------
def _number(option, text, positive=True, integer=False, low=None, high=None):
    try:
        value = int(text) if integer else float(text)
    except (TypeError, ValueError):
        kind = 'an integer' if integer else 'a number'
        raise FlappingInputError(f'{option}: {text!r} is not {kind}') from None
    if not math.isfinite(value):
        raise FlappingInputError(f'{option}: {text!r} must be finite')
    if positive and value <= 0:
        raise FlappingInputError(f'{option}: must be > 0, got {text!r}')
    if (low is not None and value < low) or (high is not None and value > high):
        raise FlappingInputError(f'{option}: {value:g} is out of range [{low:g}, {high:g}]')
    return value


def _range(option, pair):
    lo, hi = (_number(option, t) for t in pair)
    if not lo < hi:
        raise FlappingInputError(f'{option}: LO must be below HI, got {lo:g} {hi:g}')
    return lo, hi


@dataclasses.dataclass
class PaperConfig:
    """Checked options of ``flapping-ros paper``."""

    out: str
    figures: tuple
    c: object
    mass: float
    amplitude: float
    re_f_range: tuple
    grid: int
    map_masses: tuple
    amplitude_range: tuple
    mass_range: tuple
    fold_grid: int
    sweep_values: np.ndarray
    t_end: float
    sensitivity_re_f: float
    perturbation: float
    v0: float
    workers: int
    progress: bool


def config_from_args(args):
    """Validate every option; one FlappingInputError naming the option otherwise."""
    figures = []
    for name in args.figures:
        for part in name.split(','):
            part = part.strip().lower()
            if part == 'all':
                figures.extend(FIGURES)
            elif part in FIGURES:
                figures.append(part)
            elif part:
                raise FlappingInputError(f'--figures: unknown {part!r}; choose from '
                                         f'{", ".join(FIGURES)} or all')
    sweep = _range('--sweep-range', args.sweep_range)
    step = _number('--sweep-step', args.sweep_step)
    n_sweep = int(math.floor((sweep[1] - sweep[0]) / step + 1e-9)) + 1
    if n_sweep < 2 or n_sweep > 400:
        raise FlappingInputError(f'--sweep-step: {step:g} gives {n_sweep} sweep steps; '
                                 'use 2 to 400')
    workers = None if args.workers is None else int(_number('--workers', args.workers,
                                                            integer=True, low=1, high=64))
    c = constants_from_args(args)
    return PaperConfig(
        out=args.out,
        figures=tuple(dict.fromkeys(figures)),
        c=c,
        mass=_number('--mass', args.mass),
        amplitude=_number('--amplitude', args.amplitude),
        re_f_range=_range('--re-f-range', args.re_f_range),
        grid=int(_number('--grid', args.grid, integer=True, low=2, high=512)),
        map_masses=tuple(_number('--map-masses', m) for m in args.map_masses),
        amplitude_range=_range('--amplitude-range', args.amplitude_range),
        mass_range=_range('--mass-range', args.mass_range),
        fold_grid=int(_number('--fold-grid', args.fold_grid, positive=False, integer=True,
                              low=0, high=128)),
        sweep_values=sweep[0] + step * np.arange(n_sweep),
        t_end=_number('--t-end', args.t_end, low=1.0, high=1000.0),
        sensitivity_re_f=_number('--sensitivity-re-f', args.sensitivity_re_f),
        perturbation=_number('--perturbation', args.perturbation, low=1e-6, high=0.5),
        v0=_number('--v0', args.v0),
        workers=workers,
        progress=not args.no_progress,
    )


def _prepare_output(path):
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise FlappingInputError(f'--out {path}: cannot create the directory ({error.strerror})') \
            from None
    probe = os.path.join(path, '.write_test')
    try:
        with open(probe, 'w', encoding='utf-8') as stream:
            stream.write('')
        os.remove(probe)
    except OSError as error:
        raise FlappingInputError(f'--out {path}: not writable ({error.strerror})') from None


# --- the work -----------------------------------------------------------------------------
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
                             str(PAPER_VALUES[key]['paper']) if k == 0 else '', value, ref))
        if 'diagram' in self._cache or 'bifurcation' in self.cfg.figures \
                or 'fig3' in self.cfg.figures:
            fold = self.diagram().fold
            rows.append(('lower hysteresis edge', f'{fold.re_f:.4f} (fold)' if fold else 'none',
                         str(PAPER_VALUES['hysteresis_lower_edge']['paper']), '', ''))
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
        _prepare_output(cfg.out)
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


def format_text(summary):
    """The human-readable report printed at the end."""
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
             f"   eq. 5.2: {num(h['re_f_star_eq_5_2'], '.6f')}   paper*: 25",
             f"  tau'* at Re_f = {h['sensitivity_re_f']:g}           {num(h['tau_star'], '.6f')}"
             f"   eq. 5.3 limit: {num(h['tau_star_eq_5_3'], '.6f')}   paper*: 2.5",
             f"  St* at Re_f = {h['sensitivity_re_f']:g}             {num(h['st_star'], '.6f')}"
             f"   paper*: 0.2"]
    if 'fold_re_f' in h:
        lines.append(f"  fold (lowest Re_f with flight)      {num(h['fold_re_f'], '.6f')}"
                     f"   paper* (stepwise): 18")
    if 'sweep_take_off' in h:
        def bracket(b):
            return 'not seen' if b is None else f'between {b[0]:g} and {b[1]:g}'
        lines.append(f"  stepwise sweeps: take-off {bracket(h['sweep_take_off'])}, landing "
                     f"{bracket(h['sweep_landing'])}")
    lines.append("(* the paper's values, for its constants at M = A = 1)")
    lines.append(f"wrote {len(summary['files'])} files to "
                 f"{os.path.dirname(summary['files'][-1]) or '.'}")
    return '\n'.join(lines)


def run(args):
    config = config_from_args(args)
    log = (lambda text: None) if not config.progress else None
    summary = PaperRun(config, log).run()
    if args.json:
        print(json.dumps(json_ready(summary), indent=2, allow_nan=False))
    else:
        print(format_text(summary))
    return 0
