"""The axes of a parameter sweep: configuration keys and their values, and the grid they span.

An axis is a dotted configuration key (``observer.sigma``, ``ilc.k_p``) and a list of values.
On the command line (``--set KEY=SPEC``) a SPEC is

- ``start:stop:num`` — `num` values from `start` to `stop`, both included (``numpy.linspace``);
- ``start:stop:num:log`` — the same, evenly spaced in the logarithm (``numpy.geomspace``;
  start and stop of one sign, not 0);
- ``a,b,c`` — a list; each value is read as a TOML value (``0.2``, ``3``, ``true``), and
  anything that is not one (``causal``) as a string;
- ``a`` — one value (the key held at a value other than the configuration's).

A TOML file of axes holds one table ``[axes]``, each key a list or a range table::

    [axes]
    "observer.sigma" = {start = 200.0, stop = 2000.0, num = 10}   # log = true for geomspace
    "ilc.k_p" = [0.05, 0.2, 0.5]

The grid is the Cartesian product in the order the axes are given (the last key varies
fastest). Every key and value is checked against the configuration's own types and validation
before anything runs (`validate_grid`), so a bad key or value is an `MlrtInputError` naming it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np

from mlrt_design._validate import fail
from mlrt_design.config import Config
from mlrt_design.errors import ConfigError

__all__ = ["MAX_POINTS", "field_type", "grid", "load_axes", "parse_set", "point_config", "validate_grid"]

#: the largest grid accepted: a typo such as ``:1000`` for ``:10`` in two axes would otherwise
#: start a study of a million points
MAX_POINTS = 100_000

_RANGE_KEYS = {"start", "stop", "num", "log"}


def field_type(key: str) -> Any:
    """The type hint of the configuration field `key` (dotted, e.g. ``"observer.sigma"``).

    Raises `ConfigError` naming the key, with the allowed keys at the level where it fails.
    """
    if not isinstance(key, str) or not key:
        fail("--set key", "a dotted configuration key such as observer.sigma", key)
    cls: Any = Config
    parts = key.split(".")
    for depth, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(cls) if f.init]
        where = ".".join(parts[:depth])
        if part not in names:
            raise ConfigError(
                f"`{key}` must be a configuration key; unknown key `{part}`"
                + (f" in [{where}]" if where else "")
                + "; allowed: "
                + ", ".join(names)
            )
        hint = get_type_hints(cls)[part]
        if depth == len(parts) - 1:
            if dataclasses.is_dataclass(hint):
                fail(key, "a key inside the section (a section cannot be swept whole)", key)
            return hint
        if not dataclasses.is_dataclass(hint):
            fail(key, f"a configuration key; `{'.'.join(parts[: depth + 1])}` has no keys under it", key)
        cls = hint
    raise AssertionError("unreachable")  # pragma: no cover


def _token(text: str) -> Any:
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _number(key: str, text: str, what: str) -> float:
    value = _token(text)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        fail(f"{key} {what}", "a finite number", text)
    return float(value)


def _as_field_values(key: str, values: Sequence[Any]) -> list[Any]:
    """Range values as the field's type: whole numbers for an integer field."""
    if field_type(key) is int:
        out = []
        for v in values:
            if not float(v).is_integer():
                fail(key, "whole numbers (an integer key): choose start, stop and num so", list(values))
            out.append(int(v))
        return out
    return [float(v) for v in values]


def _range(key: str, start: float, stop: float, num: Any, log: bool) -> list[Any]:
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        fail(f"{key} num", "an integer >= 1", num)
    if num > MAX_POINTS:
        fail(f"{key} num", f"at most {MAX_POINTS}", num)
    if log:
        if start == 0 or stop == 0 or (start < 0) != (stop < 0):
            fail(f"{key} start:stop", "of one sign and not 0 for a log range", (start, stop))
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    # the ends exactly as written (geomspace's exp/log round trip can miss them by an ulp)
    values[0], values[-1] = start, stop
    return _as_field_values(key, values.tolist())


