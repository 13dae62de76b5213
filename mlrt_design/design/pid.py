"""PID with filtered derivative: the tuner and its discretisation (publication Sect. 3, PID term).

C(s) = kp + ki/s + kd·s/(tf·s + 1).

Tuning rule (the two free parameters). Crossover ω_c and phase margin φ_m fix the complex
value of C at ω_c, two real equations that are *linear* in (kp, ki, kd) once tf is fixed.
The remaining two degrees of freedom are chosen as

1. tf: the derivative-filter pole 1/tf sits `filter_ratio` (default 10) times above the
   crossover — the classical loop-shaping rule "filter one decade above crossover", which costs
   atan(1/10) ≈ 5.7° of lead at ω_c and bounds the controller's high-frequency (noise) gain
   kp + kd/tf;
2. ki: the largest integral gain (the most low-frequency load-disturbance rejection: the
   integrated error after a load step is 1/ki) for which the loop is stable, ω_c remains the
   only gain crossover and the sensitivity and complementary-sensitivity peaks stay below
   Ms_max and Mt_max (default 1.4 each: Åström & Hägglund's M-constrained integral gain
   optimisation, MIGO). With the two equality constraints eliminated this is a one-dimensional
   problem in ki whose feasible set is an interval [0, ki*] (the peaks grow monotonically
   with ki); it is solved by bracketing and bisection rather than with a convex-concave
   solver, which would add nothing for one variable. Ms and Mt are the peaks over a 4000-point
   log grid to 1000·ω_c (Nyquist when sampled), certified ∞-norms (`hinf`, to 1e-10 relative),
   so the bounds hold to that tolerance, not to the grid's.

The same construction tunes the sampled loop (plant held by ZOH, controller discretised by
the chosen method, n samples of computation delay): the discretised controller is linear in
(kp, ki, kd) for every method offered, so the crossover/phase-margin equations stay linear.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config, PidSettings
from mlrt_design.design._freq import ss_response
from mlrt_design.design.sampling import measurement_lag, sampled_plant
from mlrt_design.design.sampling import siso_plant as _plant_ss
from mlrt_design.dynamics import AXES, axis_inertia
from mlrt_design.errors import MlrtInputError

__all__ = [
    "PidGains",
    "tune_pid",
    "axis_pid",
    "discrete_pid",
    "pid_statespace",
    "sampled_plant",
    "DISCRETIZATIONS",
]

#: discretisation name (config.pid.discretization) → scipy/python-control method
DISCRETIZATIONS: dict[str, str] = {
    "zoh": "zoh",
    "tustin": "tustin",
    "forward-euler": "euler",
    "backward-euler": "backward_diff",
}


@dataclass(frozen=True)
class PidGains:
    """Gains of C(s) = kp + ki/s + kd·s/(tf·s + 1).

    kp [N/m or N·m/rad], ki [N/(m·s) or N·m/(rad·s)], kd [N·s/m or N·m·s/rad],
    tf derivative-filter time constant [s] (> 0).
    """

    kp: float
    """proportional gain [N/m or N·m/rad]"""
    ki: float
    """integral gain [N/(m·s) or N·m/(rad·s)]"""
    kd: float
    """derivative gain [N·s/m or N·m·s/rad]"""
    tf: float
    """derivative-filter time constant [s] (> 0)"""

    def __post_init__(self):
        for name in ("kp", "ki", "kd"):
            v.finite(f"gains.{name}", getattr(self, name))
        v.positive("gains.tf", self.tf)

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dict of the four gains (SI)."""
        return {k: float(x) for k, x in asdict(self).items()}

    def scaled(self, factor: float) -> PidGains:
        """The gains kp, ki, kd multiplied by `factor` (tf unchanged)."""
        return PidGains(self.kp * factor, self.ki * factor, self.kd * factor, self.tf)

    def transfer_function(self) -> ct.TransferFunction:
        """C(s) as a python-control transfer function (input e = r − y, output u)."""
        kp, ki, kd, tf = self.kp, self.ki, self.kd, self.tf
        num = [kp * tf + kd, kp + ki * tf, ki]
        return ct.tf(num, [tf, 1.0, 0.0], name="pid", inputs="e", outputs="u")

    def statespace(self) -> ct.StateSpace:
        """C(s) in state space (states: integral of e, derivative-filter state)."""
        return pid_statespace(self)


