"""The design conditions of one built table under the nominal design's controller.

The controller (PID gains, observer, ILC law) is the one designed on the nominal model, as it
would be in practice; the table is a sample (`table.TableSample`). Per axis the sampled loops
are those of `design.loops.loop_parts` with the nominal gains and observer, the plant's θ
scaled by ``theta_scale`` = θ_true/(θ_nominal·g) — g the axis's loop-gain factor, the diagonal
of Γ_true·Γ_model⁺ (the allocation inverts the model, the table realises the truth) at the
pose where it is furthest from 1 — and the sample's computation latency added to the
measurement lag (for a SISO LTI loop a delay in front of the plant and one behind it give the
same loop; the observer sees the command it computed). Globally: Γ_true's rank and condition
number at the study's poses, and the phase currents the true table needs to carry its weight.

The plant-gain check: the ILC design holds for θ·(1 ± ilc.plant_range) (its family check), so a
table whose effective θ_true/(θ·g) leaves that band is outside what the design covers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from mlrt_design.config import Config
from mlrt_design.design import learning_factor_parts, markov_parameters, ss_response
from mlrt_design.design.convergence import eq18_trial_operator
from mlrt_design.design.ilc import trial_lengths
from mlrt_design.design.loops import closed_loop, loop_gain, loop_parts, measurement_lag
from mlrt_design.design.margins import frequency_grid, phase_margin_fast
from mlrt_design.dynamics import AXES
from mlrt_design.magnetics.conditioning import RANK_RTOL, wrench_scaling

__all__ = [
    "Limits",
    "NominalModel",
    "axis_conditions",
    "design_conditions",
    "gamma_conditions",
    "lifted_norm_from",
]

#: Γ-row (F_x, F_y, F_z, T_x, T_y, T_z) of each axis, in pose order
_ROW = {axis: i for i, axis in enumerate(AXES)}


@dataclass(frozen=True)
class Limits:
    """The limits the checks use (from ``config.checks`` and ``config.actuation``)."""

    sampled_phase_margin_min_deg: float
    ilc_norm_max: float
    condition_number_max: float
    current_limit: float
    gain_error_max: float

    @classmethod
    def from_config(cls, config: Config) -> Limits:
        c = config.checks
        return cls(
            float(c.sampled_phase_margin_min_deg),
            float(c.ilc_norm_max),
            float(c.condition_number_max),
            float(config.actuation.current_limit),
            float(config.ilc.plant_range),
        )


@dataclass(frozen=True)
class NominalModel:
    """What every sample shares: the nominal configuration and Γ_model at the study's poses.

    Attributes
    ----------
    config : Config
        The nominal configuration.
    poses : numpy.ndarray
        Measured poses (what the allocation evaluates Γ_model at), shape (N, 6) [m, rad]; the
        first is the nominal levitation pose.
    gamma_model : numpy.ndarray
        Γ_model at the poses, shape (N, 6, 8) [N/A, N·m/A].
    gamma_model_pinv : numpy.ndarray
        Its pseudoinverses, shape (N, 8, 6).
    torque_radius : float
        r of the wrench scaling (`magnetics.wrench_scaling`: torques divided by it) [m].
    basis : magnetics.perturbation.GammaBasis or None
        The basis at the poses; None: Γ_true by the field model.
    lifted_start : dict or None
        Trial length [samples] → right singular vector of the nominal loop's lifted map.
    """

    config: Config
    poses: np.ndarray
    gamma_model: np.ndarray
    gamma_model_pinv: np.ndarray
    torque_radius: float
    basis: object = None
    lifted_start: dict | None = None


def _pole_bound(loop) -> float:
    """Largest closed-loop |z| of the unity negative feedback of a strictly proper sampled L."""
    return float(np.max(np.abs(np.linalg.eigvals(loop.A - loop.B @ loop.C))))


def lifted_norm_from(
    config: Config, h: np.ndarray, start: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """σ̄ of the lifted map of Markov parameters `h`, and its right singular vector.

    Without `start`: ARPACK (`scipy.sparse.linalg.svds`, as the design check). With `start` (the
    nominal table's right singular vector): Golub–Kahan–Lanczos bidiagonalisation from it, with
    full reorthogonalisation, until the bidiagonal's largest singular value (a lower bound that
    converges to σ̄ from below, fast for a table near the nominal one) changes by less than 1e-10
    relative in a step (at most 80 steps); tested against ARPACK to 1e-8.
    """
    op = eq18_trial_operator(config, h)
    matvec, rmatvec = op.matvec, op.rmatvec
    n = h.size
    if start is None:
        _, s, vt = spla.svds(op, k=1, which="LM", v0=np.ones(n) / np.sqrt(n), tol=1e-10)
        return float(s[0]), vt[0]
    steps = 80
    v_basis = np.zeros((steps + 1, n))
    u_basis = np.zeros((steps, n))
    alpha, beta = np.zeros(steps), np.zeros(steps)
    v_basis[0] = np.asarray(start, dtype=float) / np.linalg.norm(start)
    sigma, vec = 0.0, v_basis[0]
    for j in range(steps):
        u = matvec(v_basis[j]) - (beta[j - 1] * u_basis[j - 1] if j else 0.0)
        u -= u_basis[:j].T @ (u_basis[:j] @ u)
        alpha[j] = np.linalg.norm(u)
        u_basis[j] = u / alpha[j]
        w = rmatvec(u_basis[j]) - alpha[j] * v_basis[j]
        w -= v_basis[: j + 1].T @ (v_basis[: j + 1] @ w)
        beta[j] = np.linalg.norm(w)
        b = np.diag(alpha[: j + 1]) + np.diag(beta[:j], 1)
        _, sv, right = np.linalg.svd(b)
        new = float(sv[0])
        done = new - sigma <= 1e-10 * new or beta[j] <= 1e-14 * new
        sigma, vec = new, right[0] @ v_basis[: j + 1]
        if done:
            break
        v_basis[j + 1] = w / beta[j]
    return sigma, vec


def _ilc_grid(config: Config, n: int = 600) -> np.ndarray:
    ts = config.actuation.sample_time
    return np.geomspace(1e-2, 0.5 / ts * (1 - 1e-9), n)


def axis_conditions(
    config: Config,
    axis: str,
    *,
    theta_scale: float,
    extra_lag: float,
    lifted: bool = True,
    lifted_start: dict[int, np.ndarray] | None = None,
) -> dict[str, float]:
    """Sampled-loop conditions of one axis: the nominal controller on a plant of θ·theta_scale.

    Parameters
    ----------
    config : Config
        The nominal configuration (the controller is designed from it, unchanged).
    axis : str
        One of x, y, z, alpha, beta, gamma.
    theta_scale : float
        θ_true/θ_nominal of the effective plant [-] (loop-gain factor included).
    extra_lag : float
        Computation latency added to the median filter's measurement lag [s].
    lifted : bool
        Also the lifted norm.
    lifted_start : dict, optional
        Trial length → the nominal loop's right singular vector (`NominalModel.lifted_start`):
        the start of a power iteration (milliseconds) instead of ARPACK (~0.1 s).

    Returns
    -------
    dict
        ``pid_pm`` [deg], ``pid_pole`` and ``dob_pole`` (largest closed-loop |z|), ``ilc_norm``
        and ``ilc_norm_dob`` (‖Q(1 − N_r·G_ILC)‖∞ on a 600-point grid to Nyquist, sampled PID
        loop and with the observer, Theorem 1), and with `lifted` ``ilc_lifted``: the largest
        singular value of the lifted map of the sampled PID loop, the worst over the
        experiments' trial lengths (`design.ilc.trial_lengths`), as the design check has it.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 7–8, 17, Theorem 1.
    """
    lag = measurement_lag(config) + float(extra_lag)
    pid = loop_parts(config, axis, sampled=True, theta_scale=theta_scale, lag=lag)
    dob = dataclasses.replace(pid, observer=loop_parts(config, axis, sampled=True, observer=True).observer)
    l_pid = loop_gain(pid)
    w = frequency_grid(pid.dt, n=400)
    pm, _ = phase_margin_fast(l_pid, w)
    pid_pole, dob_pole = _pole_bound(l_pid), _pole_bound(loop_gain(dob))
    f = _ilc_grid(config)
    wf = 2.0 * np.pi * f
    norms = []
    closed = [closed_loop(parts) for parts in (pid, dob)]
    for cl in closed:
        nr = ss_response(cl, wf)
        norms.append(float(np.max(np.abs(learning_factor_parts(config, f, nr, sampled=True)[2]))))
    out = {
        "pid_pm": float(pm),
        "pid_pole": float(pid_pole),
        "dob_pole": float(dob_pole),
        "ilc_norm": norms[0],
        "ilc_norm_dob": norms[1],
    }
    if lifted:
        # an unstable loop has no lifted steady state worth a norm: it fails the stability checks
        stable = pid_pole < 1.0
        lengths = sorted(set(trial_lengths(config).values()))
        if stable:
            # the shorter trials' Markov parameters are the first ones of the longest
            h = markov_parameters(closed[0], lengths[-1])
            start = lifted_start or {}
            out["ilc_lifted"] = max(lifted_norm_from(config, h[:n], start.get(n))[0] for n in lengths)
        else:
            out["ilc_lifted"] = np.inf
    return out


def gamma_conditions(model: NominalModel, gamma_true: np.ndarray, weight: float) -> dict[str, object]:
    """Rank, condition number and mismatch of Γ_true at the study's poses; levitation currents.

    Parameters
    ----------
    model : NominalModel
        Γ_model and its pseudoinverse at the measured poses.
    gamma_true : ndarray, shape (N, 6, 8)
        Γ_true at the true poses (measured pose + the gap offset) [N/A, N·m/A].
    weight : float
        The true mover's weight m·g [N].

    Returns
    -------
    dict
        ``rank`` (smallest numerical rank), ``condition_number`` (largest κ of the scaled Γ, as
        `magnetics.gamma_conditioning`), ``gain`` (6, N) the diagonal of Γ_true·Γ_model⁺ per axis
        and pose, ``coupling`` the largest off-diagonal |entry| of the scaled mismatch,
        ``current`` the largest |phase current| [A] of I = Γ_true⁺·(0, 0, m·g, 0, 0, 0) over the poses.
    """
    s = wrench_scaling(model.torque_radius)
    sv = np.linalg.svd(s @ gamma_true, compute_uv=False)
    ranks = np.sum(sv > RANK_RTOL * sv[:, :1], axis=1)
    kappa = np.where(ranks == 6, sv[:, 0] / np.maximum(sv[:, -1], 1e-300), np.inf)
    mismatch = gamma_true @ model.gamma_model_pinv  # (N, 6, 6)
    gain = np.diagonal(mismatch, axis1=1, axis2=2).T  # (6, N)
    scaled = s @ mismatch @ np.linalg.inv(s)
    off = scaled - np.eye(6) * np.diagonal(scaled, axis1=1, axis2=2)[:, None, :]
    wrench = np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0])
    currents = np.linalg.pinv(gamma_true) @ wrench  # (N, 8), minimum norm
    return {
        "rank": int(ranks.min()),
        "condition_number": float(kappa.max()),
        "gain": gain,
        "coupling": float(np.max(np.abs(off))),
        "current": float(np.max(np.abs(currents))),
    }


def design_conditions(
    model: NominalModel, sample, gamma_true: np.ndarray, *, lifted: bool = True
) -> dict[str, object]:
    """Every design condition of the built table `sample`: metrics ``m.*`` and checks ``pass.*``.

    Parameters
    ----------
    model : NominalModel
        The nominal configuration and Γ_model at the study's poses.
    sample : TableSample
        The table (mass properties, latency; its Γ_true is `gamma_true`).
    gamma_true : ndarray, shape (N, 6, 8)
        Γ_true at the true poses [N/A, N·m/A].
    lifted : bool
        Also the lifted ILC norm per axis (``m.<axis>.ilc_lifted``, ``pass.<axis>.ilc.lifted_norm``).

    Returns
    -------
    dict
        Flat row: per axis ``m.<axis>.theta_scale``, ``.gain_error``, ``.pid_pm`` [deg],
        ``.pid_pole``, ``.dob_pole``, ``.ilc_norm``, ``.ilc_norm_dob``; ``m.wrench_map.rank``,
        ``m.wrench_map.condition_number``, ``m.wrench_map.coupling``, ``m.levitation_current`` [A]; and the
        checks ``pass.<axis>.pid.sampled.phase_margin``, ``.pid.sampled_stable``,
        ``.dob.sampled_stable``, ``.ilc.sampled.convergence_norm``,
        ``.ilc.sampled_with_dob.convergence_norm``, ``.gain_error``, ``pass.wrench_map.rank``,
        ``pass.wrench_map.condition_number``, ``pass.levitation_current``.
    """
    config = model.config
    lim = Limits.from_config(config)
    mass, inertia = sample.true_mass(config)
    g = gamma_conditions(model, gamma_true, mass * config.mass.gravity)
    nominal = (config.mass.mass,) * 3 + (config.mass.inertia_x, config.mass.inertia_y, config.mass.inertia_z)
    true = (mass,) * 3 + tuple(inertia)
    row: dict[str, object] = {}
    memo: dict[float, dict[str, float]] = {}
    for axis in AXES:
        i = _ROW[axis]
        gains = g["gain"][i]
        worst = float(gains[np.argmax(np.abs(np.log(gains)))])
        scale = true[i] / nominal[i] / worst
        # axes whose loops are scale-identical (equal θ_true/θ_nom and gain) share one evaluation
        key = round(scale, 12)
        if key not in memo:
            memo[key] = axis_conditions(
                config,
                axis,
                theta_scale=scale,
                extra_lag=sample.latency,
                lifted=lifted,
                lifted_start=model.lifted_start,
            )
        c = memo[key]
        gain_error = float(np.max(np.abs(gains - 1.0)))
        row[f"m.{axis}.theta_scale"] = scale
        row[f"m.{axis}.gain_error"] = gain_error
        for name, value in c.items():
            row[f"m.{axis}.{name}"] = value
        row[f"pass.{axis}.pid.sampled.phase_margin"] = bool(
            c["pid_pole"] < 1.0 and c["pid_pm"] >= lim.sampled_phase_margin_min_deg
        )
        row[f"pass.{axis}.pid.sampled_stable"] = bool(c["pid_pole"] < 1.0)
        row[f"pass.{axis}.dob.sampled_stable"] = bool(c["dob_pole"] < 1.0)
        row[f"pass.{axis}.ilc.sampled.convergence_norm"] = bool(c["ilc_norm"] < lim.ilc_norm_max)
        row[f"pass.{axis}.ilc.sampled_with_dob.convergence_norm"] = bool(c["ilc_norm_dob"] < lim.ilc_norm_max)
        if lifted:
            row[f"pass.{axis}.ilc.lifted_norm"] = bool(c["ilc_lifted"] < lim.ilc_norm_max)
        row[f"pass.{axis}.gain_error"] = bool(abs(scale - 1.0) <= lim.gain_error_max)
    row["m.wrench_map.rank"] = g["rank"]
    row["m.wrench_map.condition_number"] = g["condition_number"]
    row["m.wrench_map.coupling"] = g["coupling"]
    row["m.levitation_current"] = g["current"]
    row["pass.wrench_map.rank"] = bool(g["rank"] >= 6)
    row["pass.wrench_map.condition_number"] = bool(g["condition_number"] < lim.condition_number_max)
    row["pass.levitation_current"] = bool(g["current"] <= lim.current_limit)
    return row
