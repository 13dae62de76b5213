"""The key numbers of the design results, as rows for their notebook tables and frames.

Each function takes a result object (duck-typed, so this module imports no result class and
every result module can import it) and returns what `mlrt_design._display` renders.
"""

from __future__ import annotations

from mlrt_design._display import html_table, key_numbers_html, records_frame, require_pandas
from mlrt_design.dynamics.axes import AXIS_UNITS

__all__ = [
    "axis_units",
    "pid_html",
    "pid_frame",
    "dob_html",
    "dob_frame",
    "ilc_html",
    "ilc_frame",
    "axis_design_html",
    "sweep_records",
    "sweep_html",
    "checks_html",
    "checks_frame",
]


def axis_units(axis: str) -> dict[str, str]:
    """Units of an axis's position, generalised force and PID gains (m/N or rad/N·m axes)."""
    q = AXIS_UNITS.get(axis, "m")
    f = "N" if q == "m" else "N·m"
    return {
        "position": q,
        "force": f,
        "inertia": "kg" if q == "m" else "kg·m²",
        "kp": f"{f}/{q}",
        "ki": f"{f}/({q}·s)",
        "kd": f"{f}·s/{q}",
    }


def _margin_rows(m, label: str) -> list[tuple[str, object, str]]:
    return [
        (f"{label} crossover", m.crossover_hz, "Hz"),
        (f"{label} phase margin", m.phase_margin_deg, "deg"),
        (f"{label} upper gain margin", m.gain_margin_upper_db, "dB"),
        (f"{label} sensitivity peak Ms", m.sensitivity_peak, "-"),
        (f"{label} closed loop stable", bool(m.stable), ""),
    ]


def _gain_rows(gains, axis: str) -> list[tuple[str, object, str]]:
    u = axis_units(axis)
    return [
        ("kp", gains.kp, u["kp"]),
        ("ki", gains.ki, u["ki"]),
        ("kd", gains.kd, u["kd"]),
        ("derivative filter tf", gains.tf, "s"),
    ]


def pid_html(pid) -> str:
    """Key numbers of a `PidAnalysis`: gains, continuous and sampled margins, overshoot."""
    rows = [
        *_gain_rows(pid.gains, pid.axis),
        *_margin_rows(pid.continuous, "continuous"),
        *_margin_rows(pid.sampled, f"sampled ({pid.discretization}, delay {pid.delay_samples})"),
        ("step overshoot, continuous", pid.overshoot_pct, "%"),
        ("step overshoot, sampled", pid.sampled_overshoot_pct, "%"),
    ]
    return key_numbers_html(f"PID loop of axis {pid.axis} (tuned: {pid.tuned_for})", rows)


def pid_frame(pid):
    """`PidAnalysis.method_table` as a DataFrame indexed by method (continuous first)."""
    return records_frame(pid.method_table(), index="method")


def dob_html(dob, rejection_hz) -> str:
    """Key numbers of a `DobAnalysis`: σ, bandwidth, sampled margins, σ limits, rejection
    (`rejection_hz`: the frequencies [Hz] of its `rejection_ratio`)."""
    c = dob.configured
    rows = [
        ("observer gain σ", dob.sigma, "rad/s"),
        ("estimate bandwidth", dob.bandwidth_hz, "Hz"),
        ("low-pass on the estimate", c.lowpass_hz if c.lowpass_hz > 0 else "none", "Hz"),
        *_margin_rows(c.sampled, "sampled"),
        (f"largest σ for PM ≥ {dob.min_phase_margin_deg:g}°", c.max_sigma, "rad/s"),
        (f"largest σ for Ms ≤ {dob.max_sensitivity:g}", c.max_sigma_ms, "rad/s"),
        ("largest σ, one sample more delay", c.max_sigma_one_delay, "rad/s"),
        ("rejection better than PID alone below", dob.improvement_below_hz, "Hz"),
        *(
            (f"|T_dy| with DOB / PID alone at {f:g} Hz", r, "-")
            for f, r in zip(rejection_hz, c.rejection_ratio, strict=True)
        ),
        ("peak noise → input gain", c.noise_to_input_peak, axis_units(dob.axis)["kp"]),
    ]
    return key_numbers_html(f"Disturbance observer of axis {dob.axis}", rows)


def dob_frame(dob):
    """The observer's sampled frequency responses, one row per frequency [Hz]."""
    pd = require_pandas()
    u = axis_units(dob.axis)

    frame = pd.DataFrame(
        {
            "frequency_hz": dob.frequencies_hz,
            f"rejection_pid [{u['position']}/{u['force']}]": dob.rejection_pid,
            f"rejection_dob [{u['position']}/{u['force']}]": dob.rejection_dob,
            f"noise_to_input_pid [{u['kp']}]": dob.noise_pid,
            f"noise_to_input_dob [{u['kp']}]": dob.noise_dob,
        }
    )
    return frame.set_index("frequency_hz")


