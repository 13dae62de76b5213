"""Flux density of the segmented Halbach ring as a compact CasADi expression.

Formulation (and why). The exact field of a homogeneously polarised cylinder segment is a
closed form in elliptic integrals (Slanovc et al. 2022, implemented by Magpylib's
`CylinderSegment`). Evaluating it per quadrature node is far too slow for Γ(p) in a 1 kHz loop
(tens of µs per point and segment in Magpylib) and reimplementing it in CasADi is hundreds of
lines of special cases. So the exact solution is used once, offline, to fit a smooth model:

1. Kernel. Magpylib's exact field of ONE reference segment (centred at azimuth 0), for unit
   polarisation along its local e_r, e_θ and e_z, is sampled on a tensor grid of
   Chebyshev points in (r, z) and uniform azimuths φ_j = 2πj/M (M a multiple of the segment
   count) over the box the coil nodes reach (`field_domain`), and Fourier-transformed in φ.
2. Ring. Every segment is the reference one turned by θ_k, so in cylindrical components the
   ring's field is a circular convolution: B̂_n(r, z) = Σ_c Û_{c,n}(r, z)·Σ_k m_{k,c} e^{−inθ_k}
   (m_k the segment's local polarisation). Any set of polarisations — the ideal pattern or one
   with `Imperfections` — costs an FFT, no further Magpylib call.
3. Fit. Each component is B = Σ_n [a_n(r, z) cos nφ + b_n(r, z) sin nφ]; the dominant decay of
   harmonic n below the ring, exp(n z / r), is factored out and the smooth rest is a 2-D
   Chebyshev series (interpolation at the sample points). Coefficients are dropped, smallest
   first, while the dropped sum stays below `TOLERANCE`·max|B|; a harmonic with nothing left is
   dropped. The ideal ring keeps only n ≡ ±p (mod n_segments); an imperfect one keeps all the
   harmonics its errors excite above the threshold.
4. Evaluation per point: one sqrt, one division, one exp; then w = e^{z/r}·e^{iφ} and its powers
   wⁿ = e^{nz/r}e^{inφ} by complex multiplication (no atan2, no trig per harmonic), Chebyshev
   recursions in r and z, and the sums. The model is smooth (C^∞) in the box and is a fit of
   an exact field in air, so it is (to the fit's accuracy) curl- and divergence-free.

Trade-off: accuracy is bounded by the fit (≈1e-4 relative, tested against Magpylib), the box
is finite (outside it the series extrapolate: `flux_density` refuses such points), and the
kernel costs a few ten seconds of Magpylib once per geometry (cached on disk in
`mlrt_design._codegen.cache_dir()`, keyed by a hash of the geometry and the grid). The default
geometry needs no kernel at all for its ideal ring and for the simulated true table
(`imperfections.simulated_table_imperfections`): their fitted terms ship with the package
(`magnetics.shipped`), loaded when the key — geometry, grid, degrees, tolerance — and the
segments' polarisations match.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from mlrt_design._codegen import cache_dir, cached_array
from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import shipped
from mlrt_design.magnetics.geometry import _config, ideal_polarization_local, rotation_matrix
from mlrt_design.magnetics.imperfections import Imperfections

__all__ = [
    "SHIPPED_FIELD",
    "FieldModel",
    "fit_field_model",
    "field_model_by",
    "fit_grid",
    "shipped_field_model",
    "write_shipped_field_model",
    "field_domain",
    "field_model",
    "field_function",
    "flux_density",
    "TOLERANCE",
]

#: Sum of the Chebyshev coefficients dropped per (harmonic, component, cos/sin), relative to max|B|.
TOLERANCE = 2e-4
#: Chebyshev points in r and z of the kernel grid, and azimuths per segment pitch.
GRID_R, GRID_Z, AZIMUTHS_PER_SEGMENT = 44, 14, 6
#: Chebyshev degrees in r and z of each harmonic's fit.
DEGREE_R, DEGREE_Z = 28, 7
_KERNEL_VERSION = 1
#: bump when the fit of the terms from the kernel changes (invalidates the shipped model)
_FIT_VERSION = 1
#: name of the shipped ideal field model of the default geometry (`magnetics.shipped`)
SHIPPED_FIELD = "field_model_default"
#: decimals [T] of the polarisations in a ring's digest (`_polarization_name`): 1e-10 T is 8 orders
#: below the smallest polarisation error that matters (~1e-3 T) and 6 above the rounding of its
#: arithmetic (~1e-16 T)
POLARIZATION_DIGEST_DECIMALS = 10


def field_domain(params: Config | None = None) -> tuple[float, float, float, float]:
    """(r_lo, r_hi, z_lo, z_hi) [m] of the mover-frame box where the field model is valid.

    It contains every coil point (bundle edges included) for poses in the working range
    widened by its own half width again on each side (the range the simulation's force-map
    tables use), plus 0.5 mm: gap in [gap_min − Δ/2, gap_max + Δ/2], |x|, |y| ≤ 1.5·xy_max,
    |α|, |β| ≤ 1.5·tilt_max.
    """
    config = _config(params)
    cs, wr = config.coils, config.working_range
    half = 0.5 * (wr.gap_max - wr.gap_min)
    gap_lo, gap_hi = wr.gap_min - half, wr.gap_max + half
    xy, tilt = 1.5 * wr.xy_max, 1.5 * wr.tilt_max
    r_lo_c, r_hi_c = cs.r_inner - 0.5 * cs.bundle_width, cs.r_outer + 0.5 * cs.bundle_width
    margin = 5e-4
    r_lo = r_lo_c - math.sqrt(2) * xy - margin
    r_hi = r_hi_c + math.sqrt(2) * xy + margin
    # tilt moves a point at radius r by up to √2·tilt·r in z (and by tilt·h radially: negligible)
    dz = math.sqrt(2) * tilt * r_hi
    z_hi = cs.top_z - gap_lo + dz + margin
    z_lo = cs.top_z - cs.bundle_height - gap_hi - dz - margin
    if z_hi >= 0:
        raise MlrtInputError(
            f"`working_range.gap_min` too small: coil points would reach the magnets (z up to {z_hi:.2e} m)"
        )
    return (r_lo, r_hi, z_lo, z_hi)


def _cheb_points(n: int, lo: float, hi: float) -> np.ndarray:
    x = np.cos(np.pi * (np.arange(n) + 0.5) / n)[::-1]
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * x


def _kernel_key(config: Config, domain) -> str:
    mr = config.magnets
    import magpylib

    blob = json.dumps(
        [
            _KERNEL_VERSION,
            mr.n_segments,
            mr.r_inner,
            mr.r_outer,
            mr.height,
            list(domain),
            GRID_R,
            GRID_Z,
            AZIMUTHS_PER_SEGMENT,
            magpylib.__version__,
        ]
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _compute_kernel(config: Config, domain) -> np.ndarray:
    """Û[c, comp, n, i_r, i_z]: φ-spectrum of the reference segment's field (cyl. comps r, φ, z)
    for unit polarisation along local c ∈ (e_r, e_θ, e_z), n = 0..M/2 [T per T]."""
    import magpylib

    mr = config.magnets
    r_lo, r_hi, z_lo, z_hi = domain
    rs, zs = _cheb_points(GRID_R, r_lo, r_hi), _cheb_points(GRID_Z, z_lo, z_hi)
    m = AZIMUTHS_PER_SEGMENT * mr.n_segments
    # the reference segment is mirror-symmetric in y: sample φ ∈ [0, π], mirror the rest
    j_half = np.arange(m // 2 + 1)
    phi = 2 * np.pi * j_half / m
    rr, pp, zz = np.meshgrid(rs, phi, zs, indexing="ij")
    pts = np.stack([rr * np.cos(pp), rr * np.sin(pp), zz], axis=-1).reshape(-1, 3)
    half = 180.0 / mr.n_segments
    spectra = np.empty((3, 3, m // 2 + 1, GRID_R, GRID_Z), dtype=complex)
    cos_p, sin_p = np.cos(pp), np.sin(pp)
    for c, pol in enumerate(np.eye(3)):
        seg = magpylib.magnet.CylinderSegment(
            polarization=tuple(pol),
            dimension=(mr.r_inner, mr.r_outer, mr.height, -half, half),
            position=(0.0, 0.0, 0.5 * mr.height),
        )
        b = seg.getB(pts).reshape(GRID_R, len(phi), GRID_Z, 3)
        b_r = b[..., 0] * cos_p + b[..., 1] * sin_p
        b_t = -b[..., 0] * sin_p + b[..., 1] * cos_p
        b_z = b[..., 2]
        # parity under φ → −φ: polarisation e_r, e_z: (B_r, B_φ, B_z) = (even, odd, even); e_θ: opposite
        parity = (1, -1, 1) if c != 1 else (-1, 1, -1)
        for comp, (f, par) in enumerate(zip((b_r, b_t, b_z), parity, strict=True)):
            full = np.concatenate([f, par * f[:, -2:0:-1, :]], axis=1)  # φ_j for j = 0..m−1
            spectra[c, comp] = np.fft.rfft(full, axis=1).transpose(1, 0, 2) / m
    return spectra


def _kernel(config: Config, domain) -> np.ndarray:
    """`_compute_kernel`, disk-cached (`_codegen.cached_array`: a process that needs a kernel
    another one is computing, a second test worker or a study's pool, waits and reads it)."""
    path = cache_dir() / f"field_kernel_{_kernel_key(config, domain)}.npy"
    return cached_array(path, lambda: _compute_kernel(config, domain))


@dataclass(frozen=True)
class FieldModel:
    """Fitted field: domain (r_lo, r_hi, z_lo, z_hi) [m]; terms[(n, comp, trig)] = Chebyshev
    coefficient matrix C[k, l] of exp(−nz/r)·(a_n or b_n) in T_k(ξ(r))·T_l(η(z)); comp 0, 1, 2 =
    B_r, B_φ, B_z; trig 0 = cos nφ, 1 = sin nφ; b_max = max|B| on the grid [T]."""

    domain: tuple[float, float, float, float]
    terms: dict
    b_max: float

    @property
    def harmonics(self) -> list[int]:
        """harmonic orders n kept [-]"""
        return sorted({n for n, _, _ in self.terms})

    @property
    def n_coefficients(self) -> int:
        """non-zero coefficients over all terms [-]"""
        return int(sum(np.count_nonzero(c) for c in self.terms.values()))


def _least_squares(design: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """min ‖design·c − rhs‖ by column-scaled normal equations with a 1e-13 ridge.

    (LAPACK's SVD/QR least squares is 100× slower than this when OpenBLAS threads compete for
    a loaded machine; the ridge bounds the normal equations' conditioning, and the fit's
    residual, not the coefficients, is what the model needs.)
    """
    scale = np.linalg.norm(design, axis=0)
    scale[scale == 0] = 1.0
    a = design / scale
    gram = a.T @ a
    gram[np.diag_indices_from(gram)] += 1e-13 * np.trace(gram)
    return np.linalg.solve(gram, a.T @ rhs) / scale[:, None]


def _prune(coef: np.ndarray, tol: float) -> np.ndarray:
    flat = np.abs(coef).ravel()
    order = np.argsort(flat)
    dropped = np.cumsum(flat[order]) <= tol
    out = coef.copy().ravel()
    out[order[dropped]] = 0.0
    return out.reshape(coef.shape)


def _model_key(config: Config, domain) -> str:
    """Key of the ideal ring's fitted terms: everything they depend on (magnets, box, grid, fit)."""
    return shipped.key_digest(
        "field_model",
        _KERNEL_VERSION,
        _FIT_VERSION,
        config.to_dict()["magnets"],
        list(domain),
        [GRID_R, GRID_Z, AZIMUTHS_PER_SEGMENT, DEGREE_R, DEGREE_Z, TOLERANCE],
    )


def _polarization_name(config: Config, imperfections: Imperfections | None) -> str:
    """Name of a ring's entry in the shipped file: a digest of its segments' local polarisations
    (all the field depends on besides the geometry of the key; turn errors do not enter).

    The polarisations are rounded to `POLARIZATION_DIGEST_DECIMALS` before hashing: they come out
    of sines and cosines of the drawn errors, whose last bits differ between CPUs' vector math
    paths, and a digest of the raw bytes then named the same ring differently on another machine.
    """
    local = ideal_polarization_local(config)
    if imperfections is not None:
        local = imperfections.apply_to_polarization(local)
    rounded = np.round(np.ascontiguousarray(local, dtype=np.float64), POLARIZATION_DIGEST_DECIMALS) + 0.0
    return "p" + hashlib.sha256(rounded.tobytes()).hexdigest()[:20]


def _to_arrays(model: FieldModel, name: str) -> dict[str, np.ndarray]:
    keys = sorted(model.terms)
    return {
        f"{name}_terms": np.array(keys, dtype=np.int64).reshape(-1, 3),
        f"{name}_coefficients": np.stack([model.terms[k] for k in keys]),
        f"{name}_b_max": np.array(model.b_max),
        f"{name}_domain": np.array(model.domain),
    }


def _from_arrays(data: dict[str, np.ndarray], name: str) -> FieldModel:
    terms = {
        tuple(int(i) for i in k): c
        for k, c in zip(data[f"{name}_terms"], data[f"{name}_coefficients"], strict=True)
    }
    return FieldModel(tuple(float(d) for d in data[f"{name}_domain"]), terms, float(data[f"{name}_b_max"]))


def write_shipped_field_model(config: Config, imperfections: tuple = (None,)) -> Path:
    """Fit the ring of `config` with each of `imperfections` (None: the ideal ring) from its
    kernel and write them as the shipped field models."""
    arrays = {}
    for imp in imperfections:
        arrays.update(_to_arrays(fit_field_model(config, imp), _polarization_name(config, imp)))
    return shipped.save(SHIPPED_FIELD, _model_key(config, field_domain(config)), **arrays)


def shipped_field_model(config: Config, imperfections: Imperfections | None = None) -> FieldModel | None:
    """The shipped field model of the ring of `config` with `imperfections` when one was fitted
    for that geometry and those polarisations, else None."""
    data = shipped.load(SHIPPED_FIELD, _model_key(config, field_domain(config)))
    if data is None:
        return None
    name = _polarization_name(config, imperfections)
    return _from_arrays(data, name) if f"{name}_terms" in data else None


@functools.lru_cache(maxsize=16)
def field_model(params: Config | None = None, imperfections: Imperfections | None = None) -> FieldModel:
    """The fitted field of the ring of `params` with `imperfections` (cached; the rings shipped
    with the package — the default geometry's ideal ring and its simulated true table — load
    from the package data without Magpylib)."""
    config = _config(params)
    model = shipped_field_model(config, imperfections)
    return fit_field_model(config, imperfections) if model is None else model


def fit_field_model(config: Config, imperfections: Imperfections | None = None) -> FieldModel:
    """The field of the ring of `config` with `imperfections`, fitted from the Magpylib kernel
    (disk-cached) by steps 2–3 of the module docstring."""
    return field_model_by(
        config, imperfections, lambda n, design, rhs, sets, weight: _least_squares(design, rhs)
    )


def fit_grid(domain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r (GRID_R,), z (GRID_Z,) [m], V (GRID_R·GRID_Z, (DEGREE_R+1)(DEGREE_Z+1))): the kernel's
    Chebyshev grid on `domain` and the tensor Chebyshev basis T_k(ξ(r))·T_l(η(z)) at its points,
    rows r-major, columns k-major (the fit's design before its factor e^{nz/r})."""
    r_lo, r_hi, z_lo, z_hi = domain
    rs, zs = _cheb_points(GRID_R, r_lo, r_hi), _cheb_points(GRID_Z, z_lo, z_hi)
    xi = (2 * rs - (r_lo + r_hi)) / (r_hi - r_lo)
    eta = (2 * zs - (z_lo + z_hi)) / (z_hi - z_lo)
    v_rz = np.einsum(
        "ik,jl->ijkl",
        np.polynomial.chebyshev.chebvander(xi, DEGREE_R),
        np.polynomial.chebyshev.chebvander(eta, DEGREE_Z),
    ).reshape(GRID_R * GRID_Z, -1)
    return rs, zs, v_rz


def field_model_by(config: Config, imperfections: Imperfections | None, solve) -> FieldModel:
    """Steps 2–3 of the module docstring for the ring of `config` with `imperfections`, the least
    squares of step 3 done by `solve(n, design, rhs, sets, weight)` → coefficients (n_coef,
    len(sets)): harmonic n, its design e^{nz/r}·T_k·T_l (grid points, n_coef), the field data
    (grid points, len(sets)) of its (component, cos/sin) `sets`, and its weights scale·W[n, c]
    (3,). `fit_field_model` solves by least squares; `magnetics.parametric` by linearity. The
    term selection and the pruning are this function's, whichever solves."""
    domain = field_domain(config)
    kernel = _kernel(config, domain)
    mr = config.magnets
    local = ideal_polarization_local(config)
    if imperfections is not None:
        local = imperfections.apply_to_polarization(local)
    m = AZIMUTHS_PER_SEGMENT * mr.n_segments
    n_harm = m // 2 + 1
    theta = 2 * np.pi * np.arange(mr.n_segments) / mr.n_segments
    ns = np.arange(n_harm)
    phase = np.exp(-1j * np.outer(ns, theta))  # (n, k)
    weights = phase @ local  # (n, c): Σ_k m_{k,c} e^{−inθ_k}
    spec = np.einsum("nc,cqnij->qnij", weights, kernel)  # (comp, n, i_r, i_z)
    scale = np.where((ns == 0) | (ns == m // 2), 1.0, 2.0)
    a = scale[None, :, None, None] * spec.real
    b = -scale[None, :, None, None] * spec.imag
    rs, zs, v_rz = fit_grid(domain)
    # max|B| over the grid, from the synthesised field at φ = 0
    b_max = float(np.max(np.abs(a.sum(axis=1))))
    tol = TOLERANCE * b_max
    terms = {}
    # the harmonics near n_segments·AZIMUTHS/2 alias: fit only n below half of it
    for n in range(n_harm // 2):
        sets = [
            (comp, trig)
            for comp in range(3)
            for trig in range(2)
            if np.max(np.abs((a, b)[trig][comp, n])) >= tol
        ]
        if not sets:
            continue
        e_n = np.exp(n * zs[None, :] / rs[:, None]).reshape(-1)
        design = e_n[:, None] * v_rz
        # least squares in the absolute field error: where e^{nz/r} is tiny the data barely constrain
        # the fit, so round-off there is not amplified (as an interpolation of a·e^{−nz/r} would)
        rhs = np.stack([(a, b)[trig][comp, n].reshape(-1) for comp, trig in sets], axis=1)
        coef_all = solve(n, design, rhs, sets, scale[n] * weights[n])
        reach = np.max(np.abs(design), axis=0)  # largest |e^{nz/r} T_k T_l| on the grid
        for (comp, trig), coef in zip(sets, coef_all.T, strict=True):
            coef = _prune(coef * reach, tol) / np.where(reach > 0, reach, 1.0)
            if np.any(coef):
                terms[(n, comp, trig)] = coef.reshape(DEGREE_R + 1, DEGREE_Z + 1)
    return FieldModel(domain, terms, b_max)


def _power_chain(w_re, w_im, orders):
    """{n: (Re wⁿ, Im wⁿ)} for the sorted orders, by complex multiplications (squarings cached)."""
    powers = {1: (w_re, w_im)}

    def mul(p, q):
        return (p[0] * q[0] - p[1] * q[1], p[0] * q[1] + p[1] * q[0])

    def power(n):
        if n in powers:
            return powers[n]
        half = power(n // 2)
        out = mul(half, half)
        if n % 2:
            out = mul(out, powers[1])
        powers[n] = out
        return out

    result, prev = {}, None
    for n in orders:
        if n == 0:
            result[0] = (1.0, 0.0)
            continue
        result[n] = power(n) if prev is None else mul(result[prev], power(n - prev))
        prev = n
    return result


def _chebyshev(x, degree):
    t = [1.0, x]
    for _ in range(2, degree + 1):
        t.append(2 * x * t[-1] - t[-2])
    return t[: degree + 1]


def field_expression(model: FieldModel, point):
    """B (3,) mover-frame Cartesian [T] at the mover-frame `point` (3, SX/MX/DM) of `model`."""
    r_lo, r_hi, z_lo, z_hi = model.domain
    x, y, z = point[0], point[1], point[2]
    r = ca.sqrt(x * x + y * y)
    inv_r = 1.0 / r
    c1, s1 = x * inv_r, y * inv_r
    decay = ca.exp(z * inv_r)
    xi = (2 * r - (r_lo + r_hi)) / (r_hi - r_lo)
    eta = (2 * z - (z_lo + z_hi)) / (z_hi - z_lo)
    deg_r = max(np.nonzero(np.any(c != 0, axis=1))[0].max() for c in model.terms.values())
    deg_z = max(np.nonzero(np.any(c != 0, axis=0))[0].max() for c in model.terms.values())
    t_r, t_z = _chebyshev(xi, deg_r), _chebyshev(eta, deg_z)
    powers = _power_chain(decay * c1, decay * s1, model.harmonics)
    comps = [0, 0, 0]
    for (n, comp, trig), coef in sorted(model.terms.items()):
        total = 0
        for k in np.nonzero(np.any(coef != 0, axis=1))[0]:
            inner = 0
            for ll in np.nonzero(coef[k])[0]:
                inner += float(coef[k, ll]) * t_z[ll]
            total += inner * t_r[k]
        comps[comp] += powers[n][trig] * total
    b_r, b_t, b_z = comps
    return ca.vertcat(b_r * c1 - b_t * s1, b_r * s1 + b_t * c1, b_z)


@functools.lru_cache(maxsize=16)
def field_function(params: Config | None = None, imperfections: Imperfections | None = None) -> ca.Function:
    """casadi.Function "ring_field": "point" (3, mover frame [m]) → "b" (3, mover frame [T])."""
    model = field_model(_config(params), imperfections)
    point = ca.SX.sym("point", 3)
    return ca.Function("ring_field", [point], [field_expression(model, point)], ["point"], ["b"])


def _as_pose(pose) -> np.ndarray:
    arr = np.asarray(pose, dtype=float) if not isinstance(pose, str) else None
    if arr is None or arr.size != 6 or arr.ndim > 2 or (arr.ndim == 2 and 1 not in arr.shape):
        shape = getattr(arr, "shape", type(pose).__name__)
        raise MlrtInputError(f"`pose` must be 6 numbers (x, y, z, α, β, γ) [m, rad]; got shape {shape}")
    arr = arr.reshape(6)
    if not np.all(np.isfinite(arr)):
        raise MlrtInputError(f"`pose` must be finite; got {arr.tolist()}")
    return arr


def flux_density(points, pose, params: Config | None = None, imperfections: Imperfections | None = None):
    """B (N, 3) [T], stator frame, at stator-frame `points` (N, 3) [m], table at `pose` (6,).

    Points must map into the model's box `field_domain` (the air gap region of the coils).
    """
    config = _config(params)
    pose = _as_pose(pose)
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise MlrtInputError("`points` must be an (N, 3) array of numbers [m]") from None
    if pts.ndim == 1 and pts.size == 3:
        pts = pts.reshape(1, 3)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise MlrtInputError(f"`points` must be an (N, 3) array [m]; got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise MlrtInputError("`points` must be finite; got NaN or inf")
    rot = rotation_matrix(*pose[3:])
    q = (pts - pose[:3]) @ rot  # mover frame: R^T (s − t), row-wise
    r_lo, r_hi, z_lo, z_hi = field_domain(config)
    r = np.hypot(q[:, 0], q[:, 1])
    outside = (r < r_lo) | (r > r_hi) | (q[:, 2] < z_lo) | (q[:, 2] > z_hi)
    if np.any(outside):
        raise MlrtInputError(
            f"`points` must lie in the model's box (mover frame r in [{r_lo:.4g}, {r_hi:.4g}] m, "
            f"z in [{z_lo:.4g}, {z_hi:.4g}] m); {int(outside.sum())} point(s) outside"
        )
    fn = field_function(config, imperfections)
    b_m = np.array(fn.map(len(q))(q.T)).T
    return b_m @ rot.T


def term_values(model: FieldModel, r: np.ndarray, z: np.ndarray, terms=None) -> dict:
    """{(n, comp, trig): e^{−nz/r}·(a_n or b_n)} at the mover-frame (r, z) arrays, numpy [T].

    The smooth, decay-free part of each term (the CasADi model multiplies it by e^{nz/r}·cos/sin nφ).
    """
    r_lo, r_hi, z_lo, z_hi = model.domain
    xi = (2 * np.asarray(r) - (r_lo + r_hi)) / (r_hi - r_lo)
    eta = (2 * np.asarray(z) - (z_lo + z_hi)) / (z_hi - z_lo)
    keys = sorted(model.terms) if terms is None else terms
    return {key: np.polynomial.chebyshev.chebval2d(xi, eta, model.terms[key]) for key in keys}
