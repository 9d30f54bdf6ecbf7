"""St and tau' per constant-parameter segment of a recording, beside the model's predictions.

``flapping-ros analyze BAG`` (or ``ros2 run flapping_ros analyze BAG``) reads a bag recorded
from the rig (directory or .mcap, also one whose recorder was killed), splits it where the
rig's parameters changed, and prints per segment: tau' fitted to the early exponential growth
or decay of the half-stroke-averaged |v_x'| and the model's tau' (stability.tau_prime); the
terminal St and Re_U if the segment settled, saying so plainly if it did not, and the model's
(return_map.terminal_state). ``--json`` prints the same as JSON, ``--csv`` writes a table, and
three PNG figures are written (velocity, early growth, St against Re_f).
"""
import csv
import json
import math
import os
import sys

from .errors import FlappingInputError


def add_arguments(parser):
    parser.add_argument('bag', help='bag directory written by `flapping-ros record` (or .mcap)')
    parser.add_argument('--json', action='store_true', help='print the results as JSON')
    parser.add_argument('--csv', metavar='PATH', help='also write the table as CSV to PATH')
    parser.add_argument('--out-dir', metavar='DIR',
                        help='directory for the figures (default: BAG_analysis next to the bag)')
    parser.add_argument('--no-figures', action='store_true', help='do not draw figures')
    parser.add_argument('--curve-points', type=int, default=None, metavar='N',
                        help='Re_f values of the model St curve in strouhal.png (default 24; '
                        '0: no curve)')
    parser.add_argument('-q', '--quiet', action='store_true', help='no progress messages')


def default_out_dir(bag):
    path = os.path.normpath(str(bag))
    if path.endswith('.mcap'):
        path = path[:-len('.mcap')]
    return path + '_analysis'


def _number(value, digits=4):
    if value is None:
        return '-'
    if isinstance(value, float) and math.isinf(value):
        return 'inf'
    if isinstance(value, float) and math.isnan(value):
        return 'nan'
    return f'{value:.{digits}g}'


def _st_cell(state, strouhal):
    if state == 'stationary':
        return 'stationary'
    return _number(strouhal)


def table_lines(analysis):
    """The human-readable table of the results, and a note per segment where needed."""
    bag = analysis.bag
    lines = [f"bag {bag['path']}: {'complete' if bag['complete'] else 'INCOMPLETE (recovered)'}"
             f", {bag['messages']} messages, {len(analysis.segments)} segment(s)"]
    header = (f"{'rig':<8} {'seg':>3} {'t_from':>8} {'t_to':>8} {'Re_f':>8} {'A':>6} {'M':>6} "
              f"{'tau_fit':>8} {'tau_model':>9} {'St':>10} {'St_model':>10} {'dSt':>7} "
              f"{'Re_U':>9} {'Re_U_model':>10}  state")
    lines.append(header)
    lines.append('-' * len(header))
    notes = []
    several = len({r.rig for r in analysis.results}) > 1
    for r in analysis.results:
        where = f'rig {r.rig} segment {r.index}' if several else f'segment {r.index}'
        error = r.strouhal_error
        lines.append(
            f'{r.rig:<8} {r.index:>3} {r.t_start:>8.1f} {r.t_end:>8.1f} {r.re_f:>8.4g} '
            f'{r.amplitude:>6.3g} {r.mass:>6.3g} {_number(r.tau_fit):>8} '
            f'{_number(r.tau_model):>9} {_st_cell(r.state, r.strouhal):>10} '
            f'{_st_cell(r.model_state, r.model_strouhal):>10} '
            f'{("-" if error is None else f"{100 * error:+.2f}%"):>7} '
            f'{_number(r.re_u if r.state != "stationary" else 0.0):>9} '
            f'{_number(r.model_re_u):>10}  {r.state}')
        if r.cause == 'reset':
            notes.append(f'  {where}: starts at a reset of the rig (x\' = 0, '
                         f'v_x\' = {_number(r.initial_speed)})')
        if r.tau_fit is None:
            notes.append(f'  {where}: {r.tau_note}')
        if not r.settled:
            notes.append(f'  {where}: {r.settle_note}')
    if notes:
        lines.append('notes:')
        lines.extend(notes)
    lines.append("t' in flapping periods; tau' > 0: growth (stationary state unstable), < 0: "
                 "decay; St = 2A/U', Re_U = Re_f U'/A; *_model: flapping_ros.stability / "
                 "return_map for the same M, A, Re_f, constants and initial speed")
    return lines


def write_csv(analysis, path):
    rows = [r.as_dict() for r in analysis.results]
    fields = list(rows[0]) if rows else []
    try:
        with open(path, 'w', newline='', encoding='utf-8') as stream:
            writer = csv.DictWriter(stream, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)
    except OSError as error:
        raise FlappingInputError(f'cannot write CSV {path}: {error.strerror}') from None
    return path


def damage_notes(bag):
    """A warning per damaged range that held (or may have held) rig/parameters messages.

    A parameter change lost in a damaged chunk cannot split the segments, so the segment
    spanning that range may mix two parameter sets. ``bag``: ``BagReader.summary()``.
    """
    from .segment_analysis import PARAMETERS_SUFFIX

    notes = []
    for damaged in bag.get('health', {}).get('damaged', []):
        lost = damaged.get('lost_by_topic')
        where = f"bytes {damaged['start']}-{damaged['end']}"
        if lost is None:
            held = 'an unknown number of messages, possibly rig/parameters ones'
        else:
            count = sum(n for topic, n in lost.items() if topic.endswith(PARAMETERS_SUFFIX))
            if not count:
                continue
            held = f'{count} rig/parameters message{"s" if count != 1 else ""}'
        notes.append(f'the damaged range at {where} held {held}: a parameter change there '
                     'may be missing, so the segment spanning it may mix two parameter sets')
    return notes


def run(args):
    from .segment_analysis import analyze_bag

    def progress(text):
        if not args.quiet:
            print(f'analyze: {text}', file=sys.stderr, flush=True)

    if args.curve_points is not None and args.curve_points < 0:
        raise FlappingInputError(f'--curve-points must be >= 0, got {args.curve_points}')
    analysis = analyze_bag(args.bag, progress)
    analysis.warnings.extend(damage_notes(analysis.bag))
    for warning in analysis.warnings:
        print(f'analyze: warning: {warning}', file=sys.stderr, flush=True)
    figures = []
    if not args.no_figures:
        from .analysis_figures import CURVE_POINTS, write_figures
        out_dir = args.out_dir or default_out_dir(args.bag)
        try:
            figures = write_figures(analysis, out_dir, progress,
                                    CURVE_POINTS if args.curve_points is None
                                    else args.curve_points)
        except OSError as error:
            raise FlappingInputError(
                f'cannot write figures to {out_dir}: {error.strerror}; choose --out-dir') \
                from None
    csv_path = write_csv(analysis, args.csv) if args.csv else None
    if args.json:
        print(json.dumps({'bag': analysis.bag, 'warnings': analysis.warnings,
                          'segments': [r.as_dict() for r in analysis.results],
                          'figures': figures, 'csv': csv_path}, indent=2))
    else:
        print('\n'.join(table_lines(analysis)))
        for path in figures:
            print(f'figure: {path}')
        if csv_path:
            print(f'csv: {csv_path}')
    return 0


def main(argv=None):
    """Entry point of the ``analyze`` console script (``ros2 run flapping_ros analyze BAG``)."""
    from .cli import run_command
    return run_command('analyze', sys.modules[__name__], argv)


if __name__ == '__main__':
    sys.exit(main())
