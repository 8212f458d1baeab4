import dataclasses
import math
from collections.abc import Callable

import pytest

from negotiation.validation import (
    require_finite,
    require_in_range,
    require_interval,
    require_non_negative,
    require_ordered,
    require_positive,
    require_rgb_fields,
)


@pytest.mark.parametrize(
    ("check", "message"),
    [
        (lambda: require_finite("P.x", math.nan, "m"),
         "P.x must be a finite number [m], got nan"),
        (lambda: require_positive("P.v", 0.0, "m/s"),
         "P.v must be a finite number > 0 [m/s], got 0.0"),
        (lambda: require_positive("P.v", math.inf, "m/s"),
         "P.v must be a finite number > 0 [m/s], got inf"),
        (lambda: require_non_negative("P.s", -1.0, "s"),
         "P.s must be a finite number >= 0 [s], got -1.0"),
        (lambda: require_in_range("P.c", 1.5, 0.0, 1.0, "-"),
         "P.c must lie in [0.0, 1.0] [-], got 1.5"),
        (lambda: require_interval("P.a", 0.0, 0.0, 1.0, low_open=True),
         "P.a must lie in (0.0, 1.0], got 0.0"),
        (lambda: require_interval("P.a", 1.0, 0.0, 1.0, high_open=True, unit="m"),
         "P.a must lie in [0.0, 1.0) [m], got 1.0"),
        (lambda: require_interval("P.a", math.nan, 0.0, 1.0),
         "P.a must lie in [0.0, 1.0], got nan"),
        (lambda: require_ordered("P.lo", 2.0, "hi", 1.0, "m"),
         "P.lo must be below hi [m], got P.lo=2.0 >= hi=1.0"),
    ],
)
def test_checks_name_the_value_and_what_is_allowed(
    check: Callable[[], None], message: str
) -> None:
    with pytest.raises(ValueError) as info:
        check()
    assert str(info.value) == message


def test_interval_ends_are_open_or_closed_as_asked() -> None:
    require_interval("a", 0.0, 0.0, 1.0)
    require_interval("a", 1.0, 0.0, 1.0)
    require_interval("a", 0.5, 0.0, 1.0, low_open=True, high_open=True)
    with pytest.raises(ValueError):
        require_interval("a", 0.0, 0.0, 1.0, low_open=True)
    with pytest.raises(ValueError):
        require_interval("a", 1.0, 0.0, 1.0, high_open=True)


def test_rgb_fields_are_checked() -> None:
    @dataclasses.dataclass(frozen=True)
    class Colours:
        fill: tuple = (0, 0, 0)
        name: str = "x"

    require_rgb_fields(Colours())
    with pytest.raises(ValueError, match=r"Colours.fill must be an RGB triple in 0..255, "
                       r"got \(0, 0, 256\)"):
        require_rgb_fields(Colours(fill=(0, 0, 256)))
    with pytest.raises(ValueError, match="Colours.fill must be an RGB triple"):
        require_rgb_fields(Colours(fill=(0.5, 0, 0)))
