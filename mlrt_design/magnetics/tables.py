"""Γ of the quadrature model (Eq. 1–4) at fixed pose sets, computed once: shipped, disk, compiled.

The design check evaluates Γ at the same ~800 working-range poses on every run (`conditioning`),
the report at the same turn sweep and force-constant poses; at ~0.5 ms per pose in compiled C (and a C compile on a
fresh machine) that is most of the magnetic part of `mlrt-design check`. The values depend only
on the geometry, the quadrature model and the poses, so `quadrature_gamma` looks them up:

1. package data (`shipped`, file `gamma_samples_default.npz`): the default geometry's tables,
   one array per pose set, found by the SHA-256 of the poses; the file is valid for its key
   (format, `_VERSION`, the `shipped.gamma_geometry_digest`);
2. the disk cache (`_codegen.cache_dir()`), keyed by the geometry digest, the poses and the
   package's source digest (`_codegen.source_digest`), so a code change recomputes;
3. else the compiled quadrature (`compiled.compiled_wrench_matrix_function`), one mapped call,
   then stored in the disk cache.

`tests/test_magnetics_shipped.py` checks the shipped tables against the compiled model.
"""

from __future__ import annotations

import hashlib

import numpy as np

from mlrt_design import _codegen
from mlrt_design._atomic import write_atomically
from mlrt_design.config import N_PHASES, Config
from mlrt_design.magnetics import shipped
from mlrt_design.magnetics.compiled import compiled_wrench_matrix_function

__all__ = ["SHIPPED_TABLES", "pose_set_digest", "quadrature_gamma", "compute_quadrature_gamma"]

#: bump when the quadrature model's numbers change on purpose (invalidates the shipped tables)
_VERSION = 1
#: name of the shipped tables of the default geometry
SHIPPED_TABLES = "gamma_samples_default"


def pose_set_digest(poses: np.ndarray) -> str:
    """SHA-256 (24 hex digits) of a pose set (n, 6) [m, rad] as float64 bytes."""
    arr = np.ascontiguousarray(poses, dtype=np.float64)
    return hashlib.sha256(repr(arr.shape).encode() + arr.tobytes()).hexdigest()[:24]


def _shipped_key(config: Config) -> str:
    return shipped.key_digest("gamma_samples", _VERSION, shipped.gamma_geometry_digest(config))


def compute_quadrature_gamma(config: Config, poses: np.ndarray) -> np.ndarray:
    """Γ (n, 6, 8) [N/A, N·m/A] of the compiled quadrature model at poses (n, 6), one mapped call."""
    fn = compiled_wrench_matrix_function(config)
    n = poses.shape[0]
    flat = np.array(fn.map(n)(poses.T), dtype=float)  # (6, 8·n), pose k in columns 8k..8k+7
    return flat.reshape(6, n, N_PHASES).transpose(1, 0, 2)


def quadrature_gamma(config: Config, poses: np.ndarray) -> np.ndarray:
    """Γ (n, 6, 8) of the quadrature model of `config` at `poses` (n, 6): shipped, cached or computed.

    Parameters
    ----------
    config : Config
        The configuration (only `shipped.GAMMA_SECTIONS` matter).
    poses : numpy.ndarray
        (n, 6) poses (x, y, z [m], α, β, γ [rad]).

    Returns
    -------
    numpy.ndarray
        (n, 6, 8) Γ [N/A, N·m/A], the same numbers as the compiled quadrature model.
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    set_key = pose_set_digest(poses)
    data = shipped.load(SHIPPED_TABLES, _shipped_key(config))
    if data is not None and f"gamma_{set_key}" in data:
        return data[f"gamma_{set_key}"]
    key = hashlib.sha256(
        "|".join((shipped.gamma_geometry_digest(config), set_key, _codegen.source_digest())).encode()
    ).hexdigest()[:24]
    path = _codegen.cache_dir() / f"gamma_samples_{key}.npy"
    try:
        values = np.load(path)
        if values.shape == (len(poses), 6, N_PHASES):
            return values
    except (OSError, ValueError):
        pass
    values = compute_quadrature_gamma(config, poses)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, lambda handle: np.save(handle, values))  # others never see half a file
    except OSError:
        pass  # no writable cache: recompute next time
    return values


def write_shipped_tables(config: Config, pose_sets: list[np.ndarray]):
    """Compute Γ at each pose set with the compiled model and ship them (a Path)."""
    arrays = {}
    for poses in pose_sets:
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        arrays[f"gamma_{pose_set_digest(poses)}"] = compute_quadrature_gamma(config, poses)
    return shipped.save(SHIPPED_TABLES, _shipped_key(config), **arrays)
