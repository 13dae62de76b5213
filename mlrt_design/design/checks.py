"""The design checks of `mlrt-design check` (the CI gate) and their report.

Per axis: the tuned loop's phase margin within tolerance of its target; the sampled PID loop's
phase margin above its limit; the sampled PID loop and the sampled loop with the observer stable
(configured computation delay). The configured learning law (config.ilc.law) converges: for the
PD law (Eq. 18, with lead), ‖Q(1 − N_r·G_ILC)‖∞ below the limit for the continuous and the
sampled loop, with the observer in the loop (M4), over θ·(1 ± plant_range), over the whole plant
family (`design.family`: θ, one more sample of delay, with and without the observer), and the
lifted map's largest singular value; for the lifted laws (norm-optimal, constrained), the lifted
map's largest singular value over the plant family and the experiments' trial lengths
(`design.lifted_laws.lifted_law_norms`). Globally: the wrench map Γ of full rank 6 and well conditioned over
the working range (`mlrt_design.magnetics.gamma_conditioning`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.config.control import ObserverSettings
from mlrt_design.design import _tables
from mlrt_design.design.analysis import AxisDesign, design_axis, rescaled_design
from mlrt_design.design.gate import Check, below
from mlrt_design.design.laws import get_law
from mlrt_design.design.pid import axis_pid
from mlrt_design.dynamics import AXES, axis_inertia

__all__ = ["Check", "CheckReport", "run_checks", "design_all_axes", "json_safe"]


@dataclass(frozen=True)
class CheckReport:
    """Every check, the per-axis designs and the wrench-map conditioning."""

    checks: tuple[Check, ...]
    """every design condition, per axis and then for Γ"""
    axes: dict[str, AxisDesign]
    """the design of each axis, by name"""
    wrench_map: dict | None
    """the conditioning of Γ over the working range (``GammaConditioning.to_dict()``), or None"""
    config_digest: str
    """digest of the configuration checked"""
    notes: tuple[str, ...] = field(default=())
    """advisories that do not fail the gate"""

    @property
    def ok(self) -> bool:
        """Every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.passed)

    def to_dict(self) -> dict:
        """JSON-safe dict (non-finite numbers become None): ok, checks, axes, wrench_map, digest, notes."""
        return json_safe(
            {
                "ok": self.ok,
                "checks": [c.to_dict() for c in self.checks],
                "axes": {axis: d.to_dict() for axis, d in self.axes.items()},
                "wrench_map": self.wrench_map,
                "config_digest": self.config_digest,
                "notes": list(self.notes),
            }
        )

    def plot(self, axis: str = "z", kind: str = "bode", fig=None):
        """A figure of one axis's design (see `AxisDesign.plot`)."""
        return self.axes[axis].plot(kind=kind, fig=fig)

    def _repr_html_(self) -> str:
        return _tables.checks_html(self)

    def to_pandas(self):
        """One row per check, indexed by name: value, limit, passed, description (needs pandas)."""
        return _tables.checks_frame(self)


def design_all_axes(config: Config) -> dict[str, AxisDesign]:
    """`design_axis` for every axis, reusing the first axis's analysis where that is exact.

    Axes whose tuned gains are the θ-scaled gains of the first axis reuse its analysis
    (`rescaled_design`); the others are analysed afresh.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).

    Returns
    -------
    designs : dict of str to AxisDesign
        By axis name, in pose order (x, y, z, alpha, beta, gamma).
    """
    designs: dict[str, AxisDesign] = {}
    reference: AxisDesign | None = None
    for axis in AXES:
        if reference is not None:
            try:
                designs[axis] = rescaled_design(
                    reference, axis, float(axis_inertia(config, axis)), axis_pid(config, axis)
                )
                continue
            except ValueError:
                pass
        designs[axis] = design_axis(config, axis)
        reference = reference or designs[axis]
    return designs


