"""One validation helper, one message shape: "`<name>` must be <what>; got <value>"."""

from __future__ import annotations

import math
from typing import Any

from mlrt_design.errors import ConfigError


def fail(name: str, what: str, value: Any, hint: str = "") -> None:
    """Raise `ConfigError` with the project's message shape."""
    message = f"`{name}` must be {what}; got {value!r}"
    if hint:
        message += f" ({hint})"
    raise ConfigError(message)


def finite(name: str, value: float) -> None:
    """Require a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        fail(name, "a finite number", value)


def positive(name: str, value: float) -> None:
    """Require a finite number > 0."""
    finite(name, value)
    if value <= 0:
        fail(name, "> 0", value)


def non_negative(name: str, value: float) -> None:
    """Require a finite number >= 0."""
    finite(name, value)
    if value < 0:
        fail(name, ">= 0", value)


def in_range(name: str, value: float, low: float, high: float, *, closed: bool = True) -> None:
    """Require low <= value <= high (or low < value < high when `closed` is False)."""
    finite(name, value)
    ok = low <= value <= high if closed else low < value < high
    if not ok:
        brackets = ("[", "]") if closed else ("(", ")")
        fail(name, f"in {brackets[0]}{low}, {high}{brackets[1]}", value)


def positive_int(name: str, value: int, *, minimum: int = 1) -> None:
    """Require an integer >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        fail(name, f"an integer >= {minimum}", value)


def one_of(name: str, value: Any, allowed: tuple) -> None:
    """Require `value` to be one of `allowed`."""
    if value not in allowed:
        fail(name, "one of " + ", ".join(repr(a) for a in allowed), value)
