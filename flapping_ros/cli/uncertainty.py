"""Monte Carlo bands of St, Re_U, tau' over Re_f and distributions of Re_f* and of the fold.

The constants come from a fit (``--from-fit OUT/fit.json`` of ``calibrate``: its covariance)
or from a YAML of distributions (``--distribution FILE``: ``name: {normal: [mean, std]}`` or
``name: {uniform: [low, high]}``; the other constants from --constants / --set). Writes
OUT/uncertainty.json, OUT/bands.csv, OUT/samples.csv and OUT/uncertainty.png.
"""
import os

import numpy as np

from flapping_ros.cli.options import add_constants_arguments, constants_from_args, positive_float
from flapping_ros.cli.study_options import add_engine_arguments, engine_from_args, output_folder
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.jsonio import dumps_json


def add_arguments(parser):
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--from-fit', metavar='FIT.json', help='fit.json of flapping-ros calibrate')
    source.add_argument('--distribution', metavar='FILE.yaml',
                        help='YAML of normal / uniform distributions of some constants')
    parser.add_argument('--mass', '-M', type=positive_float, default=1.0, help='M (default 1)')
    parser.add_argument('--amplitude', '-A', type=positive_float, default=1.0,
                        help='A (default 1)')
    parser.add_argument('--re-f-min', type=positive_float, default=10.0)
    parser.add_argument('--re-f-max', type=positive_float, default=1.0e5)
    parser.add_argument('--n-re-f', type=int, default=24, help='log-spaced Re_f values (24)')
    parser.add_argument('--samples', type=int, default=1000, help='Monte Carlo samples (1000)')
    parser.add_argument('--no-fold', action='store_true',
                        help='skip the fold (about 5x the cost of everything else)')
    parser.add_argument('--out', default=os.path.join('out', 'uncertainty'))
    parser.add_argument('--json', action='store_true', help='print the summary as strict JSON')
    add_constants_arguments(parser)
    add_engine_arguments(parser)


def format_text(result):
    doc = result.as_json()
    lines = [f"{doc['samples']} samples of {', '.join(doc['varied'])} (seed {doc['seed']}), "
             f"M = {result.mass:g}, A = {result.amplitude:g}"]
    if result.redrawn:
        lines.append(f'{result.redrawn} samples fell outside the constants\' valid ranges and '
                     'were redrawn')
    lines.append(f'  {"Re_f":>10}{"St median":>12}{"St 68 %":>22}{"tau_prime 68 %":>26}')
    st, tau = result.bands('strouhal'), result.bands('tau_prime')
    for j, r in enumerate(result.re_f):
        lines.append(f'  {r:>10.4g}{st[2, j]:>12.5g}   [{st[1, j]:>8.5g}, {st[3, j]:>8.5g}]'
                     f'   [{tau[1, j]:>10.5g}, {tau[3, j]:>10.5g}]')
    for key, label in (('re_f_star', 'Re_f*'), ('fold_re_f', 'fold Re_f')):
        if key in doc['bands']:
            b = doc['bands'][key]
            lines.append(f"{label}: median {b['q50']:.5g}, 68 % [{b['q16']:.5g}, {b['q84']:.5g}],"
                         f" 95 % [{b['q02_5']:.5g}, {b['q97_5']:.5g}]")
    if 'no_fold_fraction' in doc and doc['no_fold_fraction']:
        lines.append(f"no fold in {100 * doc['no_fold_fraction']:.1f} % of the samples")
    return '\n'.join(lines)


def run(args):
    from flapping_ros.studies.figures import plot_uncertainty, save_figure
    from flapping_ros.studies.uncertainty import (
        distribution_from_fit,
        distribution_from_yaml,
        propagate,
    )
    from flapping_ros.util.figure_files import write_text_atomic

    if args.n_re_f < 1:
        raise FlappingInputError(f'--n-re-f must be >= 1, got {args.n_re_f}')
    if args.re_f_max < args.re_f_min:
        raise FlappingInputError('--re-f-max must be >= --re-f-min')
    if args.from_fit:
        if args.constants or args.set:
            raise FlappingInputError('--from-fit takes every constant from the fit; drop '
                                     '--constants / --set (or use --distribution)')
        distribution = distribution_from_fit(args.from_fit)
    else:
        distribution = distribution_from_yaml(args.distribution, constants_from_args(args))
    re_f = np.geomspace(args.re_f_min, args.re_f_max, args.n_re_f)
    out = output_folder(args.out)
    distribution.sample(1, args.seed)  # bad distributions fail before a cluster starts
    with engine_from_args(args) as engine:
        result = propagate(distribution, args.mass, args.amplitude, re_f, args.samples,
                           args.seed, fold=not args.no_fold, engine=engine)
    files = {'json': os.path.join(out, 'uncertainty.json'),
             'bands': os.path.join(out, 'bands.csv'),
             'samples': os.path.join(out, 'samples.csv'),
             'figure': os.path.join(out, 'uncertainty.png')}
    doc = result.as_json()
    write_text_atomic(files['json'], dumps_json(doc) + '\n')
    write_text_atomic(files['bands'], result.bands_csv())
    write_text_atomic(files['samples'], result.samples_csv())
    save_figure(plot_uncertainty(result), files['figure'])
    if args.json:
        print(dumps_json(dict(doc, files=files)))
    else:
        print(format_text(result))
        print('wrote ' + ', '.join(files.values()))
    return 0
