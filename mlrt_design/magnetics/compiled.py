"""Γ(pose) and the allocation (Eq. 6) as CasADi-generated C, compiled once and cached on disk.

`mlrt_design._codegen.compiled` generates the C source, compiles it with the system compiler
into the cache folder (keyed by the source's hash) and loads it with `casadi.external`. Where
no compiler works the same Function runs in CasADi's virtual machine — same numbers, slower —
and this module says so with a `RuntimeWarning` (once per configuration: results are cached).
"""

from __future__ import annotations

import functools
import warnings

import casadi as ca

from mlrt_design import _codegen
from mlrt_design.config import Config

__all__ = ["compile_function", "compiled_wrench_matrix_function", "compiled_allocation_function"]


def compile_function(fn: ca.Function) -> tuple[ca.Function, str]:
    """(`fn` compiled to C, "c"), or (`fn`, "vm") with a `RuntimeWarning` when compiling fails."""
    compiled, backend = _codegen.compiled(fn)
    if backend != "c":
        warnings.warn(
            f"casadi.Function {fn.name()!r} runs in CasADi's virtual machine: no working C compiler "
            f"(set $CC) or cache folder ({_codegen.cache_dir()}); same results, several times slower",
            RuntimeWarning,
            stacklevel=2,
        )
    return compiled, backend


@functools.lru_cache(maxsize=8)
def _compiled_gamma(config: Config) -> tuple[ca.Function, str]:
    from mlrt_design.magnetics import wrench_matrix_function

    return compile_function(wrench_matrix_function(config))


def compiled_wrench_matrix_function(config: Config) -> ca.Function:
    """Γ(pose) of `config` ("pose" 6×1 → "gamma" 6×8 [N/A, N·m/A]) as compiled C (VM fallback)."""
    return _compiled_gamma(config)[0]


@functools.lru_cache(maxsize=8)
def _compiled_allocation(config: Config) -> tuple[ca.Function, str]:
    from mlrt_design.magnetics.allocation import allocation_function

    return compile_function(allocation_function(config))


def compiled_allocation_function(config: Config | None = None) -> tuple[ca.Function, str]:
    """(Function "allocation", backend): ("pose", "wrench") → ("currents" 8×1 [A], "gamma" 6×8).

    The unconstrained minimum-norm allocation I = Γᵀ(ΓΓᵀ)⁻¹W of `config` (default `Config()`)
    as compiled C ("c") or, without a compiler, CasADi's VM ("vm", with a warning).
    """
    return _compiled_allocation(Config() if config is None else config)