def _axis_checks(config: Config, d: AxisDesign) -> list[Check]:
    return [*_pid_checks(config, d), *_ilc_checks(config, d)]


def _pid_checks(config: Config, d: AxisDesign) -> list[Check]:
    lim = config.checks
    a = d.axis
    target = config.pid.phase_margin_deg
    tol = lim.phase_margin_tolerance_deg
    pm = d.pid.tuned.phase_margin_deg
    return [
        Check(
            f"{a}.pid.phase_margin",
            bool(abs(pm - target) <= tol),
            float(pm),
            [target - tol, target + tol],
            f"phase margin [deg] of the {d.pid.tuned_for} PID loop (the one tuned) within ±{tol}° of the target",
            "in",
        ),
        Check(
            f"{a}.pid.sampled.phase_margin",
            bool(d.pid.sampled.stable and d.pid.sampled.phase_margin_deg >= lim.sampled_phase_margin_min_deg),
            float(d.pid.sampled.phase_margin_deg),
            float(lim.sampled_phase_margin_min_deg),
            f"phase margin [deg] of the sampled PID loop ({config.pid.discretization}, "
            f"{config.actuation.computation_delay_samples} samples delay) at least the limit",
            ">=",
        ),
        below(
            f"{a}.pid.sampled_stable",
            d.pid.sampled.pole_bound,
            1.0,
            "sampled PID loop stable: largest closed-loop |z|",
        ),
        below(
            f"{a}.dob.sampled_stable",
            d.dob.configured.sampled.pole_bound,
            1.0,
            "sampled loop with the disturbance observer stable: largest closed-loop |z|",
        ),
    ]


def _ilc_checks(config: Config, d: AxisDesign) -> list[Check]:
    """The configured law's convergence conditions (`design.laws`, the law's `checks`): PD (Eq. 18
    with lead) by the sampled ∞-norm, also over the plant family; the lifted laws by the lifted
    σ̄ over the family."""
    return [*get_law(config.ilc.law).checks(config, d), *_carried_checks(config, d)]


def _carried_checks(config: Config, d: AxisDesign) -> list[Check]:
    """Back-to-back trials converge: ρ of the map with the loop's state carried across the trial
    boundary (`design.carried`) below config.checks.ilc_norm_max, the worst over the nominal loops
    with and without the observer, and per trial length; its worst-case transient growth below
    config.checks.ilc_transient_growth_max."""
    if not d.ilc.carried:
        return []
    a = d.axis
    ilc_max = config.checks.ilc_norm_max
    worst = d.ilc.carried_worst

    def text(c):
        return (
            f"{c.loop}, {c.trial} N = {c.samples}; transient growth max_k ‖A_c^k‖ = {c.transient_growth:.4g}"
            f"{'' if c.exact else ' or more'} after {c.transient_trial} trial(s)"
        )

    out = [
        below(
            f"{a}.ilc.carried.spectral_radius",
            worst.spectral_radius,
            ilc_max,
            "spectral radius of the trial-to-trial map of back-to-back trials (the loop's state carried "
            f"across the trial boundary), the worst over the loops and trial lengths; worst: {text(worst)}",
        )
    ]
    growth = max(d.ilc.carried, key=lambda x: x.transient_growth)
    check = below(
        f"{a}.ilc.carried.transient_growth",
        growth.transient_growth,
        config.checks.ilc_transient_growth_max,
        "worst-case transient growth max_k ‖A_c^k‖ of the back-to-back trial map (how much larger "
        "the feed-forward and the carried state get before they shrink), the worst over the loops "
        f"and trial lengths; worst: {text(growth)}",
    )
    if not growth.exact:
        # a lower bound (‖A_c^k‖ ≥ 1 for every k computed) proves nothing below the limit
        check = dataclasses.replace(check, passed=False)
    out.append(check)
    for trial in dict.fromkeys(c.trial for c in d.ilc.carried):
        c = max((x for x in d.ilc.carried if x.trial == trial), key=lambda x: x.spectral_radius)
        out.append(
            below(
                f"{a}.ilc.carried.spectral_radius.{trial}",
                c.spectral_radius,
                ilc_max,
                f"spectral radius of the back-to-back trial map over one {trial} trial; worst: {text(c)}",
            )
        )
    return out