def ilc_html(ilc) -> str:
    """Key numbers of an `IlcAnalysis`: the convergence norms (Theorem 1) and the predicted error."""
    rows = [
        ("filtering", ilc.filtering, ""),
        ("‖Q(1 − N_r·G_ILC)‖∞, continuous", ilc.continuous.norm, "-"),
        ("‖Q(1 − N_r·G_ILC)‖∞, sampled", ilc.sampled.norm, "-"),
        ("‖Q(1 − N_r·G_ILC)‖∞, sampled with DOB (M4)", ilc.sampled_with_dob.norm, "-"),
        ("… its peak at", ilc.sampled_with_dob.peak_hz, "Hz"),
        *((f"lifted σ̄, {x.trial} trial (N = {x.samples})", x.norm, "-") for x in ilc.lifted),
        ("worst over the plant family", max(ilc.family_continuous + ilc.family_sampled), "-"),
        (
            f"predicted |e_k/e_0| at {ilc.trial_frequency_hz:g} Hz after {ilc.trials - 1} updates",
            ilc.predicted_ratio[-1],
            "-",
        ),
    ]
    return key_numbers_html(f"ILC convergence of axis {ilc.axis}", rows)


def ilc_frame(ilc):
    """The learning factor |Q(1 − N_r·G_ILC)| against frequency [Hz], one row per frequency."""
    pd = require_pandas()

    frame = pd.DataFrame(
        {
            "frequency_hz": ilc.frequencies_hz,
            "continuous": ilc.factor_continuous,
            "sampled": ilc.factor_sampled,
            "sampled_with_dob": ilc.factor_sampled_dob,
        }
    )
    return frame.set_index("frequency_hz")


def axis_design_html(design) -> str:
    """Key numbers of an `AxisDesign`: θ, gains, the tuned margin, observer and ILC in one table."""
    u = axis_units(design.axis)
    p, d, i = design.pid, design.dob, design.ilc
    rows = [
        ("θ (mass or moment of inertia)", design.theta, u["inertia"]),
        *_gain_rows(p.gains, design.axis),
        ("crossover (continuous)", p.continuous.crossover_hz, "Hz"),
        ("phase margin (continuous)", p.continuous.phase_margin_deg, "deg"),
        (f"phase margin (sampled, {p.discretization})", p.sampled.phase_margin_deg, "deg"),
        ("observer gain σ", d.sigma, "rad/s"),
        ("sampled loop with DOB stable", bool(d.sampled_stable), ""),
        ("sampled loop with DOB: Ms", d.configured.sampled.sensitivity_peak, "-"),
        ("ILC ‖·‖∞, sampled with DOB", i.sampled_with_dob.norm, "-"),
        ("ILC lifted σ̄ (worst trial)", i.lifted_norm, "-"),
    ]
    return key_numbers_html(f"Design of axis {design.axis}", rows)


def sweep_records(sweep) -> list[dict]:
    """One dict per σ of a `SigmaSweep` (σ [rad/s], PM [deg], Ms [-], stable) at both delays."""
    return [
        {
            "sigma": float(sweep.sigma[k]),
            "phase_margin_deg": float(sweep.phase_margin_deg[k]),
            "sensitivity_peak": float(sweep.sensitivity_peak[k]),
            "stable": bool(sweep.stable[k]),
            "phase_margin_deg_delay_1": float(sweep.phase_margin_deg_delay_1[k]),
            "sensitivity_peak_delay_1": float(sweep.sensitivity_peak_delay_1[k]),
            "stable_delay_1": bool(sweep.stable_delay_1[k]),
        }
        for k in range(len(sweep.sigma))
    ]


def sweep_html(sweep) -> str:
    """A `SigmaSweep` as a table, one row per σ."""
    header = (
        "σ [rad/s]",
        "PM [deg]",
        "Ms [-]",
        "stable",
        "PM, +1 delay [deg]",
        "Ms, +1 delay [-]",
        "stable, +1 delay",
    )
    return html_table(
        header,
        (tuple(r.values()) for r in sweep_records(sweep)),
        caption="Sampled loop with the observer against σ (configured delay, and one sample more)",
    )


def _check_record(c) -> dict:
    return {
        "name": c.name,
        "value": c.value,
        "limit": c.limit,
        "passed": bool(c.passed),
        "description": c.description,
    }


def checks_html(report) -> str:
    """A `CheckReport` as a table: one row per check (name, value, limit, passed)."""
    failed = len(report.failed)
    caption = (
        f"Design checks: all {len(report.checks)} passed"
        if not failed
        else f"Design checks: {failed} of {len(report.checks)} failed"
    )
    rows = ((c.name, c.value, c.limit, bool(c.passed), c.description) for c in report.checks)
    return html_table(
        ("check", "value", "limit", "passed", "condition"), rows, caption=caption, notes=report.notes
    )


def checks_frame(report):
    """A `CheckReport` as a DataFrame indexed by check name (value, limit, passed, description)."""
    return records_frame([_check_record(c) for c in report.checks], index="name")
