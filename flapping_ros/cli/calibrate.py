"""Fit aerodynamic constants to force coefficients, a recording or free-flight speeds.

Weighted least squares. ``flapping-ros calibrate coefficients DATA.csv`` (columns alpha_deg,
re, c_l, c_d, optional sigma_c_l, sigma_c_d), ``flapping-ros calibrate recording BAG`` (C_L,
C_D per quasi-steady sample of odom, wrench/lift, wrench/drag and rig/parameters) or
``flapping-ros calibrate flight DATA.csv`` (columns mass, amplitude, re_f and u_prime or
strouhal, optional sigma). Writes OUT/constants.yaml (for ``--constants``
of every command), OUT/fit.json (for ``uncertainty --from-fit``) and OUT/residuals.png.
"""
import os
import sys

from flapping_ros.cli.options import add_constants_arguments, constants_from_args
from flapping_ros.cli.study_options import add_engine_arguments, engine_from_args, output_folder
from flapping_ros.util.jsonio import dumps_json


def add_arguments(parser):
    sub = parser.add_subparsers(dest='data_kind', metavar='{coefficients,flight}')
    sub.required = True
    for kind, text in (('coefficients', 'measured C_L, C_D (eq. 2.4)'),
                       ('flight', "free-flight U' or St, through the terminal-state solver"),
                       ('recording', 'C_L, C_D per sample of a recorded rig (odom, '
                        'wrench/lift|drag, rig/parameters)')):
        p = sub.add_parser(kind, help=f'fit to {text}', description=f'Fit constants to {text}.')
        p.add_argument('data', metavar='BAG' if kind == 'recording' else 'DATA.csv',
                       help='the measurements (see the module docstring)')
        p.add_argument('--free', default='c_l_i' if kind == 'flight' else 'c_l_i,c_d_pi2_hr',
                       help='constants to fit, comma separated (others fixed at '
                       '--constants / --set / the paper); default %(default)s')
        p.add_argument('--bootstrap', type=int, default=0, metavar='N',
                       help='also N bootstrap refits (seeded by --seed)')
        p.add_argument('--out', default=os.path.join('out', 'calibrate'),
                       help='folder for constants.yaml, fit.json, residuals.png')
        p.add_argument('--json', action='store_true',
                       help='print strict JSON (constants, standard_errors, correlation, free, '
                            'residual_rms, ...)')
        add_constants_arguments(p)
        add_engine_arguments(p, default_workers_text='1')


def run(args):
    from flapping_ros.studies.calibration import (
        CoefficientProblem,
        FlightProblem,
        calibrate,
        constants_yaml_text,
        format_report,
        parse_free,
    )
    from flapping_ros.studies.calibration_data import load_coefficient_csv, load_flight_csv
    from flapping_ros.studies.figures import (
        plot_coefficient_residuals,
        plot_flight_residuals,
        save_figure,
    )
    from flapping_ros.util.figure_files import write_text_atomic

    prior = constants_from_args(args)
    free = parse_free(args.free)
    if args.bootstrap < 0:
        from flapping_ros.util.errors import FlappingInputError
        raise FlappingInputError(f'--bootstrap must be >= 0, got {args.bootstrap}')
    lines = []
    if args.data_kind == 'coefficients':
        problem = CoefficientProblem(load_coefficient_csv(args.data))
        options = {}
        plot = plot_coefficient_residuals
    elif args.data_kind == 'recording':
        from flapping_ros.studies.recording_coefficients import coefficients_from_bag

        recorded = coefficients_from_bag(args.data)
        lines = recorded.report_lines()
        problem = CoefficientProblem(recorded.data)
        options = {}
        plot = plot_coefficient_residuals
    else:
        problem = FlightProblem(load_flight_csv(args.data), prior)
        options = {'jacobian_step': 1e-4, 'diff_step': 1e-5}
        plot = plot_flight_residuals
    out = output_folder(args.out)
    engine = engine_from_args(args, default_workers=1)
    with engine:
        result = calibrate(problem, prior, free, bootstrap=args.bootstrap, seed=args.seed,
                           engine=engine, **options)
    doc = result.as_json()
    doc['data'] = os.path.abspath(args.data)
    if args.data_kind == 'recording':
        doc['samples_used'], doc['samples_dropped'] = recorded.used, recorded.dropped
    for line in lines:
        print(f'flapping-ros calibrate: {line}', file=sys.stderr)
    files = {'constants': os.path.join(out, 'constants.yaml'),
             'fit': os.path.join(out, 'fit.json'),
             'residuals': os.path.join(out, 'residuals.png')}
    write_text_atomic(files['constants'], constants_yaml_text(result, args.data))
    write_text_atomic(files['fit'], dumps_json(doc) + '\n')
    save_figure(plot(problem, result), files['residuals'])
    if args.json:
        for note in result.notes:
            print(f'flapping-ros calibrate: {note}', file=sys.stderr)
        print(dumps_json(dict(doc, files=files)))
    else:
        print(format_report(result))
        print('wrote ' + ', '.join(files.values()))
    return 0