def _wrench_map_checks(config: Config) -> tuple[list[Check], dict | None, list[str]]:
    lim = config.checks
    try:
        from mlrt_design.magnetics import gamma_conditioning
    except ImportError as exc:
        note = f"wrench map not checked: mlrt_design.magnetics.gamma_conditioning unavailable ({exc})"
        return (
            [
                Check(
                    "wrench_map.rank",
                    False,
                    None,
                    6,
                    "Γ full rank 6 over the working range (" + note + ")",
                    ">=",
                )
            ],
            None,
            [note],
        )
    result = gamma_conditioning(config)
    data = result.to_dict()
    rank = int(result.rank)
    cond = float(_condition_number(result))
    checks = [
        Check("wrench_map.rank", bool(rank >= 6), rank, 6, "smallest rank of Γ over the working range", ">="),
        below(
            "wrench_map.condition_number",
            cond,
            lim.condition_number_max,
            "largest condition number of Γ over the working range",
        ),
    ]
    return checks, data, []


def _condition_number(result) -> float:
    for name in ("max_condition_number", "condition_number", "cond_max", "cond"):
        if hasattr(result, name):
            return float(getattr(result, name))
    raise AttributeError("gamma_conditioning result has no condition-number attribute")


def _advisories(config: Config, designs: dict) -> list[str]:
    """Findings that do not fail the gate (it holds the design conditions: stability, margin
    targets, convergence, rank) but that a reader of the numbers must see."""
    ms_max = config.observer.max_sensitivity
    over = [a for a in AXES if designs[a].dob.configured.sampled.sensitivity_peak > ms_max]
    if not over:
        return []
    d = designs[over[0]].dob.configured
    sigma = config.observer.sigma
    # the embedded default σ is the publication's (Sect. 3, σ = 1000)
    whose = "the publication's value" if sigma == ObserverSettings().sigma else "the configured value"
    return [
        f"advisory: the sampled observer loop's sensitivity peak Ms = {d.sampled.sensitivity_peak:.2f} "
        f"(gain margin {d.sampled.gain_margin_upper_db:.1f} dB) exceeds observer.max_sensitivity = {ms_max:g} "
        f"on axes {', '.join(over)}; σ ≤ {d.max_sigma_ms:.0f} rad/s would keep Ms ≤ {ms_max:g} "
        f"(σ = {sigma:g} rad/s is {whose}; observer.lowpass_hz > 0 also lowers Ms, and "
        f"`mlrt-design tune` designs σ for it)"
    ]


def run_checks(config: Config) -> CheckReport:
    """Design every axis and evaluate every design condition: the ``mlrt-design check`` gate.

    Per axis: the tuned loop's phase margin within tolerance of its target; the sampled PID
    loop's phase margin at least its limit; the sampled loops with and without the observer
    stable; the ILC convergence norms below their limit. Globally: Γ of full rank 6 and well
    conditioned over the working range.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
        The limits are ``config.checks``.

    Returns
    -------
    report : CheckReport
        Every `Check` (value, limit, passed), the per-axis designs, the conditioning of Γ and
        advisory notes.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Theorem 1 (ILC convergence, Eq. 19–25) and Eq. 6 (Γ).
    """
    designs = design_all_axes(config)
    checks: list[Check] = []
    for axis in AXES:
        checks.extend(_axis_checks(config, designs[axis]))
    wrench, data, notes = _wrench_map_checks(config)
    checks.extend(wrench)
    notes = [*notes, *_advisories(config, designs)]
    return CheckReport(tuple(checks), designs, data, config.digest(), tuple(notes))
