"""Results of long computations kept on disk, content-addressed on everything they depend on.

The stability report recomputes, from the same inputs, results that take most of its time: the
calibration against the measured data, the coupling analysis over the working range and the
tuned design. `cached(name, compute, *inputs)` returns ``compute()`` and keeps it (pickled) in
``cache_dir()/results/``, keyed by a SHA-256 digest of

- `name` (what is computed, with the arguments that are not in `inputs`),
- every input: a `Config` by its digest (`Config.digest`, the canonical TOML), anything else by its
  pickle (a `measured.MeasuredIndices` data set: its cells and source),
- this package's code (`_codegen.source_digest`: every .py file) and its shipped data files
  (the fitted field models and measured data in ``mlrt_design/data``), and the experiments
  registered (`config.experiments`, which a program may extend),
- the versions of Python and of the numerical libraries results come from.

A changed configuration, data set, code or library is a new key: a stale result is never
returned. The cache folder is the one of the compiled functions and field models
($MLRT_DESIGN_CACHE, else $XDG_CACHE_HOME/mlrt-design, else ~/.cache/mlrt-design); entries
are written atomically (`_atomic.write_bytes_atomically`), so concurrent runs never read half a file. A
result loaded from the cache is the pickled object itself: bit-identical to the computed one.
`MLRT_DESIGN_RESULT_CACHE=off` turns the cache off (everything is computed, nothing stored).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from mlrt_design import _codegen
from mlrt_design._atomic import write_bytes_atomically

__all__ = ["ENV", "cached", "enabled", "is_cached", "key", "result_dir"]

T = TypeVar("T")
#: environment variable: "off" (or "0", "no", "false") disables the result cache
ENV = "MLRT_DESIGN_RESULT_CACHE"
#: libraries whose version is part of every key (the numbers come from them)
_LIBRARIES = ("numpy", "scipy", "casadi", "control", "cvxpy", "magpylib")


def enabled() -> bool:
    """Whether the result cache is on (`ENV` not set to off)."""
    return os.environ.get(ENV, "").strip().lower() not in ("off", "0", "no", "false")


def result_dir() -> Path:
    """Folder of the cached results."""
    return _codegen.cache_dir() / "results"


@functools.lru_cache(maxsize=1)
def _environment_digest() -> str:
    """Digest of the code, the shipped data files and the library versions."""
    import importlib.metadata

    h = hashlib.sha256(_codegen.source_digest().encode())
    data = Path(__file__).resolve().parent / "data"
    for path in sorted(p for p in data.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(str(path.relative_to(data)).encode())
        h.update(path.read_bytes())
    h.update(sys.version.encode())
    for name in _LIBRARIES:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "absent"
        h.update(f"{name}={version}".encode())
    return h.hexdigest()


def _input_digest(value) -> bytes:
    from mlrt_design.config import Config

    if isinstance(value, Config):
        return b"config:" + value.digest().encode()
    return b"pickle:" + hashlib.sha256(pickle.dumps(value, protocol=5)).hexdigest().encode()


def key(name: str, *inputs) -> str:
    """The cache key of `name` computed from `inputs` with this code and these libraries."""
    h = hashlib.sha256(name.encode())
    for value in inputs:
        h.update(b"\0" + _input_digest(value))
    h.update(_environment_digest().encode())
    h.update(_experiments_digest())
    return h.hexdigest()[:32]


def _experiments_digest() -> bytes:
    """The registered experiments (`config.experiments`): a program may register its own after
    import, and the trial lengths, tables and runs of a result follow them."""
    from mlrt_design.config.experiments import experiments

    return hashlib.sha256(repr(experiments()).encode()).hexdigest().encode()


def _path(name: str, *inputs) -> Path:
    return result_dir() / f"{name}_{key(name, *inputs)}.pickle"


def is_cached(name: str, *inputs) -> bool:
    """Whether `cached(name, ..., *inputs)` would load its result (the cache is on and has it)."""
    return enabled() and _path(name, *inputs).is_file()


def cached(name: str, compute: Callable[[], T], *inputs) -> T:
    """``compute()``, from the cache when the same `name` and `inputs` were computed before.

    Parameters
    ----------
    name : str
        What `compute` computes, including any argument of it not in `inputs`
        (e.g. ``"coupling_analysis"``); a file name stem (letters, digits, ``_``, ``-``).
    compute : callable
        No arguments; its result must pickle.
    *inputs
        Everything the result depends on besides the code (`Config`, data sets, numbers).

    Returns
    -------
    object
        The result; computed and stored when not cached (or the cache is off or unwritable).
    """
    if not enabled():
        return compute()
    path = _path(name, *inputs)
    try:
        with path.open("rb") as f:
            return pickle.load(f)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
        pass  # absent, or unreadable: computed again and replaced
    result = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomically(path, pickle.dumps(result, protocol=5))
    except OSError:
        pass  # a read-only cache: the result is still returned
    return result
