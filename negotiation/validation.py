"""Checks for parameter objects: each raises ``ValueError`` naming the value and its range."""

from __future__ import annotations

import math


def require_finite(name: str, value: float, unit: str) -> None:
    """Reject NaN and infinities."""
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number [{unit}], got {value!r}")


def require_positive(name: str, value: float, unit: str) -> None:
    """Require a finite value > 0."""
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")


def require_non_negative(name: str, value: float, unit: str) -> None:
    """Require a finite value >= 0."""
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")


def require_in_range(name: str, value: float, low: float, high: float, unit: str) -> None:
    """Require ``low <= value <= high``."""
    require_interval(name, value, low, high, unit=unit)


def require_interval(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> None:
    """Require a finite ``value`` between ``low`` and ``high``, each end open or closed."""
    ok = math.isfinite(value) and (value > low if low_open else value >= low)
    if not (ok and (value < high if high_open else value <= high)):
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        suffix = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must lie in {left}{low}, {high}{right}{suffix}, got {value!r}")


def require_ordered(low_name: str, low: float, high_name: str, high: float, unit: str) -> None:
    """Require ``low < high``."""
    if not low < high:
        raise ValueError(
            f"{low_name} must be below {high_name} [{unit}], got {low_name}={low!r} >= "
            f"{high_name}={high!r}"
        )


def require_rgb_fields(params: object) -> None:
    """Require every tuple-valued field of the dataclass ``params`` to be an RGB triple."""
    owner = type(params).__name__
    for name in getattr(params, "__dataclass_fields__", {}):
        value = getattr(params, name)
        if isinstance(value, tuple) and not (
            len(value) == 3 and all(isinstance(c, int) and 0 <= c <= 255 for c in value)
        ):
            raise ValueError(f"{owner}.{name} must be an RGB triple in 0..255, got {value!r}")
