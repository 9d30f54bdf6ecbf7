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

from flapping_ros.util.errors import FlappingInputError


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
    parser.add_argument('--node', metavar='NAME',
                        help='analyse only the runs of this rig node (fully qualified, e.g. '
                        '/flapping_sim2) when several rigs published on one namespace')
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


def _wall(ns):
    import datetime
    if ns is None:
        return 'unknown'
    return datetime.datetime.fromtimestamp(ns * 1e-9, datetime.timezone.utc).strftime(
        '%Y-%m-%d %H:%M:%S UTC')


def run_lines(analysis):
    """One line per run (node, first wall time, time span), its missing-stamp counts, notes."""
    lines = []
    for run in analysis.runs:
        what = {'first': '', 'restart': ', the rig restarted (its clock went back)',
                'new publisher': ', a new publisher'}.get(run.cause, '')
        lines.append(f'{run.rig} run {run.run}: node {run.node or "unknown"}, first sample at '
                     f'{_wall(run.first_wall_ns)}, t = {run.time_from_s:.6g} .. '
                     f'{run.time_to_s:.6g} s, {run.samples} samples{what}')
        if run.analysis_missing_stamps is not None:
            spans = ', '.join(f'{a:.6g}-{b:.6g} s' for a, b in run.holes[:3])
            more = f' (+{len(run.holes) - 3} more)' if len(run.holes) > 3 else ''
            lines.append(f'  missing stamps (counted by analyze on the publish grid): '
                         f'{run.analysis_missing_stamps}'
                         + (f' in {len(run.holes)} gap(s): {spans}{more}' if run.holes else ''))
        elif run.grid_note:
            lines.append(f'  missing stamps: not counted by analyze ({run.grid_note})')
        if run.rig_missing_stamps is not None:
            lines.append(f'  missing stamps (counted by the rig): {run.rig_missing_stamps} since '
                         f'the node started, {run.rig_missing_in_window} while recorded')
        if run.missing_agree is False:
            lines.append(f'  WARNING: the counts disagree between t = {run.window_s[0]:.6g} and '
                         f'{run.window_s[1]:.6g} s: the rig counted '
                         f'{run.rig_missing_in_window}, analyze {run.analysis_missing_in_window};'
                         ' samples were lost between the rig and the bag, or a count is wrong')
        lines.extend(f'  {note}' for note in run.notes)
    return lines


