"""A pose-space surrogate of Γ(p): the real-time form of the wrench map (Eq. 1–4 fitted in the pose).

The quadrature model (`wrench.wrench_matrix_function`, ~1 ms per evaluation in C) is fitted once
by least squares, over the surrogate box (the working range widened ×1.5 about its centre; the
turn γ over ±`SurrogateSettings.gamma_max`), by a polynomial in the scaled pose s ∈ [−1, 1]⁶:

    vec Γ(p) ≈ C · φ(s),   φ_(j,e)(s) = T_j(s_γ) · Π_k T_(e_k)(s_k),  k ∈ (x, y, z, α, β)

T_n the Chebyshev polynomials, e a multi-index of total degree |e| ≤ `pose_degree` in the five
small coordinates and j ≤ `gamma_degree` (j ≤ `high_gamma_degree` for the terms of the top pose
degree: the hyperbolic-cross trim that the measured coefficients allow). Γ oscillates in γ with
the 14 pole pairs (≈ 0.9 electrical periods over ±0.2 rad), hence the high degree in γ; the other
five coordinates move over a small fraction of a pole pitch. No periodicity in γ is assumed, so
the same form fits an imperfect ring (`Imperfections`), whose segment errors break it.

Samples: a scrambled Sobol design (fixed seed) mapped through s = −cos(πu), i.e. drawn from the
Chebyshev (arcsine) density — uniform samples leave the edges of the γ range thin and the
degree-16 fit oscillates there. Coefficients are cached on disk (`_codegen.cache_dir()`, keyed
by the digest of the configuration sections Γ depends on, the imperfections and the settings)
and in memory; the default geometry's ideal surrogate ships with the package
(`magnetics.shipped`), so it is never fitted on a user's machine.

Evaluation: the Chebyshev recursions and the basis vector φ are a small SX function; Γ is the
product of the (48 × n_basis) constant with φ in blocks of 8 basis functions (`_blocked_product`:
48 independent sums per block, each in a dot product's order), a short loop in C.
Outside the box the Function extrapolates silently (a casadi.Function cannot raise);
`wrench_matrix_surrogate` checks the box and raises `MlrtInputError`. From Python,
`WrenchSurrogate.evaluate` is the same polynomial in numpy (T_n(s) = cos(n·arccos s), φ by one
gather and product, Γ by one matrix product): ~20 µs per pose, no compiler, and (n, 6) poses
in one call.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mlrt_design import _codegen
from mlrt_design import _validate as v
from mlrt_design._atomic import write_atomically
from mlrt_design.config import N_PHASES, Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import shipped
from mlrt_design.magnetics.compiled import BufferedFunction, compile_function
from mlrt_design.magnetics.field import _as_pose
from mlrt_design.magnetics.geometry import _config
from mlrt_design.magnetics.imperfections import Imperfections
from mlrt_design.magnetics.wrench import wrench_matrix_function

__all__ = [
    "SURROGATE_C_FLAGS",
    "SurrogateSettings",
    "WrenchSurrogate",
    "surrogate_box",
    "wrench_surrogate",
    "wrench_surrogate_function",
    "wrench_matrix_surrogate",
    "write_shipped_surrogate",
]

#: compiler flags for the surrogate's C (pass to `compiled.compile_function`): 48 sums of length
#: n_basis (`_blocked_product`), which -O3 may vectorise once reassociation is allowed (-ffast-math:
#: the sums change in the last bits, ~1e-15 relative; the code has no NaN/Inf logic to break).
#: The exported controller does not use them (IEEE -O2, `export.csource.CFLAGS`).
SURROGATE_C_FLAGS = ("-O3", "-ffast-math")
#: bump when the fitting procedure changes (invalidates the disk cache and the shipped surrogate)
_VERSION = 1
#: name of the shipped ideal surrogate of the default geometry (`magnetics.shipped`)
SHIPPED_SURROGATE = "wrench_surrogate_default"
_NAMES = ("x", "y", "z", "α", "β", "γ")


@dataclass(frozen=True)
class SurrogateSettings:
    """Form and fit of the surrogate (module docstring)."""

    gamma_max: float = 0.2
    """half range of the turn γ covered [rad] (≥ 1.5·working_range.turn_max recommended)"""
    gamma_degree: int = 16
    """Chebyshev degree in γ [-]"""
    pose_degree: int = 3
    """total Chebyshev degree in (x, y, z, α, β) [-]"""
    high_gamma_degree: int = 8
    """degree in γ of the terms whose pose degree equals `pose_degree` [-]"""
    samples: int = 4096
    """quadrature-model evaluations of the fit [-]"""
    seed: int = 1
    """seed of the scrambled Sobol design [-]"""
    widen: float = 1.5
    """the box is the working range widened by this factor about its centre [-]"""

    def __post_init__(self):
        v.positive("gamma_max", self.gamma_max)
        v.positive_int("gamma_degree", self.gamma_degree, minimum=0)
        v.positive_int("pose_degree", self.pose_degree, minimum=0)
        v.positive_int("high_gamma_degree", self.high_gamma_degree, minimum=0)
        v.positive_int("samples", self.samples)
        v.positive_int("seed", self.seed, minimum=0)
        v.in_range("widen", self.widen, 1.0, 1.5)
        if self.samples < 2 * self.n_basis:
            v.fail("samples", f">= 2·n_basis = {2 * self.n_basis} (an overdetermined fit)", self.samples)

    @property
    def indices(self) -> tuple[tuple[int, ...], ...]:
        """(j, e_x, e_y, e_z, e_α, e_β) of every basis function, γ degree first."""
        out = []
        for e in itertools.product(range(self.pose_degree + 1), repeat=5):
            if sum(e) <= self.pose_degree:
                top = self.high_gamma_degree if sum(e) == self.pose_degree else self.gamma_degree
                out.extend((j, *e) for j in range(min(top, self.gamma_degree) + 1))
        return tuple(sorted(out))

    @property
    def n_basis(self) -> int:
        """number of basis functions [-]"""
        return len(self.indices)


def surrogate_box(config: Config | None = None, settings: SurrogateSettings | None = None):
    """(lo, hi) (6,) [m, rad]: the working range widened ×`settings.widen` about its centre
    (gap, x, y, α, β) and γ in ±`settings.gamma_max`."""
    config = _config(config)
    s = SurrogateSettings() if settings is None else settings
    wr = config.working_range
    z_c, z_h = 0.5 * (wr.gap_min + wr.gap_max), 0.5 * (wr.gap_max - wr.gap_min)
    half = np.array([wr.xy_max, wr.xy_max, z_h, wr.tilt_max, wr.tilt_max, 0.0]) * s.widen
    half[5] = s.gamma_max
    centre = np.array([0.0, 0.0, z_c, 0.0, 0.0, 0.0])
    if np.any(half[:5] <= 0):
        raise MlrtInputError("`working_range` must have xy_max, tilt_max > 0 and gap_max > gap_min")
    return centre - half, centre + half


@dataclass(frozen=True, eq=False)
class WrenchSurrogate:
    """Fitted surrogate: vec Γ(p) = coefficients · φ(s(p)) (column-major vec of the 6×8 Γ)."""

    coefficients: np.ndarray
    """(48, n_basis) [N/A, N·m/A]"""
    lo: np.ndarray
    """lower corner of the box (6,) [m, rad]"""
    hi: np.ndarray
    """upper corner of the box (6,) [m, rad]"""
    settings: SurrogateSettings
    fit_seconds: float
    """wall time of the fit (0 when loaded from the disk cache) [s]"""
    from_cache: bool

    def scaled(self, poses: np.ndarray) -> np.ndarray:
        """s ∈ [−1, 1]⁶ inside the box, (n, 6) from poses (n, 6)."""
        return (2.0 * np.asarray(poses) - (self.lo + self.hi)) / (self.hi - self.lo)

    def inside(self, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: pose (row of `poses` (n, 6) [m, rad]) inside the box, |s| ≤ 1 (the test
        `evaluate_one` makes; a bound itself may round to either side)."""
        _, _, _, mid, inv = self._tables
        return np.abs((poses - mid) * inv).max(axis=-1) <= 1.0

    def evaluate_one(self, pose: np.ndarray) -> np.ndarray | None:
        """Γ (6, 8) [N/A, N·m/A] at one pose (6,) [m, rad], or None outside the box (`inside`).

        The fewest numpy calls (the public call's fast path): s, the box test, the table
        T_n(s_k) = cos(n·arccos s_k), φ by one gather and product, vec Γ = C·φ."""
        orders, gather, coef, mid, inv = self._tables
        s = (pose - mid) * inv
        if not np.abs(s).max() <= 1.0:
            return None
        table = np.cos(np.multiply.outer(np.arccos(s), orders)).ravel()
        return (coef @ table.take(gather).prod(axis=0)).reshape(N_PHASES, 6).T

    @functools.cached_property
    def _tables(self) -> tuple:
        """(orders 0..d, gather (6, n_basis), C (48, n_basis), box centre, 2/box width): basis
        function b is Π_k T[k, gather[k, b]] over the flat table T[k, n] = T_n(s_k)."""
        idx = np.array(self.settings.indices)  # (n_basis, 6): (j, e_x, e_y, e_z, e_α, e_β)
        width = int(idx.max()) + 1
        coord = np.array([5, 0, 1, 2, 3, 4])  # the pose coordinate of each index column
        gather = (coord * width + idx).T.copy()
        return (
            np.arange(width, dtype=float),
            gather,
            np.ascontiguousarray(self.coefficients),
            0.5 * (self.lo + self.hi),
            2.0 / (self.hi - self.lo),
        )

    def evaluate(self, poses: np.ndarray) -> np.ndarray:
        """Γ (n, 6, 8) [N/A, N·m/A] at poses (n, 6) [m, rad] inside the box (not checked here).

        T_n(s) = cos(n·arccos s), exact for |s| ≤ 1 (s is clipped to [−1, 1] so a pose on the
        boundary cannot give NaN by rounding); φ by gathers from that table; vec Γ = C·φ."""
        orders, gather, coef, mid, inv = self._tables
        # np.minimum/maximum: np.clip's Python wrapper costs more than the clipping
        acos = np.arccos(np.minimum(np.maximum((poses - mid) * inv, -1.0), 1.0))  # (n, 6)
        n = len(poses)
        table = np.cos(acos[:, :, None] * orders).reshape(n, -1)  # (n, 6·(d + 1))
        phi = table[:, gather[0]]
        for row in gather[1:]:
            phi *= table[:, row]
        # vec is column-major: entry (r, c) of Γ at 6·c + r
        return (phi @ coef.T).reshape(n, N_PHASES, 6).transpose(0, 2, 1)


