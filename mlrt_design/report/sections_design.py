"""The design sections: PID loops, disturbance observer, ILC convergence (per-axis analyses of
`design.run_checks`, drawn once per group of identical loops)."""

from __future__ import annotations

import math

from mlrt_design.design.dob import REJECTION_FREQUENCIES_HZ, SIGMA_SEARCH_MAX
from mlrt_design.report.document import Prose, Quantity, Section, Table, Text, Values
from mlrt_design.report.groups import dob_groups
from mlrt_design.report.labels import AXIS_LABELS, axes_label, axis_units

__all__ = ["pid_section", "dob_section", "ilc_section"]

_MARGIN_HEAD = (
    "f_c [Hz]",
    "PM [°]",
    "GM up [dB]",
    "GM low [dB]",
    "delay margin [ms]",
    "Ms",
    "Mt",
    "BW [Hz]",
    "overshoot [%]",
)


_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def _power_text(x: float, unit: str) -> str:
    """An exact power of ten as "10⁶ unit"; any other number as a `Quantity` shows it."""
    exponent = round(math.log10(x)) if x > 0 else 0
    if x > 0 and x == 10.0**exponent:
        return f"10{str(exponent).translate(_SUPERSCRIPT)} {unit}"
    return str(Quantity(x, unit))


def _ms(seconds: float) -> Quantity:
    """A time [s] shown in ms (∞ stays ∞)."""
    return Quantity(seconds * 1e3 if math.isfinite(seconds) else seconds)


def _margin_cells(m, overshoot) -> tuple[Quantity, ...]:
    return (
        Quantity(m.crossover_hz),
        Quantity(m.phase_margin_deg),
        Quantity(m.gain_margin_upper_db),
        Quantity(m.gain_margin_lower_db),
        _ms(m.delay_margin_s),
        Quantity(m.sensitivity_peak),
        Quantity(m.complementary_peak),
        Quantity(m.bandwidth_hz),
        Quantity(overshoot),
    )


def pid_section(data, figures: dict, groups: list[list[str]]) -> Section:
    """Tuning, gains, margins (continuous, sampled, +1 delay), discretisation methods, figures."""
    designs = data.checks.axes
    cfg = data.config
    act = cfg.actuation
    sec = Section("PID loops", "pid")
    sec.add(
        Prose(
            "pid",
            {
                "pm": Quantity(cfg.pid.phase_margin_deg, "°"),
                "fc": Quantity(cfg.pid.crossover_hz, "Hz"),
                "tune_for": cfg.pid.tune_for,
                "ms_max": Quantity(cfg.pid.max_sensitivity),
                "mt_max": Quantity(cfg.pid.max_complementary_sensitivity),
                "filter_ratio": Quantity(cfg.pid.filter_ratio),
                "discretization": cfg.pid.discretization,
                "rate": Quantity(act.sample_rate, "Hz"),
                "delay": act.computation_delay_samples,
            },
        )
    )
    rows = []
    for axis, d in designs.items():
        pos, force, inertia = axis_units(axis)
        g = d.pid.gains
        rows.append(
            (
                Text(AXIS_LABELS[axis]),
                Quantity(d.theta, inertia),
                Quantity(g.kp, f"{force}/{pos}"),
                Quantity(g.ki, f"{force}/({pos}·s)"),
                Quantity(g.kd, f"{force}·s/{pos}"),
                Quantity(g.tf * 1e3, "ms"),
            )
        )
    sec.add(Table(("axis", "θ", "K_p", "K_i", "K_d", "T_f"), tuple(rows), caption="PID gains per axis (SI)."))
    rows, status = [], []
    for group in groups:
        d = designs[group[0]]
        for label, m, ov in (
            ("continuous", d.pid.continuous, d.pid.overshoot_pct),
            ("sampled", d.pid.sampled, d.pid.sampled_overshoot_pct),
            ("sampled, +1 sample delay", d.pid.sampled_one_delay, None),
        ):
            rows.append((Text(axes_label(group)), Text(label), *_margin_cells(m, ov)))
            status.append(bool(m.stable))
    sec.add(
        Table(
            ("axes", "loop", *_MARGIN_HEAD),
            tuple(rows),
            caption="Margins of the loop broken at the plant input (axes listed together have the same "
            "normalised loop, so the same margins); a row is green when the closed loop is stable. GM up ∞: "
            "the phase never crosses −180° above the crossover; GM low: the gain reduction that destabilises "
            "the loop; overshoot of the step response to a reference step.",
            status=tuple(status),
        )
    )
    for group in groups:
        table = designs[group[0]].pid.method_table()
        rows = tuple(
            (
                Text(r["method"] + (" (configured)" if r["method"] == cfg.pid.discretization else "")),
                Quantity(r["crossover_hz"]),
                Quantity(r["phase_margin_deg"]),
                Quantity(r["gain_margin_upper_db"]),
                Quantity(r["gain_margin_lower_db"]),
                Quantity(r["sensitivity_peak"]),
                Quantity(r["complementary_peak"]),
                _ms(r["delay_margin_s"]),
                Quantity(r["overshoot_pct"]),
            )
            for r in table
        )
        sec.add(
            Table(
                ("loop", *_MARGIN_HEAD[:4], "Ms", "Mt", "delay margin [ms]", "overshoot [%]"),
                rows,
                caption=Prose(
                    "caption_methods",
                    {
                        "axes": axes_label(group),
                        "rate": Quantity(act.sample_rate, "Hz"),
                        "delay": act.computation_delay_samples,
                    },
                ),
                status=tuple(bool(r["stable"]) for r in table),
            )
        )
    for group in groups:
        for kind in ("bode", "nyquist", "sensitivity"):
            sec.add(figures.get(f"{kind}_{group[0]}"))
    return sec


