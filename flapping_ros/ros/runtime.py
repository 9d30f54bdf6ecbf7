"""What every executable node of this package does the same way (no rclpy import here).

* SIGINT and SIGTERM request a clean stop instead of raising (``ros2 run`` started from a
  script does not forward signals to its child, so the node must handle both itself).
* Its own options are separated from ``--ros-args ...`` as rcl does, with a one-line error
  for ROS arguments that rcl refuses.
* Before DDS starts, the shared-memory files that dead Fast DDS processes (SIGKILL) left in
  /dev/shm are removed (:mod:`flapping_ros.ros.shm_cleanup`: only files no live process holds).
"""
import contextlib
import os
import signal
import threading
import traceback

from flapping_ros.util.errors import FlappingInputError, first_line


@contextlib.contextmanager
def stop_on_signals(on_stop):
    """Within the block, SIGINT and SIGTERM call ``on_stop()`` (main thread only)."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, lambda signum, frame: on_stop())
                    for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def own_arguments(prog, argv):
    """``argv`` without its ROS arguments (rcl's own parser); FlappingInputError if rcl refuses."""
    from rclpy.utilities import remove_ros_args

    try:
        return remove_ros_args([prog] + list(argv))[1:]
    except Exception as error:  # rcl's argument parser (RCLInvalidROSArgsError)
        first = first_line(error).split(', at ')[0]
        raise FlappingInputError(f'bad ROS arguments ({first}); see "{prog} --help"') from None


def init_context(prog, argv):
    """A fresh rclpy context initialised with ``argv``'s ROS arguments, without rclpy's own
    signal handlers (see :func:`stop_on_signals`); FlappingInputError if rcl refuses them."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from flapping_ros.ros.shm_cleanup import remove_stale_files

    remove_stale_files()
    context = rclpy.Context()
    try:
        rclpy.init(args=[prog, *argv], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
    except Exception as error:  # rcl's argument parser (RCLError, UnknownROSArgsError)
        first = first_line(error).split(', at ')[0]
        raise FlappingInputError(f'bad ROS arguments ({first}); see "{prog} --help"') from None
    return context


class StopRequest:
    """A stop request (callable, for :func:`stop_on_signals`) passed on to the object doing
    the work (its ``stop_requested`` flag) once that object exists; a signal that arrives
    before then is not lost."""

    def __init__(self):
        self.requested = False
        self._target = None

    def __call__(self):
        self.requested = True
        if self._target is not None:
            self._target.stop_requested = True

    def attach(self, target):
        self._target = target
        target.stop_requested = self.requested


def describe_exception(error, where=True):
    """One line for an exception: its type and first message line, and (``where``) the file
    and line it was raised at, e.g. ``ValueError: 10 is not a valid Type (parameter.py:117)``."""
    text = type(error).__name__
    if str(error).strip():
        text += f': {first_line(error)}'
    frames = traceback.extract_tb(error.__traceback__) if where else []
    if frames:
        text += f' ({os.path.basename(frames[-1].filename)}:{frames[-1].lineno} in ' \
                f'{frames[-1].name})'
    return text
