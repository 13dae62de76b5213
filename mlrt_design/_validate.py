"""One validation helper, one message shape: "`<name>` must be <what>; got <value>"."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

from mlrt_design.errors import ConfigError

#: longest shown value in a message [characters]: an oversized array or string is cut, so the
#: message stays one readable line
MAX_SHOWN = 80


def shown(value: Any) -> str:
    """repr(value), cut to `MAX_SHOWN` characters with its length when longer."""
    try:
        text = repr(value)
    except ValueError:  # an integer of more than 4300 digits (CPython's int-to-str limit)
        return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
    if len(text) > MAX_SHOWN:
        size = f", {len(value)} items" if isinstance(value, (list, tuple, dict)) else ""
        return f"{text[: MAX_SHOWN - 1]}… ({len(text)} characters{size})"
    return text


def fail(name: str, what: str, value: Any, hint: str = "") -> None:
    """Raise `ConfigError` with the project's message shape."""
    message = f"`{name}` must be {what}; got {shown(value)}"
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
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    closed: bool = True,
    low_open: bool = False,
    angle: bool = False,
    unit: str = "",
    hint: str = "",
) -> None:
    """Require low <= value <= high (low < value < high when `closed` is False; low < value <= high
    when `low_open`). `hint` says why the bounds are what they are.

    angle: the value is an angle [rad]; the message shows the bounds and the value in π and degrees.
    unit: the unit of the bounds, shown after them ("kg").
    """
    finite(name, value)
    if closed:
        ok = (low < value if low_open else low <= value) and value <= high
        brackets = ("(" if low_open else "[", "]")
    else:
        ok = low < value < high
        brackets = ("(", ")")
    if not ok:
        if angle:
            what = f"in {brackets[0]}{angle_text(low)}, {angle_text(high)}{brackets[1]} [rad]"
            fail(name, what, value, f"{math.degrees(value):.4g}°" + (f"; {hint}" if hint else ""))
        unit_text = f" {unit}" if unit else ""
        fail(name, f"in {brackets[0]}{low:g}, {high:g}{brackets[1]}{unit_text}", value, hint)


def positive_int(
    name: str, value: int, *, minimum: int = 1, maximum: int | None = None, hint: str = ""
) -> None:
    """Require an integer >= `minimum` (and <= `maximum` when given); `hint` says why."""
    what = f"an integer >= {minimum}" if maximum is None else f"an integer from {minimum} to {maximum}"
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        fail(name, what, value, hint)
    if maximum is not None and value > maximum:
        fail(name, what, value, hint)


def one_of(name: str, value: Any, allowed: tuple) -> None:
    """Require `value` to be one of `allowed`."""
    if value not in allowed:
        fail(name, "one of " + ", ".join(repr(a) for a in allowed), value)