def dob_section(data, figures: dict, groups: list[list[str]]) -> Section:
    """Observer bandwidth, sampled stability and σ limits, rejection and noise, low-pass study."""
    designs = data.checks.axes
    first = next(iter(designs.values())).dob
    conf = first.configured
    sec = Section("Disturbance observer", "dob")
    sec.add(
        Prose(
            "dob",
            {
                "sigma": Quantity(first.sigma, "rad/s"),
                "bandwidth": Quantity(first.bandwidth_hz, "Hz"),
                "velocity_filter": Quantity(first.velocity_filter_hz, "Hz"),
                "effective_bandwidth": Quantity(conf.effective_bandwidth_hz, "Hz"),
                "effective_bandwidth_continuous": Quantity(conf.effective_bandwidth_continuous_hz, "Hz"),
                "pm_min": Quantity(first.min_phase_margin_deg, "°"),
                "ms_max": Quantity(first.max_sensitivity),
                "sigma_search_max": _power_text(SIGMA_SEARCH_MAX, "rad/s"),
            },
        )
    )
    for label, limit, bound in (
        (f"PM ≥ {Quantity(first.min_phase_margin_deg, '°')}", conf.max_sigma, "phase-margin"),
        (f"Ms ≤ {Quantity(first.max_sensitivity)}", conf.max_sigma_ms, "sensitivity"),
    ):
        if first.sigma > limit:
            sec.add(
                Prose(
                    "dob_sigma_note",
                    {
                        "sigma": Quantity(first.sigma, "rad/s"),
                        "label": label,
                        "limit": Quantity(limit, "rad/s"),
                        "axis": AXIS_LABELS[first.axis],
                        "ms": Quantity(conf.sampled.sensitivity_peak, digits=3),
                        "pm": Quantity(conf.sampled.phase_margin_deg, "°", 3),
                        "bound": bound,
                    },
                )
            )
    rows, status = [], []
    for axis, d in designs.items():
        v = d.dob.configured
        rows.append(
            (
                Text(AXIS_LABELS[axis]),
                Quantity(v.sampled.pole_bound),
                Quantity(v.sampled.phase_margin_deg),
                Quantity(v.sampled.sensitivity_peak),
                Quantity(v.sampled_one_delay.phase_margin_deg),
                Quantity(v.sampled_one_delay.sensitivity_peak),
                Quantity(v.max_sigma),
                Quantity(v.max_sigma_one_delay),
                Quantity(v.max_sigma_ms),
                Quantity(v.max_sigma_ms_one_delay),
            )
        )
        status.append(bool(v.sampled.stable))
    sec.add(
        Table(
            (
                "axis",
                "max |z| closed loop",
                "PM [°]",
                "Ms",
                "PM, +1 delay [°]",
                "Ms, +1 delay",
                f"σ limit PM ≥ {Quantity(first.min_phase_margin_deg, '°')} [rad/s]",
                "… +1 delay",
                f"σ limit Ms ≤ {Quantity(first.max_sensitivity)} [rad/s]",
                "… +1 delay",
            ),
            tuple(rows),
            caption="Stability of the sampled loop with the observer; green: stable (all closed-loop |z| < 1).",
            status=tuple(status),
        )
    )
    rows = []
    for axis, d in designs.items():
        v = d.dob.configured
        rows.append(
            (
                Text(AXIS_LABELS[axis]),
                *(Quantity(float(r), digits=3) for r in v.rejection_ratio),
                Quantity(d.dob.improvement_below_hz),
                Values(
                    (Quantity(v.noise_to_input_peak), Quantity(v.noise_to_input_peak_hz, "Hz", 3)), sep=" at "
                ),
                Quantity(float(d.dob.noise_pid.max())),
            )
        )
    sec.add(
        Table(
            (
                "axis",
                *(f"rejection ratio at {Quantity(f, 'Hz')}" for f in REJECTION_FREQUENCIES_HZ),
                "better than PID alone below [Hz]",
                "noise → input peak, with DOB",
                "noise → input peak, PID alone",
            ),
            tuple(rows),
            caption="Rejection ratio: |disturbance → position| with the observer over PID alone (< 1: the "
            "observer helps). Noise → input: the gain from sensor noise to the commanded force or torque "
            "[N/m or N·m/rad], the price of the observer's bandwidth.",
        )
    )
    study = first.lowpass_study
    sec.add(
        Prose(
            "dob_lowpass",
            {
                "lowpass": Quantity(study.lowpass_hz, "Hz"),
                "bandwidth": Quantity(study.bandwidth_hz, "Hz"),
                "pm": Quantity(study.sampled.phase_margin_deg, "°"),
                "pm_one_delay": Quantity(study.sampled_one_delay.phase_margin_deg, "°"),
                "ms": Quantity(study.sampled.sensitivity_peak),
                "sigma_ms": Quantity(study.max_sigma_ms, "rad/s"),
                "noise": Quantity(study.noise_to_input_peak),
                "noise_without": Quantity(first.configured.noise_to_input_peak),
                "axis": AXIS_LABELS[first.axis],
            },
        )
    )
    for group in dob_groups(designs):
        sec.add(figures.get(f"dob_{group[0]}"))
    sec.add(figures.get("sigma_sweep"))
    return sec


