"""Reproduce the paper's figures and numbers (Figs. 2-5, Table 1) and the bifurcation analysis.

``flapping-ros paper --out DIR`` writes PNG figures, CSV tables and ``paper_results.json``;
any constant (``--set NAME=VALUE``, ``--constants FILE.yaml``), M, A, the Re_f range and the grid
sizes can be changed, and ``--figures`` selects what to compute. This module only parses and
checks the options; the work is flapping_ros.paper.pipeline.
"""
import json
import math
import os

import numpy as np

from flapping_ros.cli.options import add_constants_arguments, constants_from_args
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.paper.pipeline import FIGURES, PaperConfig, PaperRun, format_summary
from flapping_ros.util.errors import FlappingInputError, require_finite
from flapping_ros.util.jsonio import json_ready
from flapping_ros.util.output_directory import prepare_output_directory


def add_arguments(parser):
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
    if integer:
        try:
            int(text)
        except (TypeError, ValueError):
            raise FlappingInputError(f'{option}: {text!r} is not an integer') from None
    value = require_finite(f'{option}:', text, above=0.0 if positive else None)
    value = int(text) if integer else value
    if (low is not None and value < low) or (high is not None and value > high):
        raise FlappingInputError(f'{option}: {value:g} is out of range [{low:g}, {high:g}]')
    return value


def _range(option, pair):
    lo, hi = (_number(option, t) for t in pair)
    if not lo < hi:
        raise FlappingInputError(f'{option}: LO must be below HI, got {lo:g} {hi:g}')
    return lo, hi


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


def run(args):
    config = config_from_args(args)
    prepare_output_directory(config.out, '--out')
    log = (lambda text: None) if not config.progress else None
    summary = PaperRun(config, log).run()
    if args.json:
        print(json.dumps(json_ready(summary), indent=2, allow_nan=False))
    else:
        print(format_summary(summary))
    return 0
