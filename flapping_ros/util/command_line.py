"""One-line command-line errors shared by every command and node (no ROS import)."""
import argparse
import sys


def report_error(prog, error):
    """Print a one-line error for the user (no traceback)."""
    message = ' '.join(str(error).split())
    print(f'{prog}: error: {message}', file=sys.stderr)


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line (``prog: error: ...``, exit status 2)."""

    def error(self, message):
        report_error(self.prog, f'{message} (see --help)')
        sys.exit(2)
