"""The one error type for bad user input (parameters, config files, recordings)."""


class FlappingInputError(ValueError):
    """A value, file or option supplied by the user is invalid.

    The message is one line that says what is wrong and what to do; command-line tools print it
    without a traceback and exit non-zero, ROS nodes return it as the reason a parameter change
    was refused.
    """


def require_positive_finite(name, value):
    """Return ``value`` as a float, or raise FlappingInputError if it is not finite and > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FlappingInputError(f'{name} must be a number, got {value!r}') from None
    if number != number or number in (float('inf'), float('-inf')):
        raise FlappingInputError(f'{name} must be finite, got {value!r}')
    if number <= 0.0:
        raise FlappingInputError(f'{name} must be > 0, got {value!r}')
    return number
