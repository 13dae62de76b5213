"""Interpolation tables of the force map for the simulation loops, built from batched compiled Γ.

The quadrature Γ(p) of `magnetics` costs about 0.5 ms per evaluation in compiled C (24 coils ×
27 nodes of field series): five evaluations per controller sample (allocation plus four RK4
stages) would make the four circle runs alone take about a minute. The loops therefore use
interpolants of Γ with an a-posteriori error check against Γ itself, as the SISO loops do:

- `PoseTable`: Γ over the pose box a coupled run covers — a tensor Chebyshev series in the
  coordinates the scenario moves (x, y for the circle; z or γ for Track1/Track2) whose
  coefficients are affine in the other (regulated) coordinates:
  Γ(p) ≈ Σ_b T_b(s(p_M)) · (C_b0 + Σ_k C_bk · (p_k − p̄_k)),  k ∉ M,
  the affine part from central differences of step `REGULATED_HALF_WIDTH` about the nominal
  pose p̄ (the secant over the box the regulated coordinates stay in).
- the single-axis tables of `plant.axis_force_map` (1-D Chebyshev along the tracked axis).

The Γ functions come in with a `truth.SimulatedTable` (the configuration's own, or one a caller
supplies); this module computes nothing from Γ beyond the tables.

Γ is evaluated for all nodes at once (`gamma_batch`: the C code mapped over the nodes), and
tables are looked up (`cached_arrays`) before they are built:

1. package data (`magnetics.shipped`, file `sim_tables_default.npz`): the tables the registered
   experiments' runs use on the default configuration's table. They are deterministic functions
   of the magnetic part of the configuration, and building them on a fresh machine costs a C
   compile of the true table's quadrature Γ (~3 s) plus ~2 s of evaluations. The file is
   valid for its key (format, `_TABLES_VERSION`, the magnetic sections, the seed and mismatch of
   the true table, the tolerances below); `tests/test_sim_shipped_tables.py` rebuilds every
   shipped table and compares (`sim.shipped_tables`). Regenerate:
   ``python -m mlrt_design.sim.shipped_tables``;
2. the disk cache (`mlrt_design._codegen.cache_dir()`/tables, keyed by the magnetic part of the
   configuration and the source of `magnetics` and of this module), so a warm run never builds
   the field model;
3. else built from Γ, then stored in the disk cache.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from mlrt_design import _codegen
from mlrt_design._atomic import write_atomically
from mlrt_design.config import Config
from mlrt_design.dynamics import AXES
from mlrt_design.magnetics import shipped
from mlrt_design.magnetics.field import SHIPPED_FIELD
from mlrt_design.sim.truth import SimulatedTable, magnetic_config

__all__ = [
    "PoseTable",
    "pose_table",
    "gamma_batch",
    "cached_arrays",
    "axis_pose",
    "coordinate_range",
    "REGULATED_HALF_WIDTH",
    "SHIPPED_SIM_TABLES",
    "record_fresh_builds",
    "write_shipped_sim_tables",
]

#: half widths of the box of the regulated coordinates (x, y, z [m], α, β, γ [rad]) in which the
#: affine part of a `PoseTable` is the secant: tracking errors of the regulated axes are µm and
#: µrad, 20 µm / 0.2 mrad is ten times more (outside, the affine part extrapolates; its error
#: grows as the square of the excursion, ~1e-4 of Γ at 100 µm: still far below the 1 % ripple)
REGULATED_HALF_WIDTH = np.array([20e-6, 20e-6, 20e-6, 2e-4, 2e-4, 2e-4])
#: relative tail of the Chebyshev coefficients at which a table is converged (as `chebyshev_table`)
TABLE_TOLERANCE = 1e-7
#: relative tail at which the affine part ∂Γ/∂p_k (k regulated) is truncated: times the excursions of
#: the box (k·20 µm ≈ 3.5e-3 for the ring's wavenumber k = p/r ≈ 175 /m) it is ~1e-6 of Γ
AFFINE_TOLERANCE = 1e-3
#: name of the shipped tables of the default configuration's table (module docstring)
SHIPPED_SIM_TABLES = "sim_tables_default"
#: bump when a table's construction changes on purpose (this module, `plant.axis_force_map`,
#: `_kernels.chebyshev_table_batched`): it invalidates the shipped tables
_TABLES_VERSION = 1
#: separates a table's kind from its array's name in the shipped file
_KIND_SEPARATOR = "__"
#: when not None, `cached_arrays` builds every table afresh and records it here
#: (`record_fresh_builds`; process-wide: for the regeneration and its test, not for threads)
_afresh: dict[str, dict[str, np.ndarray]] | None = None


def axis_pose(config: Config, axis: str, q: float) -> np.ndarray:
    """The pose (6,) of a single-axis experiment on `axis` at coordinate q: nominal elsewhere."""
    pose = np.zeros(6)
    pose[2] = config.working_range.nominal_gap
    pose[AXES.index(axis)] = q
    return pose


def coordinate_range(config: Config, axis: str) -> tuple[float, float]:
    """Range [m or rad] of the force-map tables of `axis`: the working range plus half its width again."""
    wr = config.working_range
    if axis == "z":
        half = 0.5 * (wr.gap_max - wr.gap_min)
        return wr.gap_min - half, wr.gap_max + half
    if axis == "gamma":
        return -1.5 * wr.turn_max, 1.5 * wr.turn_max
    if axis in ("x", "y"):
        return -1.5 * wr.xy_max, 1.5 * wr.xy_max
    return -1.5 * wr.tilt_max, 1.5 * wr.tilt_max


@functools.lru_cache(maxsize=8)
def _compiled(fn: ca.Function) -> ca.Function:
    return _codegen.compiled(fn)[0]


def gamma_batch(fn: ca.Function, poses: np.ndarray) -> np.ndarray:
    """Γ at every pose: (n, 6) poses [m, rad] → (n, 6, 8), `fn` compiled to C and mapped over them."""
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    n = poses.shape[0]
    values = np.array(_compiled(fn).map(n)(poses.T))  # (6, 8·n), column blocks per pose
    return values.reshape(6, n, 8).transpose(1, 0, 2)


@functools.lru_cache(maxsize=1)
def _source_hash() -> str:
    """Hash of the sources the tables depend on (the magnetic model, the true table and this module)."""
    import mlrt_design

    root = Path(mlrt_design.__file__).parent
    h = hashlib.sha256()
    own = [Path(__file__), root / "sim" / "plant.py", root / "sim" / "truth.py"]
    for path in sorted((root / "magnetics").glob("*.py")) + own:
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _shipped_key(config: Config) -> str:
    """The key the shipped tables are valid for: what a table of the configuration's own Γ
    depends on (the magnetic sections, the true table's seed and mismatch, and the shipped field
    model Γ is built from, by its key) and how it is built."""
    sim = config.to_dict()["simulation"]
    true_table = {"seed": sim["seed"], "mismatch": sim["mismatch"]}
    settings = [TABLE_TOLERANCE, AFFINE_TOLERANCE, REGULATED_HALF_WIDTH.tolist()]
    return shipped.key_digest(
        "sim_tables",
        _TABLES_VERSION,
        shipped.gamma_geometry_digest(config),
        true_table,
        shipped.stored_key(SHIPPED_FIELD),
        settings,
    )


def _shipped_arrays(kind: str, config: Config) -> dict[str, np.ndarray] | None:
    """The arrays of table `kind` in the shipped file, when it was written for `config`'s key."""
    data = shipped.load(SHIPPED_SIM_TABLES, _shipped_key(config))
    if data is None:
        return None
    prefix = kind + _KIND_SEPARATOR
    found = {k[len(prefix) :]: v for k, v in data.items() if k.startswith(prefix)}
    return found or None


