"""Γ(pose) (Eq. 1–4) as CasADi-generated C, compiled once and cached on disk; the buffered call.

`mlrt_design._codegen.compiled` generates the C source, compiles it with the system compiler
into the cache folder (keyed by the source's hash) and loads it with `casadi.external`. Where
no compiler works the same Function runs in CasADi's virtual machine — same numbers, slower —
and this module says so with a `RuntimeWarning` (once per configuration: results are cached).

Calling a casadi.Function from Python converts every argument and result (tens of µs, more
than the C code of the allocation itself); `BufferedFunction` calls it through CasADi's
zero-copy buffer interface (`Function.buffer`) on preallocated arrays instead (< 1 µs).
"""

from __future__ import annotations

import functools
import warnings

import casadi as ca
import numpy as np

from mlrt_design import _codegen
from mlrt_design.config import Config
from mlrt_design.magnetics.wrench import wrench_matrix_function

__all__ = [
    "BufferedFunction",
    "compile_function",
    "compile_config_function",
    "compiled_wrench_matrix_function",
    "wrench_matrix_kernel",
]


def _warn_vm(name: str) -> None:
    warnings.warn(
        f"casadi.Function {name!r} runs in CasADi's virtual machine: no working C compiler "
        f"(set $CC) or cache folder ({_codegen.cache_dir()}); same results, several times slower",
        RuntimeWarning,
        stacklevel=3,
    )


def compile_function(fn: ca.Function, extra_flags: tuple[str, ...] = ()) -> tuple[ca.Function, str]:
    """(`fn` compiled to C, "c"), or (`fn`, "vm") with a `RuntimeWarning` when compiling fails.

    `extra_flags`: compiler flags after the defaults (e.g. `surrogate.SURROGATE_C_FLAGS`)."""
    compiled, backend = _codegen.compiled(fn, extra_flags)
    if backend != "c":
        _warn_vm(fn.name())
    return compiled, backend


def compile_config_function(name: str, config: Config, build) -> tuple[ca.Function, str]:
    """`build()` (a Function named `name` of `config`) as C; a cached object is loaded without
    building the graph (`_codegen.compiled_by_key`, keyed by the configuration's digest)."""
    compiled, backend = _codegen.compiled_by_key(name, config.digest(), build)
    if backend != "c":
        _warn_vm(name)
    return compiled, backend


@functools.lru_cache(maxsize=8)
def _compiled_gamma(config: Config) -> tuple[ca.Function, str]:
    return compile_config_function("wrench_matrix", config, lambda: wrench_matrix_function(config))


def compiled_wrench_matrix_function(config: Config) -> ca.Function:
    """Γ(pose) of `config` ("pose" 6×1 → "gamma" 6×8 [N/A, N·m/A]) as compiled C (VM fallback)."""
    return _compiled_gamma(config)[0]


class BufferedFunction:
    """A casadi.Function with dense inputs and outputs, called on preallocated numpy buffers.

    `kernel(*args)` copies each argument into its buffer, runs the Function (C or VM) through
    `Function.buffer()` and returns copies of the results as arrays of the outputs' shapes
    (column vectors as 1-D). Not thread-safe: one buffer set per instance.
    """

    def __init__(self, fn: ca.Function, backend: str = "vm"):
        self.function = fn
        self.backend = backend
        for k in range(fn.n_in()):
            if not fn.sparsity_in(k).is_dense():
                raise ValueError(
                    f"input {fn.name_in(k)!r} of {fn.name()!r} is sparse; BufferedFunction needs dense"
                )
        self._in = [np.zeros(fn.numel_in(k)) for k in range(fn.n_in())]
        self._out = [np.zeros(fn.numel_out(k)) for k in range(fn.n_out())]
        self._shapes = [fn.size_out(k) for k in range(fn.n_out())]
        self._buffer, self._eval = fn.buffer()
        for k, arr in enumerate(self._in):
            self._buffer.set_arg(k, memoryview(arr))
        for k, arr in enumerate(self._out):
            self._buffer.set_res(k, memoryview(arr))

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        """Results for `args` (each reshaped in column-major order into the input's size)."""
        if len(args) != len(self._in):
            raise TypeError(f"{self.function.name()} takes {len(self._in)} arguments, got {len(args)}")
        for buf, arg in zip(self._in, args, strict=True):
            buf[:] = np.ravel(arg, order="F")
        self._eval()
        return tuple(
            out.copy() if cols == 1 else out.reshape((rows, cols), order="F").copy()
            for out, (rows, cols) in zip(self._out, self._shapes, strict=True)
        )


@functools.lru_cache(maxsize=8)
def wrench_matrix_kernel(config: Config) -> BufferedFunction:
    """Γ(pose) of `config` as compiled C behind buffers: kernel(pose (6,)) → (Γ (6, 8),)."""
    return BufferedFunction(*_compiled_gamma(config))
