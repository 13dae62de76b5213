"""Rank, conditioning and force constants of the current–wrench map Γ; why the rank drops.

Scaling. Forces [N/A] and torques [N·m/A] are not commensurable, so the condition number is
taken of Γ_s = diag(1, 1, 1, 1/r_c, 1/r_c, 1/r_c)·Γ with r_c the coils' mean radius
(the lever arm of a coil's force): a torque counts as the force at r_c that makes it, and
every singular value is in N/A. κ = σ_max/σ_min of Γ_s; the numerical rank counts the
singular values above 1e-9·σ_max (the model's rounding is ~1e-14; a deficiency that only a
pose offset breaks shows up as a huge κ, which the design check bounds separately).

Poses. The working range (config.working_range) on `grid_points` values per coordinate, with
the nominal value added (x = y = α = β = γ = 0, z = nominal gap: where the stator's symmetry
is exact), plus one full electrical period 0 ≤ γ < 2π/p sampled densely at every grid gap,
since the table turns and Γ varies with p·γ. Centred (x = y = α = β = 0) that period shows
every γ: turning the ring by 2π/p leaves it unchanged, and by π/4 permutes the phases and
rotates the wrench (singular values unchanged), so κ(γ) even repeats every 2π/56 for p = 14.
Off centre the ±turn_max grid covers γ; `turn_scan="grid"` sweeps the period there too.

Why the rank drops (derived in `pole_count_rank`). Phase i sits at φ_i = (i − 1)·π/4 and sees
the ring's pattern at electrical angle p·φ_i. Across the 8 phases F_z and T_z then vary as the
spatial harmonic p (mod 8) of the phase index; F_x, F_y, T_x, T_y as p ± 1, because their
direction turns with the phase's azimuth. An 8-point pattern of harmonic k spans two
dimensions (cosine, sine) unless k ≡ 0 or 4 (mod 8), where the sine is zero at every phase,
and k and −k give the same pattern. The six rows of Γ thus span at most the union of the
harmonic classes of p and p ± 1: six dimensions only when p mod 8 ∈ {2, 6}. Turning the table
shifts each pattern's phase, not its harmonic, so a deficiency holds at every γ. A harmonic
also drops out where the three coils of a phase (15° apart, signs s_q) cancel it,
Σ_q s_q·e^{i·k·q·π/12} = 0 (k ≡ ±4 mod 24 for +, −, +; never for p mod 8 ∈ {2, 6}). The
segmented ring also has the harmonics n·p, n ≡ 1 (mod segments per wavelength); they fall in
the same classes for the default ring (p = 14, 4 segments per wavelength), but for other
rings they can add weak directions (a finite, large κ).
"""

from __future__ import annotations

import cmath
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import COIL_PITCH, N_PHASES, Config
from mlrt_design.magnetics.allocation import resolve_wrench_matrix_function
from mlrt_design.magnetics.tables import quadrature_gamma

__all__ = [
    "ForceConstants",
    "GammaConditioning",
    "force_constants",
    "force_constant_poses",
    "evaluate_gamma",
    "PoleCountRank",
    "gamma_conditioning",
    "conditioning_from_samples",
    "pole_count_rank",
    "group_factor",
    "torque_radius",
    "wrench_scaling",
    "working_range_poses",
    "TurnSweep",
    "turn_sweep",
    "turn_sweep_poses",
]

#: Singular values below this fraction of the largest count as zero (numerical rank).
RANK_RTOL = 1e-9
#: γ samples over one electrical period 2π/p (32: κ(γ) is smooth, its extremes are resolved to <1 %).
TURN_SAMPLES = 32


def torque_radius(config: Config) -> float:
    """r_c: the coils' mean radius [m], the lever arm that turns a torque into a force for scaling."""
    return 0.5 * (config.coils.r_inner + config.coils.r_outer)


