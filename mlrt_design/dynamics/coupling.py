"""How good the SISO assumption θ·s² per axis (Eq. 7–8) is over the working range.

Every measure is evaluated at each pose of the working-range grid (config.working_range,
`grid_points` per coordinate, corners included), for three allocation set-ups (see
`mlrt_design.dynamics.decoupling`): "fixed" (Γ⁺ at p₀), "tracking" (Γ⁺ at the pose
estimate p ± δ, stator-frame torque commands) and "tracking_mover_torques" (the same with
the commanded torques rotated by R(p̂)).

The interaction measure is the Perron–Frobenius root
    ρ_PF(G) = ρ(|G − diag G| · |diag G|⁻¹)
of a square plant matrix G (elementwise moduli). It is unchanged by any scaling of the
inputs and outputs (the units of the six axes), and it bounds the spectral radius of the
relative interaction matrix E = (G − G̃)·G̃⁻¹, G̃ = diag G (ρ(M) ≤ ρ(|M|), Horn & Johnson,
Matrix Analysis, Thm 8.1.18). Decentralised control with identical SISO loops of
complementary sensitivity t(s) (the design here: one normalised loop for every axis) is
stable if each loop is stable on its diagonal element and ρ(E·t) < 1 at all frequencies
(Skogestad & Postlethwaite, Multivariable Feedback Control, 2nd ed., §10.6), which holds
when ρ_PF(G(jω))·|t(jω)| < 1. ρ_PF < 1 is the generalised diagonal dominance of the
inverse-Nyquist-array method; ρ_PF ≪ 1 means the axes may be designed one by one.

Measures per set-up (the maximum over the grid, and over ±δ):
- allocation: ρ_PF and max |H_ii − 1| of H = Γ(p)·Γ_a⁺(p̂), the map from allocated to
  produced wrench (ideal: I);
- stiffness: κ_i = K_ii / (θ_i·ω_c²), K the effective stiffness of the loop with the
  allocation (K = ∂(Γ(p)·I_hold)/∂p for the fixed scheme). A diagonal plant
  1/(θ s² − K_ii) has |G_ii(jω_c)·θ·ω_c²| = 1/|1 + κ_i|, so κ is the SISO gain error at the
  crossover ω_c = 2π·pid.crossover_hz that the stiffness causes;
- plant: ρ_PF of the linearised decoupled plant's frequency response at ω_c and its
  maximum over ω ∈ [ω_c/10, 10·ω_c], and the SISO gain error max |G_ii(jω_c)·θ_i·(jω_c)² − 1|;
- per axis (the table of the report): the worst off-diagonal/diagonal ratio of row i of the
  decoupled plant at ω_c, max_j≠i |G_ij(jω_c)|·c_j / (|G_ii(jω_c)|·c_i), and the axis j
  it comes from. Comparing a force with a torque command needs a length: c = 1 for the
  forces and c = r_c for the torques, r_c the coils' mean radius (a torque of r_c·1 N is
  the force of 1 N acting where the coils push; the same scaling as
  `magnetics.torque_radius` uses for the condition number of Γ). Row i says how much of
  the response of axis i comes from the other axes' commands of equivalent size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product
from typing import Any

import casadi as ca
import numpy as np

from mlrt_design import _codegen
from mlrt_design import _validate as v
from mlrt_design.config import N_PHASES, Config
from mlrt_design.dynamics.axes import AXES
from mlrt_design.dynamics.decoupling import _allocated_wrench_map
from mlrt_design.dynamics.equilibrium import (
    _pose_array,
    inertia_matrix,
    magnetic_stiffness,
    nominal_pose,
    weight_wrench,
)
from mlrt_design.dynamics.rigid_body import RotationModel, resolve_wrench_matrix, state_derivative
from mlrt_design.magnetics.shipped import gamma_geometry_digest

__all__ = [
    "SchemeCoupling",
    "CouplingResult",
    "perron_interaction",
    "working_range_grid",
    "default_pose_error",
    "command_scale",
    "axis_interaction",
    "coupling_analysis",
]

#: (name, scheme, torque_frame) of the allocation set-ups compared.
_SETUPS: tuple[tuple[str, str, str], ...] = (
    ("fixed", "fixed", "stator"),
    ("tracking", "tracking", "stator"),
    ("tracking_mover_torques", "tracking", "mover"),
)
#: Peak speed of each axis in the publication's experiments (Sect. 4) [m/s, rad/s]: circle
#: 0.6 mm·5π rad/s (x, y), Track1 0.5 mm·π rad/s (z), Track2 0.1 rad·π rad/s (γ); α, β
#: are only regulated.
_PEAK_SPEEDS = np.array(
    [0.6e-3 * 5 * math.pi, 0.6e-3 * 5 * math.pi, 0.5e-3 * math.pi, 0.0, 0.0, 0.1 * math.pi]
)


def perron_interaction(matrix: Any) -> np.ndarray:
    """The Perron–Frobenius interaction ρ_PF = ρ(|G − diag G|·|diag G|⁻¹) (module docstring).

    Parameters
    ----------
    matrix : array_like, shape (..., n, n)
        Square plant matrices (responses or gains).

    Returns
    -------
    rho : ndarray, shape (...)
        [-]; below 1 the matrix is generalised diagonally dominant, and ρ_PF·|t| < 1 at
        every frequency keeps identical stable SISO loops of complementary sensitivity t
        stable together (module docstring).
    """
    g = np.abs(np.asarray(matrix))
    diag = np.diagonal(g, axis1=-2, axis2=-1)
    off = g * (1.0 - np.eye(g.shape[-1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = off / diag[..., None, :]
    if not np.all(np.isfinite(scaled)):
        return np.full(g.shape[:-2], np.inf) if g.ndim > 2 else np.array(np.inf)
    return np.max(np.abs(np.linalg.eigvals(scaled)), axis=-1)


def command_scale(config: Config) -> np.ndarray:
    """Scale c = (1, 1, 1, r_c, r_c, r_c) that makes forces and torques comparable.

    Parameters
    ----------
    config : Config
        The coil geometry (r_c is the coils' mean radius).

    Returns
    -------
    c : ndarray, shape (6,)
        1 for the forces, r_c [m] for the torques.
    """
    radius = 0.5 * (config.coils.r_inner + config.coils.r_outer)
    return np.array([1.0, 1.0, 1.0, radius, radius, radius])


def axis_interaction(response: Any, scale: Any) -> tuple[np.ndarray, np.ndarray]:
    """For each row i of plant responses, the largest cross-axis ratio |G_ij|·c_j / (|G_ii|·c_i).

    Parameters
    ----------
    response : array_like, shape (..., 6, 6)
        Plant responses (pose per commanded wrench).
    scale : array_like, shape (6,)
        `command_scale`.

    Returns
    -------
    ratios : ndarray, shape (..., 6)
        max over j ≠ i [-].
    partners : ndarray of int, shape (..., 6)
        The j of each maximum.
    """
    g = np.abs(np.asarray(response)) * np.asarray(scale, dtype=float)  # |G_ij|·c_j
    n = g.shape[-1]
    diag = np.diagonal(g, axis1=-2, axis2=-1)[..., :, None]  # |G_ii|·c_i
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(diag > 0, g / np.where(diag > 0, diag, 1.0), np.inf)
    ratio = np.where(np.eye(n, dtype=bool), -np.inf, ratio)
    return np.max(ratio, axis=-1), np.argmax(ratio, axis=-1)


def working_range_grid(config: Config, grid_points: int | None = None) -> np.ndarray:
    """Poses of the full factorial grid over ``config.working_range`` (corners included).

    Parameters
    ----------
    config : Config
        The working range.
    grid_points : int, optional
        Points per coordinate; ``config.working_range.grid_points`` if None.

    Returns
    -------
    poses : ndarray, shape (n⁶, 6)
        [m, rad].
    """
    wr = config.working_range
    n = wr.grid_points if grid_points is None else grid_points
    v.positive_int("grid_points", n, minimum=2)
    axes = [
        np.linspace(-wr.xy_max, wr.xy_max, n),
        np.linspace(-wr.xy_max, wr.xy_max, n),
        np.linspace(wr.gap_min, wr.gap_max, n),
        np.linspace(-wr.tilt_max, wr.tilt_max, n),
        np.linspace(-wr.tilt_max, wr.tilt_max, n),
        np.linspace(-wr.turn_max, wr.turn_max, n),
    ]
    return np.array(list(product(*axes)))


def default_pose_error(config: Config) -> np.ndarray:
    """δ, a worst-case error of the pose the allocation uses.

    The motion during one sample at the experiments' peak speeds (allocating with the
    previous sample's pose), T·(9.42 mm/s, 9.42 mm/s, 1.57 mm/s, 0, 0, 0.314 rad/s), plus
    three standard deviations of the sensor noise (``config.simulation.noise``).

    Parameters
    ----------
    config : Config
        Sample rate and sensor noise.

    Returns
    -------
    delta : ndarray, shape (6,)
        [m, rad].
    """
    noise = config.simulation.noise
    sigma = np.array([noise.position] * 3 + [noise.angle] * 3)
    return _PEAK_SPEEDS * config.actuation.sample_time + 3.0 * sigma


@dataclass(frozen=True, eq=False)
class SchemeCoupling:
    """Coupling measures of one allocation set-up, worst case over the grid (and ±δ)."""

    name: str
    """the set-up: ``"fixed"``, ``"tracking"`` or ``"tracking_mover_torques"``"""
    allocation_interaction: float
    """max ρ_PF(H) [-]"""
    allocation_gain_error: float
    """max |H_ii − 1| [-]"""
    stiffness_ratio: np.ndarray
    """(6,) max over the grid of |K_ii| / (θ_i·ω_c²) [-]"""
    plant_interaction_crossover: float
    """max ρ_PF(G(jω_c)) [-]"""
    plant_interaction_band: float
    """max ρ_PF(G(jω)) over ω ∈ [ω_c/10, 10·ω_c] [-]"""
    siso_gain_error: np.ndarray
    """(6,) max |G_ii(jω_c)·θ_i·(jω_c)² − 1| per axis [-]"""
    axis_interaction: np.ndarray
    """(6,) per axis, the worst off-diagonal/diagonal ratio of its row of G(jω_c) over the grid [-]"""
    axis_partner: tuple[str, ...]
    """(6,) the axis whose command gives `axis_interaction`"""
    axis_worst_pose: np.ndarray
    """(6, 6) per axis, the pose [m, rad] of `axis_interaction`"""
    hold_current_max: float
    """largest |I| of the currents that hold the weight at a grid pose [A]"""
    worst_pose: np.ndarray
    """pose (6,) [m, rad] of plant_interaction_crossover"""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe numbers."""
        return {
            "name": self.name,
            "allocation_interaction": float(self.allocation_interaction),
            "allocation_gain_error": float(self.allocation_gain_error),
            "stiffness_ratio": self.stiffness_ratio.tolist(),
            "plant_interaction_crossover": float(self.plant_interaction_crossover),
            "plant_interaction_band": float(self.plant_interaction_band),
            "siso_gain_error": self.siso_gain_error.tolist(),
            "axis_interaction": self.axis_interaction.tolist(),
            "axis_partner": list(self.axis_partner),
            "axis_worst_pose": self.axis_worst_pose.tolist(),
            "hold_current_max": float(self.hold_current_max),
            "worst_pose": self.worst_pose.tolist(),
        }


@dataclass(frozen=True, eq=False)
class CouplingResult:
    """How far the allocated plant is from six independent θ·s² axes (see module docstring)."""

    crossover_hz: float
    """ω_c / 2π [Hz]"""
    complementary_sensitivity_crossover: float
    """|t(jω_c)| = 1 / (2·sin(PM/2)) of the SISO loop at its crossover [-]"""
    pose_error: np.ndarray
    """δ (6,) used by the tracking set-ups [m, rad]"""
    command_scale: np.ndarray
    """c (6,) of the per-axis ratios (`command_scale`) [1 or m]"""
    n_poses: int
    """grid poses evaluated"""
    stiffness: np.ndarray
    """(6, 6) magnetic stiffness K = ∂(Γ(p)·I₀)/∂p at the nominal equilibrium [N/m, N/rad, N·m/m, N·m/rad]"""
    stiffness_ratio: np.ndarray
    """(6,) K_ii / (θ_i·ω_c²) at the nominal equilibrium (signed; < 0 restores) [-]"""
    theta: np.ndarray
    """(6,) θ of each axis: m, m, m, I_x, I_y, I_z [kg, kg·m²]"""
    schemes: dict[str, SchemeCoupling] = field(default_factory=dict)
    """the measures of each allocation set-up, by name"""

    def decentralized_margin(self, scheme: str = "tracking") -> float:
        """1 − ρ_PF(G(jω_c))·|t(jω_c)| of `scheme`: > 0 where the PF sufficient condition holds at ω_c."""
        v.one_of("scheme", scheme, tuple(self.schemes))
        return (
            1.0 - self.schemes[scheme].plant_interaction_crossover * self.complementary_sensitivity_crossover
        )

    def table(self, scheme: str = "tracking_mover_torques") -> list[dict[str, Any]]:
        """One row per axis for a report table (JSON-safe): θ, the nominal stiffness ratio, and
        for `scheme` the worst SISO gain error, the worst off-diagonal/diagonal ratio at ω_c
        and its partner axis, over the working-range grid."""
        v.one_of("scheme", scheme, tuple(self.schemes))
        s = self.schemes[scheme]
        return [
            {
                "axis": axis,
                "theta": float(self.theta[k]),
                "stiffness_ratio_nominal": float(self.stiffness_ratio[k]),
                "siso_gain_error": float(s.siso_gain_error[k]),
                "off_diagonal_ratio": float(s.axis_interaction[k]),
                "partner": s.axis_partner[k],
            }
            for k, axis in enumerate(AXES)
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe numbers."""
        return {
            "crossover_hz": float(self.crossover_hz),
            "complementary_sensitivity_crossover": float(self.complementary_sensitivity_crossover),
            "pose_error": self.pose_error.tolist(),
            "command_scale": self.command_scale.tolist(),
            "theta": self.theta.tolist(),
            "n_poses": int(self.n_poses),
            "stiffness": self.stiffness.tolist(),
            "stiffness_ratio": self.stiffness_ratio.tolist(),
            "schemes": {name: s.to_dict() for name, s in self.schemes.items()},
            "decentralized_margin": {name: self.decentralized_margin(name) for name in self.schemes},
        }


def _gamma_and_jacobian(gamma_fn: ca.Function, own_config: Config | None = None) -> ca.Function:
    """ "gamma_and_jacobian": pose → (Γ 6×8, ∂vec(Γ)/∂p 48×6), as compiled C when a compiler works.

    Γ is the expensive part of the analysis (a quadrature over every coil); compiling it with
    its Jacobian once (cached on disk by `mlrt_design._codegen`) makes the grid affordable.
    `own_config`: `gamma_fn` is that configuration's magnetic model, so the compiled object is
    found by its geometry (`magnetics.shipped.gamma_geometry_digest`) without generating its C
    again (about a second per analysis); another Γ is found by its generated source.
    """

    def build() -> ca.Function:
        pose = ca.MX.sym("pose", 6)
        gamma = gamma_fn(pose)
        return ca.Function(
            "gamma_and_jacobian",
            [pose],
            [gamma, ca.jacobian(ca.vec(gamma), pose)],
            ["pose"],
            ["gamma", "dgamma"],
        )

    if own_config is not None:
        key = gamma_geometry_digest(own_config)
        return _codegen.compiled_by_key("gamma_and_jacobian", key, build)[0]
    return _codegen.compiled(build())[0]


def _local_functions(config: Config, scheme: str, torque_frame: str, rotation: str) -> ca.Function:
    """The allocation loop with Γ replaced by its first-order Taylor model at the operating point.

    Inputs: "state" (12), "command" (6), "pose_error" δ (6), "pose" p (6) the expansion point,
    "gamma"/"dgamma" Γ(p) and ∂vec Γ/∂p of the plant, "gamma_a"/"dgamma_a" those of the
    allocation's Γ at p̂ (p + δ; p₀ for the fixed scheme). Outputs H, A, H_alloc as in
    `decoupling._allocated_wrench_map` and the Jacobians "A_x" (12×12), "B_w" (12×6) of ẋ.
    At state = (p, 0) every output equals that of `decoupling.decoupled_plant` with the full Γ
    (a Taylor model has the function's value and first derivatives at its expansion point).
    """
    state = ca.SX.sym("state", 12)
    command = ca.SX.sym("command", 6)
    delta = ca.SX.sym("pose_error", 6)
    p_lin = ca.SX.sym("pose", 6)
    g_p, g_a = ca.SX.sym("gamma", 6, N_PHASES), ca.SX.sym("gamma_a", 6, N_PHASES)
    dg_p, dg_a = ca.SX.sym("dgamma", 6 * N_PHASES, 6), ca.SX.sym("dgamma_a", 6 * N_PHASES, 6)

    def plant(pose):
        return g_p + ca.reshape(ca.mtimes(dg_p, pose - p_lin), 6, N_PHASES)

    def alloc(pose_hat):
        if scheme == "fixed":
            return g_a
        return g_a + ca.reshape(ca.mtimes(dg_a, pose_hat - (p_lin + delta)), 6, N_PHASES)

    h, a_alloc, h_alloc = _allocated_wrench_map(config, plant, alloc, scheme, torque_frame, state[0:6], delta)
    xdot = state_derivative(config.mass, state, ca.mtimes(h, command), rotation)
    return ca.Function(
        "allocation_loop_local",
        [state, command, delta, p_lin, g_p, dg_p, g_a, dg_a],
        [h, a_alloc, h_alloc, ca.jacobian(xdot, state), ca.jacobian(xdot, command)],
        ["state", "command", "pose_error", "pose", "gamma", "dgamma", "gamma_a", "dgamma_a"],
        ["H", "A", "H_alloc", "A_x", "B_w"],
    )


def _batched(fn: ca.Function, n: int, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate `fn` at n points; outputs as (n, rows, cols) arrays.

    Each arg is (n, k) for a column-vector input or (n, rows, cols) for a matrix input.
    """
    flat = []
    for arg in args:
        arr = np.asarray(arg, dtype=float)
        # horzcat of the n inputs: column-major blocks side by side
        flat.append(arr.T if arr.ndim == 2 else arr.transpose(1, 0, 2).reshape(arr.shape[1], -1))
    outs = fn.map(n)(*flat)
    outs = outs if isinstance(outs, tuple) else (outs,)
    result = []
    for k, out in enumerate(outs):
        rows, cols = fn.size_out(k)
        result.append(np.array(out, dtype=float).reshape(rows, n, cols).transpose(1, 0, 2))
    return result


def _frequency_response(a: np.ndarray, b: np.ndarray, omegas: np.ndarray) -> np.ndarray:
    """(P, F, 6, m) responses of the pose outputs of P systems at F frequencies [rad/s]."""
    eye = np.eye(a.shape[-1])
    s_minus_a = 1j * omegas[None, :, None, None] * eye - a[:, None, :, :]
    return np.linalg.solve(s_minus_a, np.broadcast_to(b[:, None], s_minus_a.shape[:2] + b.shape[1:]))[
        ..., :6, :
    ]


#: relative distance from the maximum within which `_first_near_max` takes values as tied [-]
TIE_RTOL = 1e-9


def _first_near_max(values: np.ndarray, axis: int | None = None) -> np.ndarray | int:
    """Index of the first value within `TIE_RTOL` of the maximum (along `axis`; flat when None).

    Poses related by the table's symmetry (x ↔ −x, ...) give the same interaction up to rounding,
    so which of them `np.argmax` calls the worst depends on the last bits of the arithmetic, which
    differ between CPUs' vector paths; taking the first of the tied ones makes the reported worst
    pose the same on every machine.
    """
    v = np.asarray(values, dtype=float)
    top = np.max(v, axis=axis, keepdims=axis is not None)
    return np.argmax(v >= top - TIE_RTOL * np.abs(top), axis=axis)


def coupling_analysis(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    true_wrench_matrix: ca.Function | np.ndarray | None = None,
    pose_error: Any = None,
    grid_points: int | None = None,
    rotation: RotationModel = "rigid",
) -> CouplingResult:
    """Coupling left after allocation over the working range (module docstring).

    Parameters
    ----------
    config : Config
        Geometry, mass properties, working range.
    wrench_matrix : casadi.Function or ndarray, optional
        The Γ(p) the allocation uses, as `resolve_wrench_matrix` accepts it; the magnetic
        model if None.
    true_wrench_matrix : casadi.Function or ndarray, optional
        The plant's Γ; the same as `wrench_matrix` if None (pass an imperfect one to see the
        coupling the model error causes).
    pose_error : array_like, shape (6,), optional
        δ of the tracking set-ups [m, rad]; `default_pose_error` if None.
    grid_points : int, optional
        Per coordinate; ``config.working_range.grid_points`` if None.
    rotation : {"rigid", "eq5"}, optional
        The rotational model (`rigid_body_function`).

    Returns
    -------
    result : CouplingResult
        Per allocation set-up, the worst case over the grid of the interaction measures [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 6–8.
    """
    alloc_gamma = resolve_wrench_matrix(config, wrench_matrix)
    plant_gamma = (
        alloc_gamma if true_wrench_matrix is None else resolve_wrench_matrix(config, true_wrench_matrix)
    )
    delta = default_pose_error(config) if pose_error is None else _pose_array(pose_error, "pose_error")
    poses = working_range_grid(config, grid_points)
    n = len(poses)
    theta = np.diag(inertia_matrix(config))
    omega_c = 2 * math.pi * config.pid.crossover_hz
    omegas = omega_c * np.logspace(-1, 1, 21)
    i_c = 10  # index of ω_c in `omegas`
    w_g = weight_wrench(config)
    scale = command_scale(config)
    states = np.hstack([poses, np.zeros((n, 6))])
    p_nom = nominal_pose(config)

    # Γ and its pose Jacobian where they are needed: the plant at the grid poses, the
    # allocation at p₀ (fixed) and at p ± δ (tracking); everything else is cheap SX.
    own = wrench_matrix is None
    alloc_eval = _gamma_and_jacobian(alloc_gamma, config if own else None)
    if alloc_gamma is plant_gamma:
        plant_eval = alloc_eval
    else:
        plant_eval = _gamma_and_jacobian(plant_gamma, config if true_wrench_matrix is None else None)
    g_plant = _batched(plant_eval, n, poses)
    g_alloc = {
        0.0: [np.broadcast_to(g, (n,) + g.shape[1:]) for g in _batched(alloc_eval, 1, p_nom[None])],
        1.0: _batched(alloc_eval, n, poses + delta),
        -1.0: _batched(alloc_eval, n, poses - delta),
    }

    schemes: dict[str, SchemeCoupling] = {}
    for name, scheme, frame in _SETUPS:
        local = _local_functions(config, scheme, frame, rotation)
        signs = (0.0,) if scheme == "fixed" else (1.0, -1.0)
        acc: dict[str, list[np.ndarray]] = {
            k: [] for k in ("alloc", "gain", "kappa", "pc", "pb", "siso", "axis", "partner", "hold")
        }
        for sign in signs:
            deltas = np.tile(sign * delta, (n, 1))
            gammas = (poses, *g_plant, *g_alloc[sign])
            h, alloc, h_alloc, _, _ = _batched(local, n, states, np.zeros((n, 6)), deltas, *gammas)
            command0 = np.linalg.solve(h, np.broadcast_to(w_g, (n, 6))[..., None])[..., 0]
            _, _, _, a, b = _batched(local, n, states, command0, deltas, *gammas)
            resp = _frequency_response(a, b, omegas)
            acc["alloc"].append(perron_interaction(h_alloc))
            acc["gain"].append(np.max(np.abs(np.diagonal(h_alloc, axis1=1, axis2=2) - 1.0), axis=1))
            acc["kappa"].append(np.abs(np.diagonal(a[:, 6:, :6], axis1=1, axis2=2)) / omega_c**2)
            interaction = perron_interaction(resp)
            acc["pc"].append(interaction[:, i_c])
            acc["pb"].append(np.max(interaction, axis=1))
            diag_c = np.diagonal(resp[:, i_c], axis1=1, axis2=2)
            acc["siso"].append(np.abs(diag_c * theta * (1j * omega_c) ** 2 - 1.0))
            ratio, partner = axis_interaction(resp[:, i_c], scale)
            acc["axis"].append(ratio)
            acc["partner"].append(partner)
            acc["hold"].append(np.max(np.abs(np.einsum("pij,pj->pi", alloc, command0)), axis=1))
        stacked = {k: np.concatenate(val) for k, val in acc.items()}
        worst = int(_first_near_max(stacked["pc"])) % n
        worst_axis = _first_near_max(stacked["axis"], axis=0)
        schemes[name] = SchemeCoupling(
            name=name,
            allocation_interaction=float(np.max(stacked["alloc"])),
            allocation_gain_error=float(np.max(stacked["gain"])),
            stiffness_ratio=np.max(stacked["kappa"], axis=0),
            plant_interaction_crossover=float(np.max(stacked["pc"])),
            plant_interaction_band=float(np.max(stacked["pb"])),
            siso_gain_error=np.max(stacked["siso"], axis=0),
            axis_interaction=np.max(stacked["axis"], axis=0),
            axis_partner=tuple(AXES[stacked["partner"][worst_axis[k], k]] for k in range(6)),
            axis_worst_pose=poses[worst_axis % n],
            hold_current_max=float(np.max(stacked["hold"])),
            worst_pose=poses[worst],
        )

    stiffness = magnetic_stiffness(config, plant_gamma)
    pm = math.radians(config.pid.phase_margin_deg)
    return CouplingResult(
        crossover_hz=config.pid.crossover_hz,
        complementary_sensitivity_crossover=1.0 / (2.0 * math.sin(pm / 2.0)),
        pose_error=delta,
        command_scale=scale,
        n_poses=n,
        stiffness=stiffness,
        stiffness_ratio=np.diag(stiffness) / (theta * omega_c**2),
        theta=theta,
        schemes=schemes,
    )
