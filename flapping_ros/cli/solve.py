"""Stability of the stationary state, Re_f* and every flight branch for given M, A, Re_f."""
import math
import sys
import time

from flapping_ros.cli.options import add_constants_arguments, constants_from_args, positive_float
from flapping_ros.model.integrate import PAPER_INITIAL_SPEED
from flapping_ros.model.return_map import (
    RE_F_FLOOR,
    SPEED_RANGE,
    check_solver_inputs,
    steps_needed,
)
from flapping_ros.model.solution import solve
from flapping_ros.util.jsonio import dumps_json


def add_arguments(parser):
    parser.add_argument('--mass', '-M', type=positive_float, required=True,
                        help='dimensionless mass M = (m + m11) / (rho l^2)')
    parser.add_argument('--amplitude', '-A', type=positive_float, required=True,
                        help='dimensionless amplitude A = a / l')
    parser.add_argument('--re-f', type=positive_float, required=True,
                        help='flapping Reynolds number Re_f = rho a f l / mu')
    parser.add_argument('--v0', type=positive_float, default=PAPER_INITIAL_SPEED,
                        help='initial speed v_x\'(0) for the terminal state (paper: 0.01)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    add_constants_arguments(parser)


#: Above this many RK4 steps per half stroke (A/M above ~150) solve prints its stages.
SLOW_STEPS = 1000


def _progress_for(mass, amplitude, re_f, c):
    """A stderr reporter for stiff inputs (None when the solve takes a few seconds at most)."""
    check_solver_inputs(mass, amplitude, re_f)
    steps = steps_needed(SPEED_RANGE[1] * amplitude, mass, amplitude, max(re_f, RE_F_FLOOR),
                         constants=c)
    if steps <= SLOW_STEPS:
        return None
    start = time.monotonic()
    print(f'solve: A/M = {amplitude / mass:g} is stiff ({steps} RK4 steps per half stroke); '
          f'expect up to ~{max(10, steps * 0.003):.0f} s', file=sys.stderr, flush=True)

    def report(text):
        print(f'solve: {time.monotonic() - start:6.1f} s  {text}', file=sys.stderr, flush=True)

    return report


def _number(value):
    return 'inf' if value == math.inf else ('-inf' if value == -math.inf else f'{value:.6g}')


def format_text(result):
    """The human-readable report."""
    s, inputs = result['stationary'], result['inputs']
    lines = [f"M = {_number(inputs['mass'])}, A = {_number(inputs['amplitude'])}, "
             f"Re_f = {_number(inputs['re_f'])}",
             f"stationary state: {'stable' if s['stable'] else 'unstable'} "
             f"(half-stroke multiplier {s['multiplier']:.6g}), "
             f"tau' = {_number(s['tau_prime'])} (eq. 5.3: {_number(s['tau_prime_eq_5_3'])})",
             f"Re_f* = {_number(result['re_f_star'])} "
             f"(eq. 5.2: {_number(result['re_f_star_eq_5_2'])})",
             'flight branches:' if result['branches'] else 'flight branches: none']
    for b in result['branches']:
        lines.append(f"  U' = {b['mean_speed']:.6g}  St = {b['strouhal']:.6g}  "
                     f"Re_U = {b['re_u']:.6g}  multiplier {b['multiplier']:.4g}  "
                     f"{'stable' if b['stable'] else 'unstable'}")
    reached = 'stationary (St = inf)' if result['terminal'] is None else \
        f"flight, St = {result['strouhal']:.6g}"
    if result.get('undetermined'):
        reached = f"undetermined: {result['undetermined']}"
    elif result.get('linear_half_strokes') is not None:
        way = 'decays' if s['log_multiplier'] < 0 else 'grows'
        reached = (f"{way} linearly (multiplier {s['multiplier']:.6g}) for "
                   f"~{result['linear_half_strokes']:.3g} half strokes, then {reached}")
    lines.append(f"from v_x'(0) = {_number(inputs['v0'])}: {reached}")
    return '\n'.join(lines)


def run(args):
    c = constants_from_args(args)
    progress = _progress_for(args.mass, args.amplitude, args.re_f, c)
    result = solve(args.mass, args.amplitude, args.re_f, constants=c, v0=args.v0,
                   progress=progress).as_dict()
    if args.json:
        print(dumps_json(result))
    else:
        print(format_text(result))
    return 0