def record_fresh_builds(target: dict[str, dict[str, np.ndarray]] | None):
    """From now on build every stored table from Γ (neither the shipped file nor the disk cache
    is read or written) and record it in `target` by kind; None: back to normal. Returns the
    previous target (`sim.shipped_tables.building_afresh` wraps this)."""
    global _afresh
    previous, _afresh = _afresh, target
    return previous


def write_shipped_sim_tables(config: Config, built: dict[str, dict[str, np.ndarray]]):
    """Ship the tables `built` (by kind, as `record_fresh_builds` records them) for `config`'s
    key (a Path)."""
    arrays = {
        f"{kind}{_KIND_SEPARATOR}{name}": value
        for kind, table in built.items()
        for name, value in table.items()
    }
    return shipped.save(SHIPPED_SIM_TABLES, _shipped_key(config), **arrays)


def cached_arrays(kind: str, config: Config, build, *, use_disk: bool = True) -> dict[str, np.ndarray]:
    """`build()` (a dict of arrays) of the configuration's own Γ: the shipped table when the
    package data holds it for `config`, else stored in cache_dir()/tables under a key of `kind`,
    the magnetic part of `config` and the model's source, and read back from there when present
    (module docstring). `use_disk` False: always `build()`."""
    if not use_disk:
        return build()
    if _afresh is not None:
        _afresh[kind] = arrays = build()
        return arrays
    arrays = _shipped_arrays(kind, config)
    if arrays is not None:
        return arrays
    text = json.dumps(magnetic_config(config).to_dict(), sort_keys=True) + kind + _source_hash()
    key = hashlib.sha256(text.encode()).hexdigest()[:24]
    folder = _codegen.cache_dir() / "tables"
    path = folder / f"{kind}_{key}.npz"
    if path.exists():
        try:
            with np.load(path) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError):
            pass  # unreadable (another process writing, disk trouble): rebuild
    arrays = build()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_atomically(path, lambda handle: np.savez(handle, **arrays))
    except OSError:
        pass  # no writable cache: the table is still returned
    return arrays


