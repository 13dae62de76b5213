"""Γ(pose) from Python (Eq. 1–4): the public numeric call and the form that answers it.

Two forms of the same map:

- "surrogate": the pose-space Chebyshev fit of `magnetics.surrogate` (shipped with the package
  for the default geometry), evaluated in numpy, ~20–35 µs per call (a batch: ~15–30 µs per
  pose; benchmarks/bench_public_calls.py). Accuracy against the
  quadrature model: ≤ `SURROGATE_ACCURACY` of each block's (forces, torques) largest entry,
  inside the surrogate box (the working range widened ×1.5 about its centre, |γ| ≤ 0.2 rad);
- "quadrature": the Gauss-quadrature model itself (`wrench.wrench_matrix_function`) as
  compiled C (CasADi's VM without a compiler), ~0.35–0.75 ms per call.

`wrench_matrix` answers with the surrogate only where that accuracy is established: the default
geometry (the `shipped.GAMMA_SECTIONS` of the configuration equal to the defaults'), the ideal
ring (no `Imperfections`), a pose inside the box, and `exact=False`. Everything else gets the
quadrature. `gamma_form` says which form answers a call.
"""

from __future__ import annotations

import numpy as np

from mlrt_design.config import N_PHASES, Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics.compiled import wrench_matrix_kernel
from mlrt_design.magnetics.geometry import _config, default_config
from mlrt_design.magnetics.imperfections import Imperfections
from mlrt_design.magnetics.shipped import GAMMA_SECTIONS
from mlrt_design.magnetics.surrogate import WrenchSurrogate, wrench_surrogate
from mlrt_design.magnetics.wrench import wrench_matrix_function

__all__ = ["DEFAULT_CONFIG", "SURROGATE_ACCURACY", "gamma_form", "gamma_one", "wrench_matrix"]

#: Largest error of the surrogate Γ against the quadrature Γ inside its box, as a fraction of
#: each block's (forces; torques) largest entry: measured ≈ 5e-4 over seeded poses
#: (tests/test_magnetics_surrogate.py asserts it), stated with margin.
SURROGATE_ACCURACY = 1e-3

#: the default configuration, built once (building and validating a Config costs ~0.3 ms)
DEFAULT_CONFIG = _DEFAULT = default_config()
# the last configuration object seen and whether its Γ is the default's (a Config compares in
# ~20 µs: an identity test keeps repeated calls with one object cheap)
_last: list = [None, False]


def _is_default_geometry(config: Config) -> bool:
    if config is _DEFAULT:
        return True
    if config is _last[0]:
        return _last[1]
    same = all(getattr(config, s) == getattr(_DEFAULT, s) for s in GAMMA_SECTIONS)
    _last[:] = [config, same]
    return same


_model: list[WrenchSurrogate] = []


def _surrogate() -> WrenchSurrogate:
    """The default geometry's surrogate (held here: its lru_cache would hash a Config per call)."""
    if not _model:
        _model.append(wrench_surrogate(_DEFAULT))
    return _model[0]


def _poses(pose) -> tuple[np.ndarray, bool]:
    """(poses (n, 6), batched) from one pose (6,), (6, 1), (1, 6) or a batch (n, 6)."""
    try:
        arr = None if isinstance(pose, str) else np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.shape in ((6,), (6, 1), (1, 6)):
        arr, batched = arr.reshape(1, 6), False
    elif arr is not None and arr.ndim == 2 and arr.shape[1] == 6 and len(arr) > 0:
        batched = True
    else:
        shape = getattr(arr, "shape", type(pose).__name__)
        raise MlrtInputError(
            f"`pose` must be 6 numbers (x, y, z, α, β, γ) [m, rad] or an (n, 6) array; got shape {shape}"
        )
    if not np.isfinite(arr).all():
        raise MlrtInputError(f"`pose` must be finite; got {arr.tolist() if len(arr) == 1 else 'NaN or inf'}")
    return arr, batched


def _use_surrogate(params, imperfections, exact: bool) -> bool:
    """True when the surrogate may answer (module docstring); `params` a Config or None."""
    if exact or imperfections is not None:
        return False
    if params is None:
        return True
    if not isinstance(params, Config):
        _config(params)  # raises the input error
    return _is_default_geometry(params)


