"""Compile a casadi.Function to C with the system compiler, cached on disk; CasADi's VM otherwise.

The per-sample loop of a trial is a `casadi.Function` (an SX step mapped with `mapaccum`).
CasADi's virtual machine runs it at a few ns per instruction; the generated C code runs it
4–5× faster. The C source is hashed (SHA-256 of source and compiler command) and the
shared object kept in the cache folder ($MLRT_DESIGN_CACHE, else $XDG_CACHE_HOME/mlrt-design,
else ~/.cache/mlrt-design), so a configuration is compiled once. Without a working compiler
(or a writable cache) the VM runs the same Function: same numbers, slower.

`compiled_by_key` skips even building the Function when its shared object is cached: the
key is the caller's description of what the Function computes (e.g. the configuration's
digest) plus a digest of this package's source, so a code change never loads a stale object.
Building a large SX graph (the quadrature Γ) costs seconds; loading the object, milliseconds.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from mlrt_design._atomic import write_atomically, write_path_atomically

__all__ = [
    "compiled",
    "compiled_by_key",
    "cache_dir",
    "cached_array",
    "compiler",
    "one_builder",
    "source_digest",
]

#: -Og: the generated C of a large expression graph (the quadrature Γ: 4 MB of straight-line code)
#: compiles in a fifth of the time it takes at -O1 (2.9 vs 13.0 s; register allocation dominates
#: there) and runs as fast or faster (379 vs 447 ms for Γ at 200 poses; a coupled trial 9.2 ms at
#: both), with bit-identical results: neither level reorders floating-point operations
#: (benchmarks/bench_codegen_flags.py)
_FLAGS = ("-Og", "-fPIC", "-shared")


def cache_dir() -> Path:
    """Folder of the compiled functions."""
    if os.environ.get("MLRT_DESIGN_CACHE"):
        return Path(os.environ["MLRT_DESIGN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mlrt-design"


@functools.lru_cache(maxsize=1)
def compiler() -> str | None:
    """The C compiler command ($CC, else cc or gcc on the PATH), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 of every .py file of the mlrt_design package (paths and contents) and casadi's version."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(ca.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _compile_source(cc: str, source: Path, target: Path, extra_flags: tuple[str, ...] = ()) -> None:
    """Compile `source` into the shared object `target`, atomically (temp file + rename)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    # compiled next to the target, then renamed: other processes never see half a file
    write_path_atomically(
        target,
        lambda partial: subprocess.run(
            [cc, *_FLAGS, *extra_flags, str(source), "-o", str(partial), "-lm"],
            check=True,
            capture_output=True,
            timeout=300,
        ),
    )


@contextlib.contextmanager
def one_builder(target: Path):
    """Held while `target` is built: another process that needs the same object (a second test
    worker, a study's pool) waits for it and loads it instead of compiling it again. An advisory
    lock on ``target.lock`` (POSIX); where there is none, both may compile, and the atomic rename
    keeps either's object whole."""
    try:
        import fcntl
    except ImportError:  # not POSIX
        yield
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{target}.lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_array(path: Path, build) -> np.ndarray:
    """The array in the .npy file `path` (in `cache_dir()`), else `build()`, stored there whole
    (`_atomic.write_atomically`). A process that needs it while another builds it waits for that
    one (`one_builder`) and reads the file; without a writable folder `build()` is returned
    without being stored."""
    try:
        return np.load(path)
    except (OSError, ValueError):
        pass
    value = None
    try:
        with one_builder(path):
            try:
                return np.load(path)  # built meanwhile by another process
            except (OSError, ValueError):
                pass
            value = build()
            write_atomically(path, lambda handle: np.save(handle, value))
    except OSError:  # no writable cache folder
        if value is None:
            value = build()
    return value


def compiled_by_key(name: str, key: str, build, extra_flags: tuple[str, ...] = ()) -> tuple[ca.Function, str]:
    """The Function `build()` (named `name`) as compiled C, loaded from the cache without building it
    when an object for (`name`, `key`, this package's source) exists; else built and compiled.

    Returns (Function, "c"), or (`build()`, "vm") when no compiler or cache folder works.
    `key` must identify what `build` computes (e.g. `Config.digest()`); `extra_flags` follow
    the default compiler flags (e.g. "-O3" for a Function whose C is one tight loop).
    """
    cc = compiler()
    if cc is None:
        return build(), "vm"
    digest = hashlib.sha256(
        "|".join((name, key, source_digest(), cc, *_FLAGS, *extra_flags)).encode()
    ).hexdigest()[:24]
    target = cache_dir() / f"{name}_k{digest}.so"
    try:
        if not target.exists():
            with one_builder(target):
                if not target.exists():  # not built meanwhile by another process
                    fn = build()
                    if fn.name() != name:
                        raise ValueError(f"build() made casadi.Function {fn.name()!r}, expected {name!r}")
                    with tempfile.TemporaryDirectory() as tmp:
                        source_name = f"{fn.name()}.c"
                        gen = ca.CodeGenerator(source_name, {"with_header": False})
                        gen.add(fn)
                        gen.generate(tmp + os.sep)
                        _compile_source(cc, Path(tmp, source_name), target, extra_flags)
        return ca.external(name, str(target)), "c"
    except (OSError, subprocess.SubprocessError, RuntimeError):
        return build(), "vm"


def compiled(fn: ca.Function, extra_flags: tuple[str, ...] = ()) -> tuple[ca.Function, str]:
    """(`fn` as compiled C, "c") when a compiler works, else (`fn`, "vm").

    `extra_flags` follow the default flags (-Og: the generated code of large expression graphs
    compiles slowly at higher levels and gains little; a later -O flag overrides it).
    """
    cc = compiler()
    if cc is None:
        return fn, "vm"
    try:
        with tempfile.TemporaryDirectory() as tmp:
            source_name = f"{fn.name()}.c"
            gen = ca.CodeGenerator(source_name, {"with_header": False})
            gen.add(fn)
            gen.generate(tmp + os.sep)
            source = Path(tmp, source_name).read_bytes()
            key = hashlib.sha256(source + " ".join((cc, *_FLAGS, *extra_flags)).encode()).hexdigest()[:24]
            folder = cache_dir()
            target = folder / f"{fn.name()}_{key}.so"
            if not target.exists():
                with one_builder(target):
                    if not target.exists():  # not compiled meanwhile by another process
                        _compile_source(cc, Path(tmp, source_name), target, extra_flags)
        return ca.external(fn.name(), str(target)), "c"
    except (OSError, subprocess.SubprocessError, RuntimeError):
        return fn, "vm"
