"""The one finite-number check and the one first-line helper (flapping_ros.util.errors)."""
import math

import pytest

from flapping_ros.util.errors import (
    FlappingInputError,
    first_line,
    require_finite,
    require_positive_finite,
)


@pytest.mark.parametrize('value, options, message', [
    ('abc', {}, "x must be a number, got 'abc'"),
    (None, {}, 'x must be a number, got None'),
    (True, {}, 'x must be a number, got True'),
    (math.nan, {}, 'x must be finite, got nan'),
    (-math.inf, {'hint': '; allowed [0, 1]'}, 'x must be finite, got -inf; allowed [0, 1]'),
    (0.0, {'above': 0.0}, 'x must be finite and > 0, got 0.0'),
    (math.inf, {'above': 0.0}, 'x must be finite and > 0, got inf'),
    (-1, {'at_least': 0.0}, 'x must be finite and >= 0, got -1'),
])
def test_require_finite_refuses_with_one_line(value, options, message):
    with pytest.raises(FlappingInputError) as error:
        require_finite('x', value, **options)
    assert str(error.value) == message


def test_require_finite_returns_floats():
    assert require_finite('x', '2.5') == 2.5
    assert require_finite('x', 0, at_least=0.0) == 0.0
    assert require_finite('x', -3) == -3.0
    assert require_positive_finite('x', 1e-300) == 1e-300
    with pytest.raises(FlappingInputError, match='must be finite and > 0, got -1'):
        require_positive_finite('x', -1)


def test_first_line():
    assert first_line(ValueError('\n  first\nsecond\n')) == 'first'
    assert first_line(KeyError()) == 'KeyError'
    assert first_line(RuntimeError('   ')) == 'RuntimeError'