def _basis_matrices(tf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, Cb, Db) of the continuous PID whose 3 outputs are the P, I and D parts for unit gains.

    States: x_i (integral of e) and x_f (filter, x_f' = (e − x_f)/tf); the D part is (e − x_f)/tf.
    """
    a = np.array([[0.0, 0.0], [0.0, -1.0 / tf]])
    b = np.array([[1.0], [1.0 / tf]])
    cb = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0 / tf]])
    db = np.array([[1.0], [0.0], [1.0 / tf]])
    return a, b, cb, db


def pid_statespace(gains: PidGains) -> ct.StateSpace:
    """Continuous C(s) = kp + ki/s + kd·s/(tf·s + 1) in state space.

    Parameters
    ----------
    gains : PidGains
        kp, ki, kd and the derivative-filter time constant tf [s].

    Returns
    -------
    pid : control.StateSpace
        Input e = r − y [m or rad], output u [N or N·m]; states x_i = ∫e dt and the filter
        state x_f (x_f' = (e − x_f)/tf).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3 (the PID term).
    """
    a, b, cb, db = _basis_matrices(gains.tf)
    g = np.array([[gains.kp, gains.ki, gains.kd]])
    return ct.ss(a, b, g @ cb, g @ db, name="pid", inputs="e", outputs="u", states=["x_i", "x_f"])


@functools.lru_cache(maxsize=64)
def _discrete_basis(tf: float, sample_time: float, method: str) -> ct.StateSpace:
    """The 3-output (P, I, D parts) basis system, discretised; any controller is gains · outputs.

    Every method offered maps C, D linearly (A, B depend on tf only), so the discretised PID
    is exactly the gain-weighted sum of these outputs — the same as `discrete_pid`.
    """
    a, b, cb, db = _basis_matrices(tf)
    basis = ct.ss(a, b, cb, db)
    return ct.sample_system(basis, sample_time, DISCRETIZATIONS[method])


def discrete_pid(gains: PidGains, sample_time: float, method: str = "zoh") -> ct.StateSpace:
    """The PID discretised at `sample_time`; input e[k] = r − y, output u_PID[k].

    Parameters
    ----------
    gains : PidGains
        Continuous gains kp, ki, kd and filter time constant tf [s].
    sample_time : float
        Sample time T [s].
    method : {"zoh", "tustin", "forward-euler", "backward-euler"}
        ``"zoh"``: ``ct.sample_system(C, T, "zoh")``, exact for an error held over each
        sample: x_i[k+1] = x_i[k] + T·e[k] (no feedthrough of e[k] into the integral),
        x_f[k+1] = a·x_f[k] + (1 − a)·e[k] with a = exp(−T/tf), u = kp·e + ki·x_i +
        kd·(e − x_f)/tf. ``"tustin"``: s ← (2/T)(z − 1)/(z + 1), no prewarping.
        ``"forward-euler"``: s ← (z − 1)/T (the filter is unstable if tf < T/2).
        ``"backward-euler"``: s ← (z − 1)/(z·T). The configuration's choice is
        ``config.pid.discretization``.

    Returns
    -------
    pid : control.StateSpace
        Discrete, dt = `sample_time`, 2 states (x_i, x_f); input e [m or rad], output u
        [N or N·m].

    Raises
    ------
    MlrtInputError
        If `sample_time` is not positive or `method` is not one of the four.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3 (the PID term; the publication discretises by zero-order hold).
    """
    v.positive("sample_time", sample_time)
    v.one_of("pid.discretization", method, tuple(DISCRETIZATIONS))
    basis = _discrete_basis(gains.tf, sample_time, method)
    g = np.array([[gains.kp, gains.ki, gains.kd]])
    return ct.ss(
        basis.A,
        basis.B,
        g @ basis.C,
        g @ basis.D,
        sample_time,
        name="pid_d",
        inputs="e",
        outputs="u",
        states=["x_i", "x_f"],
    )


# -- the tuner ----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Loop:
    """Numbers of one plant–controller structure the tuner needs (continuous or sampled)."""

    plant: ct.StateSpace  # continuous plant, or ZOH plant with delay (discrete)
    basis: ct.StateSpace  # 3-output PID basis, continuous or discretised
    dt: float  # 0 for continuous

    def responses(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plant response (nw,) and basis responses (3, nw) at w [rad/s]."""
        return ss_response(self.plant, w), np.array([ss_response(self.basis, w, output=i) for i in range(3)])

    def closed_loop_poles(self, g: np.ndarray) -> np.ndarray:
        """Poles of the unity negative-feedback loop with controller gains g = (kp, ki, kd)."""
        p, bs = self.plant, self.basis
        g = np.reshape(g, (1, 3))
        cc = g @ bs.C
        dc = g @ bs.D  # (1, 1)
        # plant strictly proper (D = 0) for every loop built here
        a = np.block([[p.A - p.B @ dc @ p.C, p.B @ cc], [-bs.B @ p.C, bs.A]])
        return np.linalg.eigvals(a)

    def stable(self, g: np.ndarray) -> bool:
        poles = self.closed_loop_poles(g)
        if self.dt == 0:
            return bool(np.all(poles.real < 0))
        return bool(np.all(np.abs(poles) < 1))


def _build_loop(
    plant, tf: float, sample_time: float | None, method: str, delay_samples: int, lag: float = 0.0
) -> _Loop:
    a, b, cb, db = _basis_matrices(tf)
    if sample_time is None:
        return _Loop(_plant_ss(plant), ct.ss(a, b, cb, db), 0.0)
    return _Loop(
        sampled_plant(plant, sample_time, delay_samples, lag),
        _discrete_basis(tf, sample_time, method),
        sample_time,
    )


#: relative tolerance of the tuner's certified Ms and Mt (`hinf`): the bounds hold to it
PEAK_RTOL = 1e-10


def _peaks(loop: _Loop, g: np.ndarray, w: np.ndarray, pr: np.ndarray, br: np.ndarray, stable: bool = True):
    """(Ms, Mt, number of gain crossovers): Ms = ‖1/(1 + L)‖∞, Mt = ‖L/(1 + L)‖∞, exact to
    `PEAK_RTOL` (the certified ∞-norm of `hinf`, from the grid w's values) when the loop is
    stable; otherwise the grid's local maxima refined (`hinf.peak_gain`) over the band of w."""
    from mlrt_design.design.hinf import _hinf, peak_gain

    lw = (g[0] * br[0] + g[1] * br[1] + g[2] * br[2]) * pr
    s_mag, t_mag = 1.0 / np.abs(1.0 + lw), np.abs(lw / (1.0 + lw))
    crossings = int(np.count_nonzero(np.diff(np.sign(np.abs(lw) - 1.0))))
    if stable:
        # L = P·C in series, x = (x_P, x_C); P strictly proper: S = (A − BC, B, −C, 1), T = (A − BC, B, C, 0)
        p, bs = loop.plant, loop.basis
        gg = np.reshape(g, (1, 3))
        cc, dc = gg @ bs.C, gg @ bs.D
        n_p = p.A.shape[0]
        a = np.block([[p.A, p.B @ cc], [np.zeros((bs.A.shape[0], n_p)), bs.A]])
        b = np.vstack([p.B @ dc, bs.B])
        c = np.hstack([p.C, np.zeros((1, bs.A.shape[0]))])
        a_cl = a - b @ c
        ms = _hinf(a_cl, b, -c, np.ones((1, 1)), loop.dt, w=w, values=s_mag, rtol=PEAK_RTOL).value
        mt = _hinf(a_cl, b, c, np.zeros((1, 1)), loop.dt, w=w, values=t_mag, rtol=PEAK_RTOL).value
        return ms, mt, crossings

    def loop_at(x):
        pw, bw = loop.responses(np.asarray(x, dtype=float))
        return (g[0] * bw[0] + g[1] * bw[1] + g[2] * bw[2]) * pw

    def t_at(x):
        lx = loop_at(x)
        return np.abs(lx / (1.0 + lx))

    ms = peak_gain(lambda x: 1.0 / np.abs(1.0 + loop_at(x)), w, values=s_mag).value
    mt = peak_gain(t_at, w, values=t_mag).value
    return ms, mt, crossings


def tune_pid(
    plant,
    crossover_hz: float,
    phase_margin_deg: float,
    *,
    filter_ratio: float = 10.0,
    max_sensitivity: float = 1.4,
    max_complementary_sensitivity: float = 1.4,
    sample_time: float | None = None,
    discretization: str = "zoh",
    delay_samples: int = 0,
    lag: float = 0.0,
) -> PidGains:
    """Tune C(s) for a gain crossover and a phase margin, with the largest integral gain.

    The targets are met exactly (to rounding) by solving the two linear crossover equations
    for kp and kd; tf = 1/(filter_ratio·ω_c); ki is the largest value that keeps the loop
    stable, ω_c its single gain crossover and the sensitivity peaks within the bounds (the
    module docstring says why).

    Parameters
    ----------
    plant : control.LTI or array_like
        Continuous SISO plant G(s), force [N] or torque [N·m] to position [m] or angle [rad].
    crossover_hz : float
        Gain-crossover target [Hz].
    phase_margin_deg : float
        Phase-margin target [deg], in (0, 90).
    filter_ratio : float, optional
        Derivative-filter pole 1/tf over ω_c [-].
    max_sensitivity, max_complementary_sensitivity : float, optional
        Bounds on the peaks Ms and Mt [-] (> 1) under which ki is maximised.
    sample_time : float, optional
        Sample time [s]. When given, the *sampled* loop meets the targets instead: the plant
        held by ZOH, the controller discretised by `discretization`, `delay_samples` samples
        of computation delay, the output measured `lag` [s] before the sample
        (`sampled_plant`).
    discretization : str, optional
        Method of `discrete_pid` for the sampled loop.
    delay_samples : int, optional
        Computation delay [samples] of the sampled loop.
    lag : float, optional
        Measurement lag [s] of the sampled loop.

    Returns
    -------
    gains : PidGains
        kp [N/m or N·m/rad], ki [N/(m·s) or N·m/(rad·s)], kd [N·s/m or N·m·s/rad], tf [s].

    Raises
    ------
    MlrtInputError
        If a target or bound is out of range, the crossover is above the Nyquist frequency,
        or no filtered PID meets the targets within the bounds (even with ki = 0).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3 (PID tuned for 68.5° of phase margin at 21 Hz).
    .. [2] K. J. Åström, T. Hägglund, Advanced PID Control, ISA (2006), Sect. 7 (MIGO).
    """
    v.positive("crossover_hz", crossover_hz)
    v.in_range("phase_margin_deg", phase_margin_deg, 0.0, 90.0, closed=False)
    v.positive("filter_ratio", filter_ratio)
    v.in_range("max_sensitivity", max_sensitivity, 1.0, np.inf, closed=False)
    v.in_range("max_complementary_sensitivity", max_complementary_sensitivity, 1.0, np.inf, closed=False)
    wc = 2.0 * np.pi * crossover_hz
    if sample_time is not None and wc * sample_time >= np.pi:
        raise MlrtInputError(
            f"`crossover_hz` must be below the Nyquist frequency {0.5 / sample_time:g} Hz; got {crossover_hz}"
        )
    tf = 1.0 / (filter_ratio * wc)
    loop = _build_loop(plant, tf, sample_time, discretization, delay_samples, lag)

    p_c, b_c = loop.responses(np.array([wc]))
    target = -np.exp(1j * np.deg2rad(phase_margin_deg)) / p_c[0]  # C(jω_c) giving L = 1∠(φ_m − 180°)
    bp, bi, bd = b_c[:, 0]
    lhs = np.array([[bp.real, bd.real], [bp.imag, bd.imag]])

    def gains_for(ki: float) -> np.ndarray:
        rhs = np.array([(target - ki * bi).real, (target - ki * bi).imag])
        kp, kd = np.linalg.solve(lhs, rhs)
        return np.array([kp, ki, kd])

    w_hi = 1e3 * wc if sample_time is None else np.pi / sample_time * (1 - 1e-9)
    w = np.geomspace(wc * 1e-3, w_hi, 4000)
    pr, br = loop.responses(w)

    def feasible(ki: float) -> bool:
        g = gains_for(ki)
        if g[0] <= 0 or g[2] < 0 or not loop.stable(g):
            return False
        ms, mt, crossings = _peaks(loop, g, w, pr, br)
        return ms <= max_sensitivity and mt <= max_complementary_sensitivity and crossings == 1

    # ki = 0 leaves the integrator mode at s = 0 (z = 1): start from a negligible ki instead
    ki_tiny = 1e-9 * gains_for(0.0)[0] * wc
    if not feasible(ki_tiny):
        g0 = gains_for(0.0)
        ms, mt, _ = _peaks(loop, g0, w, pr, br, stable=False)
        raise MlrtInputError(
            f"`pid` targets ({crossover_hz} Hz, {phase_margin_deg}°) cannot be met by a filtered PID "
            f"within Ms ≤ {max_sensitivity}, Mt ≤ {max_complementary_sensitivity} even with ki = 0 "
            f"(kp = {g0[0]:.4g}, kd = {g0[2]:.4g}, Ms = {ms:.3f}, Mt = {mt:.3f}); "
            "lower the phase margin or raise the bounds"
        )
    # ki scale: the value putting the integral corner ki/kp at ω_c
    lo, hi = ki_tiny, gains_for(0.0)[0] * wc * 1e-3
    while feasible(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 1e6 * gains_for(0.0)[0] * wc:  # pragma: no cover - a bound that never binds
            raise MlrtInputError("`pid` tuning: the integral gain is unbounded for this plant")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-7 * hi:
            break
    kp, ki, kd = gains_for(lo)
    return PidGains(float(kp), float(ki), float(kd), float(tf))


def _unit_pid(config: Config) -> PidGains:
    """The config's PID for the unit plant 1/s² (θ = 1): every axis's gains are these times θ.

    Cached on what the tuning reads (the [pid] section and, when tuned for the sampled loop, the
    sample time, delay and median-filter lag), so that configurations differing elsewhere (a
    calibration's noise, latency or disturbances) share one tuning."""
    pid = config.pid
    if pid.tune_for != "sampled":
        return _unit_pid_for(pid, None, 0, 0.0)
    actuation = config.actuation
    return _unit_pid_for(
        pid, actuation.sample_time, actuation.computation_delay_samples, measurement_lag(config)
    )


@functools.lru_cache(maxsize=16)
def _unit_pid_for(pid: PidSettings, sample_time: float | None, delay_samples: int, lag: float) -> PidGains:
    return tune_pid(
        ct.tf([1.0], [1.0, 0.0, 0.0]),
        pid.crossover_hz,
        pid.phase_margin_deg,
        filter_ratio=pid.filter_ratio,
        max_sensitivity=pid.max_sensitivity,
        max_complementary_sensitivity=pid.max_complementary_sensitivity,
        sample_time=sample_time,
        discretization=pid.discretization,
        delay_samples=delay_samples,
        lag=lag,
    )


def axis_pid(config: Config, axis: str) -> PidGains:
    """The tuned PID of one axis for the configuration's targets (``config.pid``), cached.

    The plant is ``axis_plant(config, axis)`` = 1/(θ·s²). The loop C·G, hence every
    constraint of the tuner, is unchanged when C is multiplied by θ and G divided by it, so
    the gains are θ times those of the unit plant 1/s², tuned once (equal to tuning each axis
    directly; tested).

    Parameters
    ----------
    config : Config
        Tuning targets (``config.pid``), θ (``config.mass``), sample rate, delay and median
        filter (for ``config.pid.tune_for = "sampled"``).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    gains : PidGains
        kp [N/m or N·m/rad], ki [N/(m·s) or N·m/(rad·s)], kd [N·s/m or N·m·s/rad], tf [s].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 7–8 (the per-axis plant θ·Ẍ = u + f_d).
    """
    v.one_of("axis", axis, AXES)
    return _unit_pid(config).scaled(float(axis_inertia(config, axis)))