def parse_set(spec: str) -> tuple[str, list[Any]]:
    """One ``--set KEY=SPEC`` (see the module docstring) → (key, values).

    Parameters
    ----------
    spec : str
        ``observer.sigma=200:2000:10``, ``observer.sigma=100:3000:8:log``, ``ilc.k_p=0.05,0.2``.

    Returns
    -------
    key : str
        The dotted configuration key (checked to exist).
    values : list
        The axis's values (not yet validated against the configuration's bounds).
    """
    if not isinstance(spec, str) or "=" not in spec:
        fail("--set", "KEY=start:stop:num, KEY=start:stop:num:log or KEY=a,b,c", spec)
    key, _, text = spec.partition("=")
    key, text = key.strip(), text.strip()
    field_type(key)
    if not text:
        fail(f"--set {key}", "given values (start:stop:num or a,b,c)", spec)
    if ":" in text and "," not in text:
        parts = text.split(":")
        log = len(parts) == 4 and parts[3].strip() == "log"
        if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
            fail(f"--set {key}", "start:stop:num or start:stop:num:log", text)
        start = _number(key, parts[0], "start")
        stop = _number(key, parts[1], "stop")
        num = _token(parts[2])
        return key, _range(key, start, stop, num, log)
    return key, [_token(t) for t in text.split(",")]


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        if isinstance(value, Mapping) and not (set(value) & _RANGE_KEYS):
            out.update(_flatten(value, key))
        else:
            out[key] = value
    return out


def _axis_values(key: str, value: Any) -> list[Any]:
    field_type(key)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - _RANGE_KEYS)
        missing = sorted({"start", "stop", "num"} - set(value))
        if unknown or missing:
            fail(key, "a list or a table {start, stop, num, log}", dict(value))
        start, stop = value["start"], value["stop"]
        for name, v in (("start", start), ("stop", stop)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                fail(f"{key}.{name}", "a finite number", v)
        log = value.get("log", False)
        if not isinstance(log, bool):
            fail(f"{key}.log", "true or false", log)
        return _range(key, float(start), float(stop), value["num"], log)
    if isinstance(value, list):
        if not value:
            fail(key, "a non-empty list of values", value)
        return list(value)
    return [value]


def load_axes(path: str | Path) -> dict[str, list[Any]]:
    """The ``[axes]`` table of a TOML file (see the module docstring) → {key: values}."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(
            f"`--axes` must be a readable TOML file; got {str(path)!r} ({exc.strerror})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"`--axes` must be valid TOML; {path}: {exc}") from None
    if set(data) != {"axes"} or not isinstance(data["axes"], Mapping) or not data["axes"]:
        fail("--axes", "a TOML file with one non-empty table [axes]", f"tables {sorted(data)} in {path}")
    return {key: _axis_values(key, value) for key, value in _flatten(data["axes"]).items()}


def grid(axes: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """The Cartesian product of the axes, as one {key: value} dict per point (last key fastest)."""
    if not isinstance(axes, Mapping) or not axes:
        fail("axes", "at least one key with values (--set KEY=SPEC or --axes FILE)", axes)
    # a NumPy array of values (np.linspace(...)) is a list of its elements
    axes = {k: v.tolist() if isinstance(v, np.ndarray) and v.ndim == 1 else v for k, v in axes.items()}
    for key, values in axes.items():
        field_type(key)
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not len(values):
            fail(key, "a non-empty list of values", values)
        if len(set(map(repr, values))) != len(values):
            fail(key, "a list without repeated values", list(values))
    size = math.prod(len(v) for v in axes.values())
    if size > MAX_POINTS:
        fail("the sweep grid", f"at most {MAX_POINTS} points", size, "fewer values per key")
    keys = list(axes)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*axes.values())]


def point_config(base: Config, point: Mapping[str, Any]) -> Config:
    """`base` with the point's keys set, validated as a configuration file would be."""
    data = base.to_dict()
    for key, value in point.items():
        node = data
        *sections, name = key.split(".")
        for section in sections:
            node = node[section]
        node[name] = list(value) if isinstance(value, tuple) else value
    return Config.from_dict(data)


def _plain(value: Any) -> Any:
    # NumPy scalars (from a caller's own np.linspace) as the JSON scalars study.json stores
    return value.item() if isinstance(value, (np.floating, np.integer, np.bool_)) else value


def validate_grid(base: Config, axes: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every point of the grid, each checked to give a valid configuration (none is kept).

    Parameters
    ----------
    base : Config
        The configuration the points change.
    axes : mapping of str to sequence
        Dotted configuration key → its values.

    Returns
    -------
    points : list of dict
        One {key: value} per point, JSON scalars, in grid order (`grid`).

    Raises
    ------
    ConfigError
        A key that is not a configuration key, or a value the configuration rejects; the
        message is the configuration's own, with the point that carries the value.
    """
    points = [{k: _plain(v) for k, v in p.items()} for p in grid(axes)]
    for i, point in enumerate(points):
        try:
            point_config(base, point)
        except ConfigError as exc:
            where = ", ".join(f"{k}={v!r}" for k, v in point.items())
            raise ConfigError(f"{exc} (sweep point {i}: {where})") from None
    return points