def _cheb_nodes(degree: int) -> np.ndarray:
    k = np.arange(degree + 1)
    return np.cos(np.pi * (k + 0.5) / (degree + 1))


def _cheb_transform(values: np.ndarray, axis: int) -> np.ndarray:
    """Chebyshev coefficients along `axis` of values at the first-kind points (DCT-II)."""
    n = values.shape[axis]
    k = np.arange(n)
    basis = np.cos(np.outer(k, np.pi * (k + 0.5) / n)) * (2.0 / n)
    basis[0] *= 0.5
    return np.moveaxis(np.tensordot(basis, values, axes=([1], [axis])), 0, axis)


@dataclass(frozen=True)
class PoseTable:
    """Γ(p) over a pose box (see the module docstring).

    moving: indices of the Chebyshev coordinates; low, high: their ranges [m, rad]; nominal: p̄
    (6,); coefficients (n_basis, 48) of Γ (column-major vec) at the nominal regulated coordinates,
    degree `degree` per moving coordinate; affine (n_affine_basis, n_regulated, 48): ∂Γ/∂p_k as a
    series of degree `affine_degree` (truncated where its tail is `AFFINE_TOLERANCE`);
    error_estimate: the largest deviation from Γ at random poses of the box, relative to the
    largest |Γ| of each row.
    """

    moving: tuple[int, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    degree: int
    nominal: np.ndarray
    coefficients: np.ndarray
    affine: np.ndarray
    affine_degree: int
    error_estimate: float

    @property
    def regulated(self) -> tuple[int, ...]:
        return tuple(i for i in range(6) if i not in self.moving)

    def _basis(self, pose):
        """(T_b(s) up to `degree`, T_b(s) up to `affine_degree` times p_k − p̄_k) for SX or numpy pose,
        the moving coordinates clamped to the box."""
        per_axis = []
        for i, lo, hi in zip(self.moving, self.low, self.high, strict=True):
            mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
            s = ca.fmin(1.0, ca.fmax(-1.0, (pose[i] - mid) / half))
            t = [1.0, s]
            for _ in range(self.degree - 1):
                t.append(2.0 * s * t[-1] - t[-2])
            per_axis.append(t[: self.degree + 1])

        def tensor(deg):
            basis = per_axis[0][: deg + 1]
            for t in per_axis[1:]:
                basis = [a * b for a in basis for b in t[: deg + 1]]  # row-major over the moving axes
            return basis

        low_basis = tensor(self.affine_degree)
        affine = [b * (pose[k] - float(self.nominal[k])) for b in low_basis for k in self.regulated]
        return tensor(self.degree), affine

    def _gamma(self, pose, coefficients, affine):
        """Γ (6×8) at the SX `pose` with this table's structure and the (48, n_basis) `coefficients`
        and (48, n_affine_basis·n_regulated) `affine` (numbers or symbols)."""
        full, affine_basis = self._basis(pose)
        vec = ca.mtimes(coefficients, ca.vertcat(*full)) + ca.mtimes(affine, ca.vertcat(*affine_basis))
        return ca.reshape(vec, 6, 8)

    def function(self, name: str = "gamma_table") -> ca.Function:
        """SX casadi.Function "pose" (6) → "gamma" (6×8) (call it, do not inline it: ~5k operations)."""
        pose = ca.SX.sym("pose", 6)
        gamma = self._gamma(pose, ca.DM(self.coefficients.T), ca.DM(self.affine.reshape(-1, 48).T))
        return ca.Function(name, [pose], [gamma], ["pose"], ["gamma"])

    def values_function(self, name: str = "gamma_table_values") -> ca.Function:
        """`function` with the coefficients and the affine part an input: ("pose" (6), "values"
        (coefficients then affine, row by row)) → "gamma" (6×8); the table's structure (moving
        axes, ranges, degrees) stays compiled in."""
        pose = ca.SX.sym("pose", 6)
        n_full, n_affine = self.coefficients.size, self.affine.size
        values = ca.SX.sym("values", n_full + n_affine)
        coefficients = ca.reshape(values[:n_full], 48, n_full // 48)  # column b: coefficients[b, :]
        affine = ca.reshape(values[n_full:], 48, n_affine // 48)
        gamma = self._gamma(pose, coefficients, affine)
        return ca.Function(name, [pose, values], [gamma], ["pose", "values"], ["gamma"])

    def __call__(self, pose) -> np.ndarray:
        """Γ (6, 8) at a numpy pose."""
        full, affine = self._basis(np.asarray(pose, dtype=float))
        vec = np.array([float(b) for b in full]) @ self.coefficients
        vec = vec + np.array([float(b) for b in affine]) @ self.affine.reshape(-1, 48)
        return vec.reshape(8, 6).T

    def to_dict(self) -> dict:
        return {
            "moving": [AXES[i] for i in self.moving],
            "range": [list(self.low), list(self.high)],
            "degree": self.degree,
            "affine_degree": self.affine_degree,
            "error_estimate": self.error_estimate,
        }


#: random poses of a pose table's a-posteriori check
N_CHECK = 24


def grid_poses(moving, low, high, nominal, degree: int) -> np.ndarray:
    """Poses (n, 6) of the tensor Chebyshev grid of `degree` in the coordinates `moving` over
    [low, high], the others at `nominal` (row-major over the moving axes, as a series' basis)."""
    nodes = [0.5 * (h + lo) + 0.5 * (h - lo) * _cheb_nodes(degree) for lo, h in zip(low, high, strict=True)]
    grid = np.stack(np.meshgrid(*nodes, indexing="ij"), axis=-1).reshape(-1, len(moving))
    base = np.tile(nominal, (grid.shape[0], 1))
    base[:, list(moving)] = grid
    return base


def chebyshev_series(values: np.ndarray, n_moving: int, degree: int) -> np.ndarray:
    """Chebyshev coefficients over the moving axes of values on `grid_poses` (n_grid, ...) →
    (n_grid, ...), the coefficient index in the grid's (row-major) order."""
    coef = values.reshape(*(degree + 1,) * n_moving, *values.shape[1:])
    for ax in range(n_moving):
        coef = _cheb_transform(coef, ax)
    return coef.reshape(values.shape)


def error_estimate(table: PoseTable, exact_at, rng: np.random.Generator) -> float:
    """A-posteriori check of `table` against Γ (`exact_at`: poses (n, 6) → (n, 6, 8)) at `N_CHECK`
    random poses of its box (the regulated coordinates within ±`REGULATED_HALF_WIDTH`): the
    largest deviation relative to the largest |Γ| of each row."""
    check = np.tile(table.nominal, (N_CHECK, 1))
    for j, i in enumerate(table.moving):
        check[:, i] = rng.uniform(table.low[j], table.high[j], N_CHECK)
    for k in table.regulated:
        check[:, k] += rng.uniform(-1.0, 1.0, N_CHECK) * REGULATED_HALF_WIDTH[k]
    exact = exact_at(check)
    err = np.max(np.abs(np.stack([table(p) for p in check]) - exact), axis=(0, 2))
    row_scale = np.max(np.abs(exact), axis=(0, 2))
    return float(np.max(err / row_scale))


def _build_pose_table(gamma: ca.Function, moving, low, high, nominal, rng, max_degree=64) -> dict:
    regulated = [i for i in range(6) if i not in moving]
    n_aff = 1 + len(regulated)
    degree = 8
    while True:
        base = grid_poses(moving, low, high, nominal, degree)
        poses = [base]
        for k in regulated:
            for sign in (1.0, -1.0):
                p = base.copy()
                p[:, k] += sign * REGULATED_HALF_WIDTH[k]
                poses.append(p)
        values = gamma_batch(gamma, np.concatenate(poses)).transpose(0, 2, 1).reshape(-1, 48)
        values = values.reshape(1 + 2 * len(regulated), base.shape[0], 48)
        parts = [values[0]]
        for j, k in enumerate(regulated):
            parts.append((values[1 + 2 * j] - values[2 + 2 * j]) / (2.0 * REGULATED_HALF_WIDTH[k]))
        shape = (degree + 1,) * len(moving)
        coef = chebyshev_series(np.stack(parts, axis=1), len(moving), degree).reshape(*shape, n_aff, 48)
        scale = max(float(np.max(np.abs(values[0]))), 1e-300)
        tail = 0.0
        q = -(degree + 1) // 4
        for ax in range(len(moving)):
            tail = max(tail, float(np.max(np.abs(np.take(coef[..., 0, :], range(q, 0), axis=ax)))) / scale)
        if tail < TABLE_TOLERANCE or degree >= max_degree:
            break
        degree *= 2
    aff = coef[..., 1:, :]
    aff_scale = max(float(np.max(np.abs(aff))), 1e-300)
    index = np.stack(np.meshgrid(*[np.arange(degree + 1)] * len(moving), indexing="ij")).max(axis=0)
    aff_degree = degree
    for d in range(1, degree):
        if np.max(np.abs(aff[index > d])) < AFFINE_TOLERANCE * aff_scale:
            aff_degree = d
            break
    low_deg = tuple(slice(0, aff_degree + 1) for _ in moving)
    table = {
        "moving": np.array(moving),
        "low": np.array(low),
        "high": np.array(high),
        "degree": np.array(degree),
        "nominal": np.array(nominal),
        "coefficients": coef[..., 0, :].reshape(-1, 48),
        "affine": aff[low_deg].reshape(-1, n_aff - 1, 48),
        "affine_degree": np.array(aff_degree),
        "tail": np.array(tail),
    }
    table["error_estimate"] = np.array(
        error_estimate(_from_arrays(table), lambda p: gamma_batch(gamma, p), rng)
    )
    return table


def _from_arrays(a: dict) -> PoseTable:
    return PoseTable(
        moving=tuple(int(i) for i in a["moving"]),
        low=tuple(float(x) for x in a["low"]),
        high=tuple(float(x) for x in a["high"]),
        degree=int(a["degree"]),
        nominal=np.asarray(a["nominal"], dtype=float),
        coefficients=np.asarray(a["coefficients"], dtype=float),
        affine=np.asarray(a["affine"], dtype=float),
        affine_degree=int(a["affine_degree"]),
        error_estimate=float(a.get("error_estimate", np.nan)),
    )


@functools.lru_cache(maxsize=16)
def pose_table(config: Config, which: str, moving: tuple[str, ...], table: SimulatedTable) -> PoseTable:
    """`PoseTable` of `table`'s Γ_model (`which` = "model") or Γ_true ("true") with Chebyshev
    coordinates `moving` over `coordinate_range`, the others affine about the nominal pose.

    Stored on disk (`cached_arrays`) only when `table.stored_for(config)` (the configuration's own Γ).
    A table with ``force_maps`` (a sampled table, `sample_tables.SampleForceMaps`) has its own."""
    if table.force_maps is not None:
        return table.force_maps.pose_table(config, which, moving)
    idx = tuple(AXES.index(a) for a in moving)
    ranges = [coordinate_range(config, a) for a in moving]
    nominal = axis_pose(config, "z", config.working_range.nominal_gap)

    def build():
        gamma = table.gamma(which)
        rng = np.random.default_rng(np.random.SeedSequence([config.simulation.seed, 3, *idx]))
        return _build_pose_table(gamma, idx, [r[0] for r in ranges], [r[1] for r in ranges], nominal, rng)

    kind = f"pose_{which}_{'_'.join(moving)}"
    return _from_arrays(cached_arrays(kind, config, build, use_disk=table.stored_for(config)))
