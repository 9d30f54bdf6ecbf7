"""``python -m flapping_ros.cli``: the same as the ``flapping-ros`` command."""
import sys

from flapping_ros.cli.main import main

sys.exit(main())