def gamma_form(
    pose, params: Config | None = None, imperfections: Imperfections | None = None, *, exact=False
):
    """ "surrogate" or "quadrature": the form `wrench_matrix` answers with (per pose for a batch).

    Parameters
    ----------
    pose, params, imperfections, exact
        As for `wrench_matrix`.

    Returns
    -------
    str or list of str
        One per pose when `pose` is an (n, 6) batch.
    """
    poses, batched = _poses(pose)
    if _use_surrogate(params, imperfections, exact):
        inside = _surrogate().inside(poses)
    else:
        inside = np.zeros(len(poses), dtype=bool)
    forms = ["surrogate" if k else "quadrature" for k in inside]
    return forms if batched else forms[0]


def wrench_matrix(
    pose, params: Config | None = None, imperfections: Imperfections | None = None, *, exact: bool = False
) -> np.ndarray:
    """Γ(pose) [N/A, N·m/A]: the wrench on the mover per ampere in each phase (Eq. 1–4).

    Parameters
    ----------
    pose : array_like
        (x, y, z [m], α, β, γ [rad]), shape (6,), or a batch (n, 6).
    params : Config, optional
        The configuration (default `Config()`).
    imperfections : Imperfections, optional
        Errors of the true table; always answered by the quadrature model.
    exact : bool
        True: always the quadrature model.

    Returns
    -------
    numpy.ndarray
        Γ, shape (6, 8) (rows F_x, F_y, F_z [N/A], T_x, T_y, T_z [N·m/A] about the pose origin,
        stator frame; column i: phase i), or (n, 6, 8) for a batch.

    Notes
    -----
    With the default geometry, no imperfections and `exact=False`, a pose inside the surrogate
    box (`surrogate.surrogate_box`: the working range widened ×1.5, |γ| ≤ 0.2 rad) is answered
    by the surrogate, ~20–35 µs per call (a batch: one vectorised evaluation), within
    `SURROGATE_ACCURACY` = 1e-3 of each block's largest entry of the quadrature Γ; it is smooth
    but its derivatives are those of the fit, so differentiate with `exact=True` or
    `wrench.wrench_jacobian_function`. Every other pose and case is answered by the compiled
    quadrature model (~0.35–0.75 ms). `gamma_form` says which form answers.

    References
    ----------
    F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 2, Eq. (1)–(4).
    """
    poses, batched = _poses(pose)
    if _use_surrogate(params, imperfections, exact):
        model = _surrogate()
        if not batched:
            out = model.evaluate_one(poses[0])
            if out is not None:
                return out
        inside = model.inside(poses)
        if inside.all():
            out = model.evaluate(poses)
            return out if batched else out[0]
    else:
        model, inside = None, np.zeros(len(poses), dtype=bool)
    out = np.empty((len(poses), 6, N_PHASES))
    if inside.any():
        out[inside] = model.evaluate(poses[inside])
    out[~inside] = _quadrature(poses[~inside], _config(params), imperfections)
    return out if batched else out[0]


def gamma_one(pose: np.ndarray, params: Config | None, exact: bool) -> np.ndarray:
    """`wrench_matrix` for one validated pose (6,) of the ideal ring (for `allocate`)."""
    if _use_surrogate(params, None, exact):
        out = _surrogate().evaluate_one(pose)
        if out is not None:
            return out
    return wrench_matrix_kernel(_config(params))(pose)[0]


def _quadrature(poses: np.ndarray, config: Config, imperfections) -> np.ndarray:
    """Γ (n, 6, 8) of the quadrature model at poses (n, 6): compiled C for the ideal ring."""
    if imperfections is None:
        kernel = wrench_matrix_kernel(config)
        return np.stack([kernel(p)[0] for p in poses])
    if not isinstance(imperfections, Imperfections):
        raise MlrtInputError(
            f"`imperfections` must be an Imperfections or None; got {type(imperfections).__name__}"
        )
    fn = wrench_matrix_function(config, imperfections)
    flat = np.array(fn.map(len(poses))(poses.T), dtype=float)  # (6, 8·n), pose k in columns 8k..
    return flat.reshape(6, len(poses), N_PHASES).transpose(1, 0, 2)
