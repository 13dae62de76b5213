"""Fitted magnetic data of the default geometry shipped as package data (`mlrt_design/data/*.npz`).

A first run on a fresh machine would otherwise spend ~25 s in Magpylib (the field kernel of
`field`), ~1 s compiling Γ and ~3 s fitting the pose-space surrogate of Γ (`surrogate`). The
results are deterministic functions of the geometry, so the default geometry's are shipped:

- `field_model_default.npz`: the fitted field terms (`field.FieldModel`) of the ideal ring and
  of the simulated true table's ring (`imperfections.simulated_table_imperfections`), ~0.1 MB;
- `wrench_surrogate_default.npz`: the surrogate's coefficients (48 × n_basis), ~0.25 MB;
- `gamma_samples_default.npz`: the quadrature Γ at the design check's working-range poses, the
  report's turn sweep and force-constant poses (`tables`), ~0.3 MB: a warm or cold `check`
  needs no Γ evaluation;
- `sim_tables_default.npz`: the simulation's force-map tables of the default configuration's
  table (`sim.tables`; written by ``python -m mlrt_design.sim.shipped_tables``, since they are
  built by the simulation layer), ~0.1 MB: a first run needs no compile of the true table's Γ.

Each file holds the key it was made for (a SHA-256 over the format version, the fit's
settings and every geometry parameter the result depends on: `gamma_geometry_digest`). A
caller loads it only when the key matches, so a changed geometry, grid or fitting procedure
refits (and uses the disk cache) instead of loading stale numbers.
`tests/test_magnetics_shipped.py` checks the shipped numbers against a fresh fit.

Regenerate (after changing the default geometry, a fit or the quadrature model)::

    python -m mlrt_design.magnetics --write-package-data
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from mlrt_design._atomic import write_atomically
from mlrt_design.config import Config

__all__ = [
    "DATA_DIR",
    "FORMAT_VERSION",
    "GAMMA_SECTIONS",
    "gamma_geometry_digest",
    "key_digest",
    "load",
    "save",
    "stored_key",
]

#: folder of the package data
DATA_DIR = Path(__file__).resolve().parent.parent / "data"
#: the configuration sections Γ(p) depends on (magnets, coils and their quadrature nodes, and
#: the working range, which sets the field model's box and the surrogate's box)
GAMMA_SECTIONS = ("magnets", "coils", "quadrature", "working_range")
#: bump when the layout of the shipped files changes
FORMAT_VERSION = 1


def gamma_geometry_digest(config: Config) -> str:
    """SHA-256 of the canonical JSON of the `GAMMA_SECTIONS` of `config` (what Γ depends on)."""
    data = config.to_dict()
    text = json.dumps({s: data[s] for s in GAMMA_SECTIONS}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def key_digest(*parts) -> str:
    """SHA-256 of the JSON of (`FORMAT_VERSION`, *parts): the key a shipped file is valid for."""
    return hashlib.sha256(json.dumps([FORMAT_VERSION, *parts], sort_keys=True).encode()).hexdigest()


def load(name: str, key: str) -> dict[str, np.ndarray] | None:
    """The arrays of `DATA_DIR/<name>.npz` when it was written for `key`, else None."""
    try:
        with np.load(DATA_DIR / f"{name}.npz", allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            return {k: data[k] for k in data.files if k != "key"}
    except (OSError, KeyError, ValueError):
        return None


def stored_key(name: str) -> str | None:
    """The key `DATA_DIR/<name>.npz` was written for, or None when there is no such file: what
    shipped data built from another shipped file puts in its own key."""
    try:
        with np.load(DATA_DIR / f"{name}.npz", allow_pickle=False) as data:
            return str(data["key"])
    except (OSError, KeyError, ValueError):
        return None


def save(name: str, key: str, **arrays: np.ndarray) -> Path:
    """Write `DATA_DIR/<name>.npz` (compressed) holding `key` and `arrays`, atomically."""
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    path = DATA_DIR / f"{name}.npz"
    return write_atomically(path, lambda handle: np.savez_compressed(handle, key=np.array(key), **arrays))
