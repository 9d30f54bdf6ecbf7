"""The one error type for bad user input (parameters, config files, recordings), and the one
check that a number is finite (and above a bound)."""
import math


class FlappingInputError(ValueError):
    """A value, file or option supplied by the user is invalid.

    The message is one line that says what is wrong and what to do; command-line tools print it
    without a traceback and exit non-zero, ROS nodes return it as the reason a parameter change
    was refused.
    """


def require_finite(name, value, *, above=None, at_least=None, hint=''):
    """Return ``value`` as a float if it is a finite number (and > ``above``, >= ``at_least``).

    Parameters
    ----------
    name : str
        How the message names the value, e.g. ``'mass M'`` or ``'--rate'``.
    value : object
        Anything ``float()`` accepts, except a bool.
    above, at_least : float, optional
        Exclusive / inclusive lower bound.
    hint : str
        Appended to the message for a number that fails (e.g. the allowed range).

    Raises
    ------
    FlappingInputError
        One line: ``<name> must be a number, got <value>`` or
        ``<name> must be finite[ and > <above> | and >= <at_least>], got <value><hint>``.
    """
    if isinstance(value, bool):
        raise FlappingInputError(f'{name} must be a number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FlappingInputError(f'{name} must be a number, got {value!r}') from None
    if above is not None:
        need, bad = f'finite and > {above:g}', not number > above
    elif at_least is not None:
        need, bad = f'finite and >= {at_least:g}', not number >= at_least
    else:
        need, bad = 'finite', False
    if bad or not math.isfinite(number):
        raise FlappingInputError(f'{name} must be {need}, got {value!r}{hint}')
    return number


def require_positive_finite(name, value):
    """Return ``value`` as a float, or raise FlappingInputError if it is not finite and > 0."""
    return require_finite(name, value, above=0.0)


def first_line(error):
    """The first line of an exception's message (stripped), or its type name if it has none.

    For one-line reports of errors raised by libraries whose messages run over several lines
    (YAML parsers, rcl's argument parser, rclpy's name checks).
    """
    return (str(error).strip().splitlines() or [type(error).__name__])[0]