def wrench_scaling(radius: float) -> np.ndarray:
    """diag(1, 1, 1, 1/r, 1/r, 1/r) (6, 6): forces kept [N], torques divided by `radius` [m]."""
    return np.diag([1.0, 1.0, 1.0, 1.0 / radius, 1.0 / radius, 1.0 / radius])


# -- the pole-count rule ------------------------------------------------------------------
def _harmonic_class(k: int, n: int) -> frozenset[int]:
    return frozenset({k % n, (-k) % n})


def _span(classes: set[frozenset[int]]) -> int:
    return sum(len(c) for c in classes)  # {0}, {n/2}: one dimension (cosine only); others two


def group_factor(k: int, winding_signs=(1, -1, 1)) -> complex:
    """w(k) = Σ_q s_q·exp(i·k·q·π/12): what a phase's three coils (15° pitch) keep of harmonic k [-]."""
    return sum(s * cmath.exp(1j * k * q * COIL_PITCH) for q, s in enumerate(winding_signs))


@dataclass(frozen=True)
class PoleCountRank:
    """What the pole count (and the phases' winding) allows: the largest rank of Γ at every pose."""

    pole_pairs: int
    fundamental_bound: int
    """rank bound from the fundamental pattern (harmonic p) [-]"""
    harmonics_bound: int
    """rank bound with the segmented ring's higher harmonics n·p, n ≡ 1 (mod segments/p) [-]"""
    explanation: str
    """the derivation, with this p's numbers ("" when the bound is 6)"""


def _active_classes(k: int, signs) -> tuple[set[frozenset[int]], list[int]]:
    """Harmonic classes of the rows that ring harmonic k drives: k (F_z, T_z), k ± 1 (the rest),
    each only if the phase's coils do not cancel it (w ≠ 0); also the cancelled harmonics."""
    classes, cancelled = set(), []
    for h in (k, k - 1, k + 1):
        if abs(group_factor(h, signs)) > 1e-9:
            classes.add(_harmonic_class(h, N_PHASES))
        else:
            cancelled.append(h)
    return classes, cancelled


