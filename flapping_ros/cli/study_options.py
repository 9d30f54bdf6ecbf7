"""Command-line options shared by the study commands (calibrate, uncertainty, sensitivity)."""
import argparse

from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.output_directory import prepare_output_directory


def seed_value(text):
    """``--seed``: a whole number >= 0 (numpy's generators and SALib refuse negative seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a whole number >= 0, got {text!r}') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'expected a whole number >= 0, got {value}')
    return value


def add_engine_arguments(parser, default_workers_text='one per core'):
    """``--workers``, ``--scheduler``, ``--no-progress``, ``--seed``."""
    group = parser.add_argument_group('where the work runs (Dask)')
    group.add_argument('--workers', type=int, default=None,
                       help=f'local Dask workers on 127.0.0.1 (default: {default_workers_text}; '
                            '1: in this process)')
    group.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                       help='use a running Dask scheduler instead of a local cluster')
    group.add_argument('--no-progress', action='store_true', help='no progress bar')
    group.add_argument('--seed', type=seed_value, default=0,
                       help='seed of all sampling, >= 0 (default 0)')


def engine_from_args(args, default_workers=None):
    """The :class:`~flapping_ros.studies.engine.Engine` chosen by the options (not entered)."""
    from flapping_ros.studies.engine import Engine
    from flapping_ros.util.progress import default_workers as cores

    workers = args.workers if args.workers is not None else (
        cores() if default_workers is None else default_workers)
    if workers < 1:
        raise FlappingInputError(f'--workers must be >= 1, got {workers}')
    return Engine(workers=workers, scheduler=args.scheduler, progress=not args.no_progress)


def output_folder(path):
    """Create ``path`` (and parents) for the study's files; one-line error if impossible."""
    return prepare_output_directory(path, '--out')