def _basis_numpy(s: np.ndarray, indices) -> np.ndarray:
    """φ (n, n_basis) at scaled poses s (n, 6)."""
    deg = max(max(i) for i in indices)
    t = [np.polynomial.chebyshev.chebvander(s[:, k], deg) for k in range(6)]
    return np.stack(
        [
            t[5][:, i[0]] * t[0][:, i[1]] * t[1][:, i[2]] * t[2][:, i[3]] * t[3][:, i[4]] * t[4][:, i[5]]
            for i in indices
        ],
        axis=1,
    )


def _cache_key(config: Config, imperfections: Imperfections | None, settings: SurrogateSettings) -> str:
    text = json.dumps(
        {
            "version": _VERSION,
            "gamma_geometry": shipped.gamma_geometry_digest(config),
            "imperfections": None if imperfections is None else dataclasses.asdict(imperfections),
            "settings": dataclasses.asdict(settings),
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _fit(config, imperfections, settings, lo, hi) -> np.ndarray:
    from scipy.stats import qmc

    u = qmc.Sobol(6, scramble=True, seed=settings.seed).random(settings.samples)
    s = -np.cos(np.pi * u)  # Chebyshev (arcsine) density on [-1, 1]
    poses = 0.5 * (lo + hi) + 0.5 * (hi - lo) * s
    if imperfections is None:
        kernel = BufferedFunction(*compile_function(wrench_matrix_function(config)))
        values = np.stack([kernel(p)[0].ravel(order="F") for p in poses])
    else:
        # an imperfect table's Γ without building and compiling its own graph (seconds per table):
        # `parametric` evaluates the same field model and quadrature, equal to
        # wrench_matrix_function(config, imperfections) to ~1e-9 of max|Γ|
        from mlrt_design.magnetics.parametric import gamma_at_poses, table_parameters

        gamma = gamma_at_poses(config, table_parameters(config, imperfections), poses)
        values = gamma.transpose(0, 2, 1).reshape(len(poses), -1)  # vec(Γ), column-major
    basis = _basis_numpy(s, settings.indices)
    coef, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return coef.T.copy()


@functools.lru_cache(maxsize=16)
def wrench_surrogate(
    config: Config | None = None,
    imperfections: Imperfections | None = None,
    settings: SurrogateSettings | None = None,
) -> WrenchSurrogate:
    """The fitted surrogate of `wrench_matrix_function(config, imperfections)` (disk-cached)."""
    config = _config(config)
    settings = SurrogateSettings() if settings is None else settings
    if imperfections is not None and not isinstance(imperfections, Imperfections):
        v.fail("imperfections", "an Imperfections or None", type(imperfections).__name__)
    lo, hi = surrogate_box(config, settings)
    key = _cache_key(config, imperfections, settings)
    n_basis = settings.n_basis
    if imperfections is None:
        data = shipped.load(SHIPPED_SURROGATE, key)
        if data is not None and data["coefficients"].shape == (6 * N_PHASES, n_basis):
            return WrenchSurrogate(data["coefficients"], lo, hi, settings, 0.0, True)
    path = _codegen.cache_dir() / f"wrench_surrogate_{key}.npy"
    try:
        coef = np.load(path)
        if coef.shape == (6 * N_PHASES, n_basis) and np.all(np.isfinite(coef)):
            return WrenchSurrogate(coef, lo, hi, settings, 0.0, True)
    except (OSError, ValueError):
        pass
    t0 = time.perf_counter()
    coef = _fit(config, imperfections, settings, lo, hi)
    seconds = time.perf_counter() - t0
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, lambda handle: np.save(handle, coef))  # others never see half a file
    except OSError:
        pass  # no writable cache: refit next time
    return WrenchSurrogate(coef, lo, hi, settings, seconds, False)


def write_shipped_surrogate(config: Config, settings: SurrogateSettings | None = None):
    """Fit the ideal surrogate of `config` afresh and write it as the shipped one (a Path)."""
    settings = SurrogateSettings() if settings is None else settings
    lo, hi = surrogate_box(config, settings)
    coef = _fit(config, None, settings, lo, hi)
    return shipped.save(SHIPPED_SURROGATE, _cache_key(config, None, settings), coefficients=coef)


def _basis_function(settings: SurrogateSettings) -> ca.Function:
    """SX Function "surrogate_basis": scaled pose s (6×1) → φ (n_basis×1), Chebyshev recursions."""
    s = ca.SX.sym("s", 6)
    indices = settings.indices
    tables = []
    for k in range(6):
        deg = max(i[(k + 1) % 6] for i in indices)
        t = [ca.SX(1.0), s[k]]
        for _ in range(2, deg + 1):
            t.append(2 * s[k] * t[-1] - t[-2])
        tables.append(t[: deg + 1])
    pose_part = {}
    out = []
    for i in indices:
        e = i[1:]
        if e not in pose_part:
            term = ca.SX(1.0)
            for k, n in enumerate(e):
                if n:
                    term = term * tables[k][n]
            pose_part[e] = term
        out.append(tables[5][i[0]] * pose_part[e] if i[0] else pose_part[e])
    return ca.Function("surrogate_basis", [s], [ca.vertcat(*out)], ["s"], ["phi"])


#: basis functions per block of `_blocked_product` (8: the fastest of 4–48 at -O2 measured)
PRODUCT_BLOCK = 8


def _blocked_product(coefficients: np.ndarray, phi: ca.MX) -> ca.MX:
    """C·φ (m × n by n × 1) as one call per block of `PRODUCT_BLOCK` basis functions.

    Each block is straight-line SX: acc_i ← (((acc_i + C_i,j·φ_j) + C_i,j+1·φ_j+1) + …), the m
    sums independent. Every entry is summed in the order of one dot product over j (bit-identical
    to ``ca.dot(C_i, φ)``, zero columns padding n to whole blocks add exact zeros), but the m
    dependency chains interleave: 48 sequential dot products of length 672 are bound by the
    floating-point add's latency (≈ 29 µs at -O2 without reassociation; -ffast-math vectorises
    them); the blocked form runs in ≈ 12 µs at -O2 with IEEE semantics (bench_export.py). One
    call per block, not `mapaccum`/`fold` over the blocks: those copied every partial sum out (22 %
    of the instructions) and reserve work memory for the whole coefficient matrix (+178 kB in the
    exported controller's state), the calls ≈ 1 200 values.
    CasADi's generated mtimes is a sparse triple loop with indexed stores (≈ 160 µs at -O1).
    """
    m, n = coefficients.shape
    b = PRODUCT_BLOCK
    n_blocks = -(-n // b)
    pad = n_blocks * b - n
    coef = np.hstack([coefficients, np.zeros((m, pad))]) if pad else coefficients
    phi = ca.vertcat(phi, ca.DM.zeros(pad, 1)) if pad else phi
    acc, cb, pb = ca.SX.sym("acc", m), ca.SX.sym("c", m, b), ca.SX.sym("phi", b)
    rows = []
    for i in range(m):
        r = acc[i]
        for k in range(b):
            r = r + cb[i, k] * pb[k]
        rows.append(r)
    block = ca.Function(
        "surrogate_block", [acc, cb, pb], [ca.vertcat(*rows)], ["acc", "c", "phi"], ["acc_next"]
    )
    out = ca.MX(ca.DM.zeros(m, 1))
    for j in range(n_blocks):  # one call per block, its coefficients a constant of the call
        out = block(out, ca.DM(coef[:, j * b : (j + 1) * b]), phi[j * b : (j + 1) * b])
    return out


@functools.lru_cache(maxsize=16)
def wrench_surrogate_function(
    config: Config | None = None,
    imperfections: Imperfections | None = None,
    settings: SurrogateSettings | None = None,
) -> ca.Function:
    """casadi.Function "wrench_matrix_surrogate": "pose" (6×1: x, y, z [m], α, β, γ [rad]) →
    "gamma" (6×8 [N/A, N·m/A]), the surrogate of `wrench_matrix_function(config, imperfections)`.

    Valid in `surrogate_box(config, settings)`; outside it extrapolates without warning (use
    `wrench_matrix_surrogate` for a checked numpy call).
    """
    model = wrench_surrogate(config, imperfections, settings)
    basis = _basis_function(model.settings)
    pose = ca.MX.sym("pose", 6)
    s = (2.0 * pose - ca.DM(model.lo + model.hi)) / ca.DM(model.hi - model.lo)
    vec = _blocked_product(np.asarray(model.coefficients, dtype=float), basis(s))
    gamma = ca.reshape(vec, 6, N_PHASES)
    return ca.Function("wrench_matrix_surrogate", [pose], [gamma], ["pose"], ["gamma"])


def wrench_matrix_surrogate(
    pose,
    params: Config | None = None,
    imperfections: Imperfections | None = None,
    settings: SurrogateSettings | None = None,
) -> np.ndarray:
    """Γ(pose) (6, 8) [N/A, N·m/A] from the surrogate; `MlrtInputError` outside its box."""
    p = _as_pose(pose)
    model = wrench_surrogate(_config(params), imperfections, settings)
    tol = 1e-12 * (model.hi - model.lo)
    bad = np.flatnonzero((p < model.lo - tol) | (p > model.hi + tol))
    if bad.size:
        k = int(bad[0])
        raise MlrtInputError(
            f"`pose` must lie in the surrogate box: {_NAMES[k]} in [{model.lo[k]:.6g}, {model.hi[k]:.6g}]; "
            f"got {p[k]:.6g} (use magnetics.wrench_matrix for poses outside it)"
        )
    s = model.scaled(p[None, :])
    return (model.coefficients @ _basis_numpy(s, model.settings.indices)[0]).reshape(6, N_PHASES, order="F")