def pole_count_rank(
    pole_pairs: int, segments_per_pole_pair: int | None = None, winding_signs=(1, -1, 1)
) -> PoleCountRank:
    """Largest rank of Γ that p pole pairs allow with 8 equally spaced phases (module docstring).

    segments_per_pole_pair: M = n_segments / p of the segmented ring (its harmonics are
    n·p, n ≡ 1 mod M); None considers the fundamental only. winding_signs: s_q of the three
    coils of a phase, whose group factor w(k) can cancel a harmonic (e.g. k ≡ ±4 mod 24 for
    +, −, +). Geometric factors of the coil shape are not included: they only vanish by accident.
    """
    v.positive_int("pole_pairs", pole_pairs)
    n, p = N_PHASES, pole_pairs
    classes, cancelled = _active_classes(p, winding_signs)
    fundamental = min(6, _span(classes))
    harmonics = fundamental
    if segments_per_pole_pair is not None:
        v.positive_int("segments_per_pole_pair", segments_per_pole_pair)
        m = segments_per_pole_pair
        union: set[frozenset[int]] = set()
        # n·p mod 8 and mod 24 (the group factor) repeat with period 24 in n: these n cover all
        for j in range(-24, 25):
            union |= _active_classes((1 + j * m) * p, winding_signs)[0]
        harmonics = min(6, _span(union))
    explanation = ""
    if fundamental < 6:
        k0, km, kp = p % n, (p - 1) % n, (p + 1) % n
        live = [h % n for h in (p, p - 1, p + 1) if h not in cancelled]
        degenerate = sorted({k for k in live if k in (0, n // 2)})
        same = sorted(
            {
                f"{min(a, b)} ≡ −{max(a, b)}"
                for a, b in itertools.combinations(live, 2)
                if a != b and _harmonic_class(a, n) == _harmonic_class(b, n)
            }
        )
        why = []
        if cancelled:
            signs = ", ".join("+" if s > 0 else "−" for s in winding_signs)
            why.append(
                "the three coils of a phase (15° apart, signs "
                + signs
                + ") cancel harmonic "
                + " and ".join(map(str, cancelled))
                + " (Σ_q s_q·e^{i·k·q·π/12} = 0)"
            )
        if degenerate:
            why.append(
                "harmonic "
                + " and ".join(map(str, degenerate))
                + " has only a cosine (the sine is 0 at every phase)"
            )
        if same:
            why.append("harmonics " + ", ".join(same) + " (mod 8) are the same pattern")
        explanation = (
            f"p = {p} pole pairs, p mod 8 = {k0}: neighbouring phases (π/4 apart) see the ring's pattern "
            f"{p}·π/4 ≡ {k0}·π/4 (mod 2π) apart in electrical angle, so across the 8 phases F_z and T_z "
            f"follow the spatial harmonic {k0} of the phase index and F_x, F_y, T_x, T_y (whose "
            f"direction turns with the phase's azimuth) the harmonics p ± 1 ≡ {km}, {kp} (mod 8). "
            "An 8-point pattern of harmonic k spans two dimensions unless k ≡ 0 or 4; here "
            + "; ".join(why)
            + f", so the six rows of Γ span at most {fundamental} dimensions at every γ (turning the table "
            "shifts the patterns' phase, not their harmonic): the phases' force patterns are linearly "
            f"dependent and rank Γ ≤ {fundamental}. Full rank 6 needs p mod 8 ∈ {{2, 6}}."
        )
        if harmonics > fundamental:
            explanation += (
                f" The segmented ring's higher harmonics (n·p, n ≡ 1 mod {segments_per_pole_pair}) fall in other "
                f"classes and lift the bound to {harmonics}, but only through weak directions: expect a huge "
                "condition number."
            )
    return PoleCountRank(p, fundamental, harmonics, explanation)


# -- the poses ----------------------------------------------------------------------------
def _axis_values(low: float, high: float, nominal: float, points: int) -> np.ndarray:
    return np.unique(np.append(np.linspace(low, high, points), nominal))


def working_range_poses(
    config: Config, *, turn_samples: int = TURN_SAMPLES, turn_scan: str = "centred"
) -> np.ndarray:
    """(N, 6) poses [m, rad]: the working-range grid plus one electrical period of γ (module docstring).

    turn_scan: "centred" sweeps the period at x = y = α = β = 0 for every grid gap (where the
    stator's symmetry holds, so the period is all the table can show); "grid" at every grid
    value of the other five coordinates as well (grid_points⁵·turn_samples more poses).
    """
    v.positive_int("turn_samples", turn_samples, minimum=1)
    v.one_of("turn_scan", turn_scan, ("centred", "grid"))
    wr = config.working_range
    g = wr.grid_points
    others = [
        _axis_values(-wr.xy_max, wr.xy_max, 0.0, g),
        _axis_values(-wr.xy_max, wr.xy_max, 0.0, g),
        _axis_values(wr.gap_min, wr.gap_max, wr.nominal_gap, g),
        _axis_values(-wr.tilt_max, wr.tilt_max, 0.0, g),
        _axis_values(-wr.tilt_max, wr.tilt_max, 0.0, g),
    ]
    turns = _axis_values(-wr.turn_max, wr.turn_max, 0.0, g)
    grid = [(*rest, t) for rest in itertools.product(*others) for t in turns]
    period = 2.0 * math.pi / config.magnets.pole_pairs
    sweep = np.arange(turn_samples) * period / turn_samples
    centre = others if turn_scan == "grid" else [[0.0], [0.0], others[2], [0.0], [0.0]]
    scan = [(*rest, t) for rest in itertools.product(*centre) for t in sweep]
    return np.unique(np.array(grid + scan, dtype=float), axis=0)


# -- the result ---------------------------------------------------------------------------
def _floats(a) -> list[float | None]:
    return [float(x) if math.isfinite(x) else None for x in np.asarray(a, dtype=float).ravel()]


@dataclass(frozen=True, eq=False)
class GammaConditioning:
    """Rank and conditioning of the scaled Γ_s over a set of poses (module docstring)."""

    rank: int
    """smallest numerical rank of Γ found [-]"""
    max_condition_number: float
    """largest κ(Γ_s) = σ_max/σ_min [-] (inf where the rank is below 6)"""
    min_singular_value: float
    """smallest σ_min(Γ_s) [N/A]"""
    worst_pose: np.ndarray
    """pose (6,) of the largest κ [m, rad]"""
    min_singular_value_pose: np.ndarray
    """pose (6,) of the smallest σ_min [m, rad]"""
    worst_singular_values: np.ndarray
    """σ(Γ_s) (6,) at `worst_pose` [N/A]"""
    nominal_condition_number: float
    """κ(Γ_s) at the nominal pose (0, 0, nominal gap, 0, 0, 0) [-] (nan if not sampled)"""
    nominal_singular_values: np.ndarray
    """σ(Γ_s) (6,) at the nominal pose [N/A]"""
    torque_radius: float
    """r_c: torques are divided by it before the SVD [m]"""
    n_poses: int
    """number of poses evaluated [-]"""
    expected_rank: int | None = None
    """rank bound of the pole-count rule (`pole_count_rank`), None when not known"""
    explanation: str = ""
    """why the rank is (or may be) below 6; "" when it is full"""
    rank_rtol: float = RANK_RTOL
    """singular values below rank_rtol·σ_max count as zero [-]"""
    scaling: str = field(default="")
    """how Γ was scaled before the SVD"""

    @property
    def condition_number(self) -> float:
        """Alias of `max_condition_number` [-]."""
        return self.max_condition_number

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (an infinite κ becomes None)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "rank": int(self.rank),
            "max_condition_number": num(self.max_condition_number),
            "min_singular_value": float(self.min_singular_value),
            "worst_pose": _floats(self.worst_pose),
            "min_singular_value_pose": _floats(self.min_singular_value_pose),
            "worst_singular_values": _floats(self.worst_singular_values),
            "nominal_condition_number": num(self.nominal_condition_number),
            "nominal_singular_values": _floats(self.nominal_singular_values),
            "torque_radius": float(self.torque_radius),
            "n_poses": int(self.n_poses),
            "expected_rank": None if self.expected_rank is None else int(self.expected_rank),
            "explanation": self.explanation,
            "rank_rtol": float(self.rank_rtol),
            "scaling": self.scaling,
        }


def conditioning_from_samples(
    gammas: Any,
    poses: Any,
    *,
    torque_radius: float,
    nominal_pose: Any = None,
    pole_rule: PoleCountRank | None = None,
) -> GammaConditioning:
    """Rank and conditioning of Γ samples: `gammas` (N, 6, 8) [N/A, N·m/A] at `poses` (N, 6).

    torque_radius: r_c [m] for the scaling; nominal_pose: the pose whose κ is reported apart;
    pole_rule: the pole-count rule to explain a deficiency (`pole_count_rank`).
    """
    g = np.asarray(gammas, dtype=float)
    p = np.asarray(poses, dtype=float)
    if g.ndim != 3 or g.shape[1:] != (6, N_PHASES) or not np.all(np.isfinite(g)):
        v.fail("gammas", "a finite (N, 6, 8) array", g.shape)
    if p.shape != (g.shape[0], 6):
        v.fail("poses", f"a ({g.shape[0]}, 6) array, one pose per Γ sample", p.shape)
    v.positive("torque_radius", torque_radius)
    sv = np.linalg.svd(wrench_scaling(torque_radius) @ g, compute_uv=False)  # (N, 6), descending
    ranks = np.sum(sv > RANK_RTOL * sv[:, :1], axis=1)
    with np.errstate(divide="ignore"):
        kappa = np.where(ranks == 6, sv[:, 0] / np.where(ranks == 6, sv[:, -1], 1.0), np.inf)
    worst = int(np.argmax(kappa))
    weakest = int(np.argmin(sv[:, -1]))
    rank = int(ranks.min())
    nominal_k, nominal_sv = math.nan, np.full(6, math.nan)
    if nominal_pose is not None:
        hits = np.flatnonzero(
            np.all(np.isclose(p, np.asarray(nominal_pose, dtype=float), atol=1e-15), axis=1)
        )
        if hits.size:
            nominal_k, nominal_sv = float(kappa[hits[0]]), sv[hits[0]]
    explanation = ""
    expected = None if pole_rule is None else pole_rule.harmonics_bound
    if pole_rule is not None and pole_rule.fundamental_bound < 6:
        explanation = pole_rule.explanation
    if rank < 6 and not explanation:
        explanation = (
            f"Γ has rank {rank} at pose {_floats(p[int(np.argmin(ranks))])}, which the pole-count rule "
            "(p mod 8 ∈ {2, 6}) does not explain: check that the coils lie in the ring's field "
            "(radii, air gap) and the winding signs."
        )
    return GammaConditioning(
        rank=rank,
        max_condition_number=float(kappa[worst]),
        min_singular_value=float(sv[weakest, -1]),
        worst_pose=p[worst].copy(),
        min_singular_value_pose=p[weakest].copy(),
        worst_singular_values=sv[worst].copy(),
        nominal_condition_number=nominal_k,
        nominal_singular_values=np.asarray(nominal_sv, dtype=float).copy(),
        torque_radius=float(torque_radius),
        n_poses=int(g.shape[0]),
        expected_rank=expected,
        explanation=explanation,
        scaling=(
            f"Γ_s = diag(1, 1, 1, 1/r_c, 1/r_c, 1/r_c)·Γ, r_c = {torque_radius * 1e3:.1f} mm (coils' mean "
            "radius): torques count as the force at r_c; singular values in N/A"
        ),
    )


def evaluate_gamma(gamma_fn: ca.Function, poses: np.ndarray) -> np.ndarray:
    """Γ at every pose (N, 6) → (N, 6, 8), one mapped call (no Python loop over poses)."""
    n = poses.shape[0]
    flat = np.array(gamma_fn.map(n)(poses.T), dtype=float)  # (6, 8·N), pose k in columns 8k..8k+7
    return flat.reshape(6, n, N_PHASES).transpose(1, 0, 2)


def gamma_conditioning(
    config: Config,
    *,
    wrench_matrix: ca.Function | None = None,
    turn_samples: int = TURN_SAMPLES,
    turn_scan: str = "centred",
) -> GammaConditioning:
    """Rank and condition number of Γ over the working range of `config` (module docstring).

    wrench_matrix: a Γ function to use instead of the magnetic model of `config` (tests);
    turn_samples, turn_scan: the sweep of one electrical period 2π/p (`working_range_poses`).
    """
    if not isinstance(config, Config):
        v.fail("config", "a mlrt_design.config.Config", type(config).__name__)
    poses = working_range_poses(config, turn_samples=turn_samples, turn_scan=turn_scan)
    ring = config.magnets
    rule = pole_count_rank(ring.pole_pairs, ring.n_segments // ring.pole_pairs, config.coils.winding_signs)
    nominal = np.array([0.0, 0.0, config.working_range.nominal_gap, 0.0, 0.0, 0.0])
    return conditioning_from_samples(
        _gamma_at(config, wrench_matrix, poses),
        poses,
        torque_radius=torque_radius(config),
        nominal_pose=nominal,
        pole_rule=rule,
    )


# -- Γ along the turn --------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TurnSweep:
    """Singular values of the scaled Γ_s over one electrical period of the turn γ, at several gaps
    (x = y = α = β = 0): how the map's authority and conditioning vary as the table turns."""

    gamma: np.ndarray
    """turn angles γ [rad], one electrical period 2π/p from 0 (n,)"""
    gaps: np.ndarray
    """air gaps z [m] (g,)"""
    singular_values: np.ndarray
    """σ(Γ_s) (g, n, 6), descending [N/A] (torques divided by `torque_radius`)"""
    torque_radius: float
    """r_c [m] of the scaling"""

    @property
    def condition_number(self) -> np.ndarray:
        """κ(Γ_s) (g, n) [-]."""
        return self.singular_values[..., 0] / self.singular_values[..., -1]

    def to_dict(self) -> dict[str, Any]:
        return {
            "gamma_rad": self.gamma.tolist(),
            "gaps_m": self.gaps.tolist(),
            "singular_values": self.singular_values.tolist(),
            "condition_number": self.condition_number.tolist(),
            "torque_radius_m": self.torque_radius,
        }


def turn_sweep_poses(config: Config, samples: int = 2 * TURN_SAMPLES):
    """(gaps (g,) [m], γ (n,) [rad], poses (g·n, 6)) of `turn_sweep`: the working range's
    smallest, nominal and largest gap × `samples` turns over one electrical period 2π/p."""
    wr = config.working_range
    gaps = np.array(sorted({wr.gap_min, wr.nominal_gap, wr.gap_max}))
    gamma = np.arange(samples) * (2.0 * math.pi / config.magnets.pole_pairs) / samples
    return gaps, gamma, np.array([(0.0, 0.0, z, 0.0, 0.0, t) for z in gaps for t in gamma])


def _gamma_at(config: Config, wrench_matrix: ca.Function | None, poses: np.ndarray) -> np.ndarray:
    """Γ (n, 6, 8) at poses (n, 6): the quadrature model's (shipped or cached tables,
    `tables.quadrature_gamma`) or, when given, `wrench_matrix`'s (one mapped call)."""
    if wrench_matrix is None:
        return quadrature_gamma(config, poses)
    return evaluate_gamma(resolve_wrench_matrix_function(config, wrench_matrix), poses)


def turn_sweep(
    config: Config, *, samples: int = 2 * TURN_SAMPLES, wrench_matrix: ca.Function | None = None
) -> TurnSweep:
    """Γ_s = diag(1, 1, 1, 1/r_c, 1/r_c, 1/r_c)·Γ at `samples` turns over 2π/p, at the working
    range's smallest, nominal and largest gap; its singular values by SVD (one mapped Γ call)."""
    if not isinstance(config, Config):
        v.fail("config", "a mlrt_design.config.Config", type(config).__name__)
    v.positive_int("samples", samples, minimum=2)
    gaps, gamma, poses = turn_sweep_poses(config, samples)
    gammas = _gamma_at(config, wrench_matrix, poses)
    radius = torque_radius(config)
    sv = np.linalg.svd(wrench_scaling(radius) @ gammas, compute_uv=False)
    return TurnSweep(gamma, gaps, sv.reshape(gaps.size, samples, 6), radius)


# -- force constants ----------------------------------------------------------------------
#: γ samples over one electrical period for the peak constants (64: a sinusoid's peak to 0.12 %).
PEAK_SAMPLES = 64


@dataclass(frozen=True, eq=False)
class ForceConstants:
    """What one ampere buys at the nominal gap, and the currents that hold the table (Eq. 6)."""

    pose: np.ndarray
    """nominal pose (0, 0, nominal gap, 0, 0, 0) [m, rad]"""
    vertical_force_constants: np.ndarray
    """Γ[F_z, i] at the nominal pose (8,) [N/A]"""
    torque_constants_z: np.ndarray
    """Γ[T_z, i] at the nominal pose (8,) [N·m/A]"""
    peak_vertical_force_constant: float
    """max over phases and one electrical period of γ of |Γ[F_z, i]| at the nominal gap [N/A]"""
    peak_torque_constant_z: float
    """the same for |Γ[T_z, i]| [N·m/A]"""
    weight: float
    """m·g [N]"""
    levitation_currents: np.ndarray
    """I₀ = Γ⁺·(0, 0, m·g, 0, 0, 0) (8,) [A]"""
    torque_z: float
    """the extra torque about z of the second case [N·m]"""
    weight_torque_currents: np.ndarray
    """Γ⁺·(0, 0, m·g, 0, 0, torque_z) (8,) [A]"""

    @property
    def levitation_current_norm(self) -> float:
        """‖I₀‖₂ [A]"""
        return float(np.linalg.norm(self.levitation_currents))

    @property
    def weight_torque_current_norm(self) -> float:
        """‖Γ⁺·(0, 0, m·g, 0, 0, torque_z)‖₂ [A]"""
        return float(np.linalg.norm(self.weight_torque_currents))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "pose": _floats(self.pose),
            "vertical_force_constants": _floats(self.vertical_force_constants),
            "torque_constants_z": _floats(self.torque_constants_z),
            "peak_vertical_force_constant": float(self.peak_vertical_force_constant),
            "peak_torque_constant_z": float(self.peak_torque_constant_z),
            "weight": float(self.weight),
            "levitation_currents": _floats(self.levitation_currents),
            "levitation_current_norm": self.levitation_current_norm,
            "levitation_current_max": float(np.max(np.abs(self.levitation_currents))),
            "torque_z": float(self.torque_z),
            "weight_torque_currents": _floats(self.weight_torque_currents),
            "weight_torque_current_norm": self.weight_torque_current_norm,
            "weight_torque_current_max": float(np.max(np.abs(self.weight_torque_currents))),
        }


def force_constant_poses(config: Config) -> np.ndarray:
    """(PEAK_SAMPLES, 6) poses of `force_constants`: the nominal gap, x = y = α = β = 0, γ over
    one electrical period 2π/p from 0 (the first is the nominal pose)."""
    period = 2.0 * math.pi / config.magnets.pole_pairs
    poses = np.zeros((PEAK_SAMPLES, 6))
    poses[:, 2] = config.working_range.nominal_gap
    poses[:, 5] = np.arange(PEAK_SAMPLES) * period / PEAK_SAMPLES
    return poses


def force_constants(
    config: Config, *, torque_z: float = 1.45, wrench_matrix: ca.Function | None = None
) -> ForceConstants:
    """Force and torque constants per phase and the minimum-norm holding currents (Eq. 6).

    torque_z: torque about z added to the weight in the second case [N·m] (default 1.45, the
    step disturbance of the publication, Sect. 4: 1450 N·mm); wrench_matrix: a Γ function to
    use instead of the magnetic model (tests).
    """
    if not isinstance(config, Config):
        v.fail("config", "a mlrt_design.config.Config", type(config).__name__)
    v.finite("torque_z", torque_z)
    poses = force_constant_poses(config)
    gammas = _gamma_at(config, wrench_matrix, poses)
    nominal = gammas[0]
    weight = config.mass.mass * config.mass.gravity
    pinv = np.linalg.pinv(nominal)
    return ForceConstants(
        pose=poses[0].copy(),
        vertical_force_constants=nominal[2].copy(),
        torque_constants_z=nominal[5].copy(),
        peak_vertical_force_constant=float(np.max(np.abs(gammas[:, 2, :]))),
        peak_torque_constant_z=float(np.max(np.abs(gammas[:, 5, :]))),
        weight=weight,
        levitation_currents=pinv @ np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0]),
        torque_z=float(torque_z),
        weight_torque_currents=pinv @ np.array([0.0, 0.0, weight, 0.0, 0.0, torque_z]),
    )
