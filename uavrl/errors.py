"""One error type for bad user input, and the range checks that raise it.

Every message names the key, the value and the allowed range, on one line, so entry points can
print it and exit with status 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any


class ConfigError(ValueError):
    """A configuration key or a design parameter is missing, malformed or out of range."""


def as_number(key: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise ConfigError naming ``key``."""
    if isinstance(value, bool):
        raise ConfigError(f"{key}={value!r} must be a number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key}={value!r} must be a number") from None
    if not math.isfinite(x):
        raise ConfigError(f"{key}={value!r} must be a finite number")
    return x


def _bound(x: float, open_: bool, lower: bool) -> str:
    if lower:
        return f"> {x:g}" if open_ else f">= {x:g}"
    return f"< {x:g}" if open_ else f"<= {x:g}"


def check_range(
    key: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
) -> float:
    """Check ``low (<|<=) value (<|<=) high`` and return the value as float (or int).

    Raises:
        ConfigError: one line ``key=value is out of range: allowed ...``.
    """
    x = as_number(key, value)
    if integer and x != int(x):
        raise ConfigError(f"{key}={value!r} must be an integer")
    parts = []
    if low is not None:
        parts.append(_bound(low, low_open, True))
    if high is not None:
        parts.append(_bound(high, high_open, False))
    bad = (low is not None and (x < low or (low_open and x == low))) or (
        high is not None and (x > high or (high_open and x == high))
    )
    if bad:
        raise ConfigError(f"{key}={value!r} is out of range: allowed {' and '.join(parts)}")
    return int(x) if integer else x


def check_choice(key: str, value: Any, allowed: Iterable[str]) -> str:
    """Check that ``value`` is one of ``allowed`` and return it."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ConfigError(f"{key}={value!r} is not a known option: allowed {', '.join(allowed)}")
    return str(value)
