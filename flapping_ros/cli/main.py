"""``flapping-ros``: the command line for pip users (and everyone else).

Each subcommand lives in its own module. Two kinds:
* ``argparse`` modules define ``add_arguments(parser)`` and ``run(args) -> int``;
* ``node`` modules are ROS nodes whose ``main(argv)`` takes its own arguments and
  ``--ros-args ...`` exactly as ``ros2 run flapping_ros <name>`` would pass them.
Bad input (FlappingInputError) is printed as one line, ``flapping-ros <cmd>: error: ...``,
and the exit status is 2.
"""
import importlib
import sys

from flapping_ros.util.command_line import OneLineArgumentParser, report_error
from flapping_ros.util.errors import FlappingInputError

#: name -> (module, kind, one-line help)
COMMANDS = {
    'solve': ('flapping_ros.cli.solve', 'argparse',
              'stability, Re_f* and every flight branch for given M, A, Re_f'),
    'sim': ('flapping_ros.ros.sim_node', 'node', 'run the live simulated rig (ROS 2 node)'),
    'record': ('flapping_ros.ros.record_node', 'node', 'record the rig to an MCAP bag'),
    'replay': ('flapping_ros.ros.replay_node', 'node', 'republish an MCAP bag with its timing'),
    'foxglove': ('flapping_ros.ros.foxglove_bridge', 'node',
                 'serve the live rig to Foxglove / Lichtblick (ws://127.0.0.1:8765)'),
    'analyze': ('flapping_ros.cli.analyze', 'argparse',
                'St and tau\' per constant-parameter segment of a recording'),
    'bag': ('flapping_ros.cli.bag', 'argparse',
            'bag info BAG, bag repair BAG [-o OUT]: inspect and salvage recordings'),
    'paper': ('flapping_ros.cli.paper', 'argparse',
              "reproduce the paper's figures and tables"),
    'calibrate': ('flapping_ros.cli.calibrate', 'argparse',
                  'fit constants to force coefficients or free-flight speeds'),
    'uncertainty': ('flapping_ros.cli.uncertainty', 'argparse',
                    "Monte Carlo bands of St, Re_U, tau', Re_f* and the fold"),
    'sensitivity': ('flapping_ros.cli.sensitivity', 'argparse',
                    'local (Fig. 5) or global (--global, Sobol) sensitivity to the constants'),
}


def run_command(prog, module, argv):
    """Parse ``argv`` for an argparse command module and run it with one-line errors."""
    parser = OneLineArgumentParser(prog=prog,
                                   description=module.__doc__.strip().splitlines()[0])
    module.add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return int(module.run(args) or 0)
    except FlappingInputError as error:
        report_error(prog, error)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. piped into `head`
        sys.stderr.close()
        return 0


def main(argv=None):
    """Entry point of the ``flapping-ros`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ('-h', '--help') or argv[0] not in COMMANDS:
        lines = [f'  {name:<11} {text}' for name, (_, _, text) in COMMANDS.items()]
        usage = 'usage: flapping-ros {' + ','.join(COMMANDS) + '} ...\n\ncommands:\n'
        stream = sys.stdout if argv and argv[0] in ('-h', '--help') else sys.stderr
        print(usage + '\n'.join(lines), file=stream)
        if argv and argv[0] not in ('-h', '--help'):
            report_error('flapping-ros', f'unknown command {argv[0]!r}; choose one of the above')
        return 0 if stream is sys.stdout else 2
    name, rest = argv[0], argv[1:]
    module_name, kind, _ = COMMANDS[name]
    module = importlib.import_module(module_name)
    if kind == 'node':
        return int(module.main(rest) or 0)
    return run_command(f'flapping-ros {name}', module, rest)


if __name__ == '__main__':
    sys.exit(main())
