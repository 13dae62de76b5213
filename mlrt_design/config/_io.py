"""Generic conversion between nested frozen dataclasses and TOML-shaped dicts.

The section dataclasses declare their fields with type hints (float, int, bool, str,
`Literal[...]`, tuples of those, nested dataclasses); this module converts a parsed
TOML table into them, naming the dotted key of anything it rejects, and back.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
import types
import typing
from typing import Any, Literal, get_args, get_origin, get_type_hints

from mlrt_design._validate import fail, shown
from mlrt_design.errors import ConfigError

#: the largest integer that converts to a finite float
_FLOAT_MAX_INT = int(sys.float_info.max)


@functools.cache
def _fields(cls: type) -> tuple[dict[str, Any], tuple[str, ...]]:
    """(type hints, names of the init fields) of dataclass `cls`: resolved once per class, since
    `typing.get_type_hints` evaluates every annotation string anew (most of a `Config.replace`)."""
    return get_type_hints(cls), tuple(f.name for f in dataclasses.fields(cls) if f.init)


def from_dict(cls: type, data: Any, prefix: str = "") -> Any:
    """Build dataclass `cls` from a TOML table `data`; missing keys keep defaults."""
    where = prefix or "configuration"
    if not isinstance(data, dict):
        fail(where, "a table", data)
    hints, names = _fields(cls)
    unknown = sorted(set(data) - set(names))
    if unknown:
        # a quoted TOML key may hold anything (newlines, 10 kB): show such a key as a cut repr
        name = unknown[0] if unknown[0].isidentifier() and len(unknown[0]) <= 40 else shown(unknown[0])
        key = f"{prefix}.{name}" if prefix else name
        raise ConfigError(
            f"unknown key `{key}`; allowed keys{' in [' + prefix + ']' if prefix else ''}: "
            + ", ".join(names)
        )
    kwargs = {}
    for name in names:
        if name in data:
            key = f"{prefix}.{name}" if prefix else name
            kwargs[name] = _convert(hints[name], data[name], key)
    return cls(**kwargs)


def _convert(hint: Any, value: Any, key: str) -> Any:
    origin = get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, key)
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed:
            fail(key, "one of " + ", ".join(repr(a) for a in allowed), value)
        return value
    if origin in (typing.Union, types.UnionType):
        options = [a for a in get_args(hint) if a is not type(None)]
        errors = []
        for option in options:
            try:
                return _convert(option, value, key)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is tuple:
        args = get_args(hint)
        if not isinstance(value, (list, tuple)):
            fail(key, "an array", value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            fail(key, f"an array of {len(args)} values", value)
        return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if hint is bool:
        if not isinstance(value, bool):
            fail(key, "true or false", value)
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(key, "an integer", value)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(key, "a number", value)
        # an integer beyond float range (TOML integers are unbounded in tomllib) is not finite either
        if isinstance(value, int) and abs(value) > _FLOAT_MAX_INT:
            fail(key, "a finite number", value)
        if not math.isfinite(value):
            fail(key, "a finite number", value)
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            fail(key, "a string", value)
        return value
    raise TypeError(f"unsupported configuration type {hint!r} for `{key}`")


def to_dict(obj: Any) -> dict:
    """Dataclass → nested dict of TOML-representable values (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out
