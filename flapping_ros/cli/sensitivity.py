"""Sensitivity of St*, tau'*, Re_f* (and the fold) to the nine constants: local or global.

Without ``--global``: the paper's local two-sided scores (Fig. 5). With ``--global``: Sobol
first-order and total indices (SALib) over ranges of the constants (``--ranges FILE.yaml``
with ``name: [low, high]``, default +-5 % of all nine around --constants), drawn beside the
local scores. Writes OUT/sobol.json, OUT/sobol.csv, OUT/sobol.png (or OUT/local.csv).
"""
import os
import sys

from flapping_ros.cli.options import add_constants_arguments, constants_from_args, positive_float
from flapping_ros.cli.study_options import add_engine_arguments, engine_from_args, output_folder
from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.jsonio import dumps_json


def add_arguments(parser):
    parser.add_argument('--global', dest='global_', action='store_true',
                        help='Sobol indices (SALib) instead of only the local scores')
    parser.add_argument('--ranges', metavar='FILE.yaml',
                        help='ranges name: [low, high] of the varied constants (global)')
    parser.add_argument('--relative', type=positive_float, default=0.05,
                        help='without --ranges: vary all nine by +- this fraction (0.05)')
    parser.add_argument('--samples', '-N', type=int, default=512,
                        help='SALib base sample size N, a power of 2 (512): N (D + 2) runs')
    parser.add_argument('--no-fold', action='store_true', help='leave the fold out (cheaper)')
    parser.add_argument('--mass', '-M', type=positive_float, default=1.0)
    parser.add_argument('--amplitude', '-A', type=positive_float, default=1.0)
    parser.add_argument('--re-f', type=positive_float, default=1.0e5)
    parser.add_argument('--step', type=positive_float, default=0.1,
                        help='relative step of the local scores (paper: 0.1)')
    parser.add_argument('--out', default=os.path.join('out', 'sensitivity'))
    parser.add_argument('--json', action='store_true', help='print strict JSON')
    add_constants_arguments(parser)
    add_engine_arguments(parser)


def _local(args, c, workers):
    from flapping_ros.studies.sensitivity import sensitivity_scores

    return sensitivity_scores(args.mass, args.amplitude, args.re_f, constants=c, step=args.step,
                              workers=workers, progress=not args.no_progress)


def run(args):
    from flapping_ros.studies.figures import plot_sobol, save_figure
    from flapping_ros.studies.global_sensitivity import (
        MODEL_OUTPUTS,
        ConstantsModel,
        default_ranges,
        ranges_from_yaml,
        sobol_indices,
    )
    from flapping_ros.studies.sensitivity import PAPER_ORDER
    from flapping_ros.util.figure_files import write_text_atomic

    c = constants_from_args(args)
    out = output_folder(args.out)
    if not args.global_:
        if args.ranges or args.scheduler:
            raise FlappingInputError('--ranges and --scheduler need --global')
        local = _local(args, c, args.workers)
        path = local.write_csv(os.path.join(out, 'local.csv'), constants=c)
        if args.json:
            print(dumps_json(local.as_dict()))
        else:
            for q, scores in local.scores().items():
                print(f'{q:<10}' + '  '.join(f'{p} {scores[p]:.3g}' for p in PAPER_ORDER))
            print(f'wrote {path}')
        return 0
    ranges = ranges_from_yaml(args.ranges) if args.ranges else default_ranges(c, args.relative)
    for name, (low, high) in ranges.items():
        c.replace(**{name: low})
        c.replace(**{name: high})
    if args.samples < 2 or args.samples & (args.samples - 1):
        raise FlappingInputError(f'--samples must be a power of 2 >= 2, got {args.samples}')
    outputs = tuple(q for q in MODEL_OUTPUTS if not (args.no_fold and q == 'fold_re_f'))
    model = ConstantsModel(tuple(ranges), c, args.mass, args.amplitude, args.re_f, outputs)
    with engine_from_args(args) as engine:
        result = sobol_indices(model, ranges, args.samples, args.seed, engine)
    local = _local(args, c, 1)
    files = {'json': os.path.join(out, 'sobol.json'), 'csv': os.path.join(out, 'sobol.csv'),
             'figure': os.path.join(out, 'sobol.png')}
    doc = dict(result.as_json(), mass=args.mass, amplitude=args.amplitude, re_f=args.re_f,
               local_scores=local.scores())
    write_text_atomic(files['json'], dumps_json(doc) + '\n')
    write_text_atomic(files['csv'], result.csv())
    save_figure(plot_sobol(result, local), files['figure'])
    for note in result.notes():
        print(f'flapping-ros sensitivity: {note}', file=sys.stderr)
    if args.json:
        print(dumps_json(dict(doc, files=files)))
    else:
        print(f'Sobol indices, N = {result.n} ({result.evaluations} runs), M = {args.mass:g}, '
              f'A = {args.amplitude:g}, Re_f = {args.re_f:g}')
        print(f'  {"constant":<12}' + ''.join(f'{q + " S1/ST":>22}' for q in result.indices))
        for j, name in enumerate(result.names):
            print(f'  {name:<12}' + ''.join(
                f'{idx["S1"][j]:>11.3f}/{idx["ST"][j]:<10.3f}' for idx in result.indices.values()))
        print('wrote ' + ', '.join(files.values()))
    return 0