def table_lines(analysis):
    """The human-readable table of the results, and a note per segment where needed."""
    bag = analysis.bag
    lines = [f"bag {bag['path']}: {'complete' if bag['complete'] else 'INCOMPLETE (recovered)'}"
             f", {bag['messages']} messages, {len(analysis.runs)} run(s), "
             f"{len(analysis.segments)} segment(s)"]
    lines.extend(run_lines(analysis))
    header = (f"{'rig':<8} {'run':>3} {'seg':>3} {'t_from':>8} {'t_to':>8} {'Re_f':>8} "
              f"{'A':>6} {'M':>6} {'tau_fit':>8} {'tau_model':>9} {'St':>10} {'St_model':>10} "
              f"{'dSt':>7} "
              f"{'Re_U':>9} {'Re_U_model':>10}  state")
    lines.append(header)
    lines.append('-' * len(header))
    notes = []
    several = len({r.rig for r in analysis.results}) > 1
    for r in analysis.results:
        where = (f'rig {r.rig} ' if several else '') + (
            f'run {r.run} ' if len(analysis.runs) > 1 else '') + f'segment {r.index}'
        error = r.strouhal_error
        lines.append(
            f'{r.rig:<8} {r.run:>3} {r.index:>3} {r.t_start:>8.1f} {r.t_end:>8.1f} '
            f'{r.re_f:>8.4g} {r.amplitude:>6.3g} {r.mass:>6.3g} {_number(r.tau_fit):>8} '
            f'{_number(r.tau_model):>9} {_st_cell(r.state, r.strouhal):>10} '
            f'{_st_cell(r.model_state, r.model_strouhal):>10} '
            f'{("-" if error is None else f"{100 * error:+.2f}%"):>7} '
            f'{_number(r.re_u if r.state != "stationary" else 0.0):>9} '
            f'{_number(r.model_re_u):>10}  {r.state}')
        if r.cause == 'reset':
            notes.append(f'  {where}: starts at a reset of the rig (x\' = 0, '
                         f'v_x\' = {_number(r.initial_speed)} set)')
        if not r.start_recorded:
            notes.append(f'  {where}: the recording starts after these parameters took effect; '
                         'from its first sample')
        if r.tau_fit is None:
            notes.append(f'  {where}: {r.tau_note}')
        if not r.settled:
            last = (f' (last St {_number(r.last_strouhal)}, not a result)'
                    if r.last_strouhal is not None else '')
            notes.append(f'  {where}: {r.settle_note}{last}')
        elif r.unmeasured_half_strokes:
            notes.append(f'  {where}: {r.unmeasured_half_strokes} half strokes not measured '
                         f'(a boundary in a sample gap longer than 1/{r.samples_needed} '
                         'period)')
    if notes:
        lines.append('notes:')
        lines.extend(notes)
    lines.append("t' in flapping periods; tau' > 0: growth (stationary state unstable), < 0: "
                 "decay; St = 2A/U', Re_U = Re_f U'/A; *_model: flapping_ros.model.stability / "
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
    from flapping_ros.recording.traces import PARAMETERS_SUFFIX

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
    from flapping_ros.recording.analysis import analyze_bag

    def progress(text):
        if not args.quiet:
            print(f'analyze: {text}', file=sys.stderr, flush=True)

    if args.curve_points is not None and args.curve_points < 0:
        raise FlappingInputError(f'--curve-points must be >= 0, got {args.curve_points}')
    analysis = analyze_bag(args.bag, progress, node=args.node)
    analysis.warnings.extend(damage_notes(analysis.bag))
    for warning in analysis.warnings:
        print(f'analyze: warning: {warning}', file=sys.stderr, flush=True)
    for run in analysis.runs:
        if run.missing_agree is False:
            print(f'analyze: WARNING: {run.rig} run {run.run}: the rig counted '
                  f'{run.rig_missing_in_window} missing stamps, analyze '
                  f'{run.analysis_missing_in_window} on the publish grid', file=sys.stderr,
                  flush=True)
    figures, figure_error = [], None
    if not args.no_figures:
        from flapping_ros.recording.figures import CURVE_POINTS, write_figures
        out_dir = args.out_dir or default_out_dir(args.bag)
        try:
            figures = write_figures(analysis, out_dir, progress,
                                    CURVE_POINTS if args.curve_points is None
                                    else args.curve_points)
        except FlappingInputError as error:
            figure_error = str(error)
        except OSError as error:
            figure_error = (f'cannot write figures to {out_dir}: {error.strerror}; choose '
                            '--out-dir')
    csv_path = write_csv(analysis, args.csv) if args.csv else None
    if args.json:
        print(json.dumps({'bag': analysis.bag, 'warnings': analysis.warnings,
                          'runs': [run.as_dict() for run in analysis.runs],
                          'segments': [r.as_dict() for r in analysis.results],
                          'figures': figures, 'csv': csv_path}, indent=2))
    else:
        print('\n'.join(table_lines(analysis)))
        for path in figures:
            print(f'figure: {path}')
        if csv_path:
            print(f'csv: {csv_path}')
    if figure_error is not None:   # the results above stand; the figures are not written
        print(f'analyze: error: {figure_error}', file=sys.stderr, flush=True)
        return 1
    return 0


def main(argv=None):
    """Entry point of the ``analyze`` console script (``ros2 run flapping_ros analyze BAG``)."""
    from flapping_ros.cli.main import run_command
    return run_command('analyze', sys.modules[__name__], argv)


if __name__ == '__main__':
    sys.exit(main())
