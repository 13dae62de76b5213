"""One design condition of the gate (`mlrt-design check`): `Check`, and `below` for "value < limit".

Defined apart from `design.checks` so that the learning laws (`design.laws`) state their own
conditions without importing the gate that collects them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["Check", "below"]


@dataclass(frozen=True)
class Check:
    """One design condition: `passed` when `value` meets `limit` in the sense `sense`.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``"z.pid.phase_margin"`` (an axis's loop) or ``"wrench_map.rank"``.
    passed : bool
        `value` meets `limit` in the sense `sense`.
    value : Any
        The checked figure, in the unit the description names.
    limit : Any
        The bound the description names, or a [low, high] range.
    description : str
        What is checked, with its unit.
    sense : {"<", "<=", ">", ">=", "in"}
        How `value` must relate to `limit` ("<" for norms and |z|, ">=" for margins and rank,
        "in" for a closed range), set where the check is made so that no reader has to guess
        it from the name.
    """

    name: str
    passed: bool
    value: Any
    limit: Any
    description: str
    sense: Literal["<", "<=", ">", ">=", "in"]

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "passed": bool(self.passed),
            "value": self.value,
            "limit": self.limit,
            "description": self.description,
            "sense": self.sense,
        }


def below(name: str, value: float, limit: float, description: str) -> Check:
    return Check(name, bool(value < limit), float(value), float(limit), description, "<")