def _norm_at(result) -> Values:
    return Values(
        (Quantity(result.norm, digits=4, fixed=True), Quantity(result.peak_hz, "Hz", 3)), sep=" at "
    )


def ilc_section(data, figures: dict, groups: list[list[str]]) -> Section:
    """Theorem 1's condition per axis: continuous, sampled, with the observer, lifted, plant family."""
    designs = data.checks.axes
    cfg = data.config
    limit = cfg.checks.ilc_norm_max
    first = next(iter(designs.values())).ilc
    sec = Section("ILC convergence", "ilc")
    sec.add(
        Prose(
            "ilc",
            {
                "lifted": [(x.trial, Quantity(x.period_s, "s"), x.samples) for x in first.lifted],
                "filtering": cfg.ilc.filtering,
                "plant_range": Quantity(cfg.ilc.plant_range),
            },
        )
    )
    rows, status = [], []
    for axis, d in designs.items():
        i = d.ilc
        family = max(i.family_continuous + i.family_sampled)
        carried = i.carried_worst
        values = (i.continuous.norm, i.sampled.norm, i.sampled_with_dob.norm, i.lifted_norm, family)
        if carried is not None:
            values = (*values, carried.spectral_radius)
        rows.append(
            (
                Text(AXIS_LABELS[axis]),
                _norm_at(i.continuous),
                _norm_at(i.sampled),
                _norm_at(i.sampled_with_dob),
                Values(tuple(Quantity(x.norm, digits=4, fixed=True) for x in i.lifted), sep=" / "),
                Values(
                    tuple(
                        Quantity(
                            max(c.spectral_radius for c in i.carried if c.trial == x.trial),
                            digits=4,
                            fixed=True,
                        )
                        for x in i.lifted
                    ),
                    sep=" / ",
                )
                if i.carried
                else Text("—"),
                Quantity(
                    max((c.transient_growth for c in i.carried), default=float("nan")), digits=4, fixed=True
                ),
                Quantity(family, digits=4, fixed=True),
                Quantity(i.predicted_ratio[-1], digits=4, fixed=True),
            )
        )
        status.append(all(v < limit for v in values))
    sec.add(
        Table(
            (
                "axis",
                "continuous ‖·‖∞ (peak)",
                "sampled ‖·‖∞ (peak)",
                "sampled + DOB ‖·‖∞ (peak)",
                "lifted σ̄ (" + " / ".join(x.trial for x in first.lifted) + ")",
                "back-to-back ρ (" + " / ".join(x.trial for x in first.lifted) + ")",
                "back-to-back max_k ‖A_c^k‖",
                "plant family max",
                f"predicted e/e_0 after {first.trials} trials",
            ),
            tuple(rows),
            caption=f"ILC convergence per axis; green: every norm and the back-to-back spectral radius below "
            f"{Quantity(limit)}. Back-to-back: the trial-to-trial map with the loop's state carried across the "
            "trial boundary, worst of the loops with and without the observer; its transient growth is stated, "
            "not gated. The predicted ratio is at the trial frequency 1/period.",
            status=tuple(status),
        )
    )
    for group in groups:
        sec.add(figures.get(f"learning_{group[0]}"))
    return sec
