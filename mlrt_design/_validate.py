"""One validation helper, one message shape: "`<name>` must be <what>; got <value>"."""

from __future__ import annotations

import math
from fractions import Fraction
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


def angle_text(angle: float) -> str:
    """An angle [rad] for a reader: "0", "π/12 = 15°", "2π/3 = 120°", or "0.3 rad = 17.19°"."""
    if angle == 0:
        return "0"
    degrees = f"{math.degrees(angle):.4g}°".replace("-", "−")
    ratio = Fraction(angle / math.pi).limit_denominator(360)
    if ratio and math.isclose(float(ratio) * math.pi, angle, rel_tol=1e-12):
        num = {1: "", -1: "−"}.get(ratio.numerator, f"{ratio.numerator}".replace("-", "−"))
        den = "" if ratio.denominator == 1 else f"/{ratio.denominator}"
        return f"{num}π{den} = {degrees}"
    return f"{angle:g} rad = {degrees}"


def in_range(
    name: str, value: float, low: float, high: float, *, closed: bool = True, angle: bool = False
) -> None:
    """Require low <= value <= high (or low < value < high when `closed` is False).

    angle: the value is an angle [rad]; the message shows the bounds and the value in π and degrees.
    """
    finite(name, value)
    ok = low <= value <= high if closed else low < value < high
    if not ok:
        brackets = ("[", "]") if closed else ("(", ")")
        if angle:
            what = f"in {brackets[0]}{angle_text(low)}, {angle_text(high)}{brackets[1]} [rad]"
            fail(name, what, value, f"{math.degrees(value):.4g}°")
        fail(name, f"in {brackets[0]}{low}, {high}{brackets[1]}", value)


def positive_int(name: str, value: int, *, minimum: int = 1) -> None:
    """Require an integer >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        fail(name, f"an integer >= {minimum}", value)


def one_of(name: str, value: Any, allowed: tuple) -> None:
    """Require `value` to be one of `allowed`."""
    if value not in allowed:
        fail(name, "one of " + ", ".join(repr(a) for a in allowed), value)
