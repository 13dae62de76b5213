"""The stability report's content: a `Document` built from the collected result objects.

Order (the order an engineer reads it): the design checks; the configuration and its
assumptions; the magnetic model (geometry, force constants, Γ conditioning, coupling); the PID
loops; the disturbance observer; the ILC convergence; the experiments; provenance. Every number
is read from a result object; nothing here computes physics.
"""

from __future__ import annotations

import io
import math

from mlrt_design.config.experiments import TRIAL_PERIODS
from mlrt_design.report.document import Document, Figure, Paragraph, Preformatted, Section, Table

__all__ = ["build_document", "png", "AXIS_LABELS"]

AXIS_LABELS = {"x": "x", "y": "y", "z": "z", "alpha": "α", "beta": "β", "gamma": "γ"}
#: figure resolution [dpi]: sharp at the report's width, a few tens of kB per figure
DPI = 90


def png(fig) -> bytes:
    """A matplotlib Figure as PNG bytes (no metadata, so the bytes depend only on the drawing)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def fmt(x, digits: int = 4) -> str:
    """A number for a table cell: 4 significant digits, ∞, — for missing."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if math.isnan(x):
            return "—"
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        return f"{x:.{digits}g}".replace("-", "−")
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, int):
        return str(x).replace("-", "−")
    return str(x)


def _axes_label(group: list[str]) -> str:
    return ", ".join(AXIS_LABELS[a] for a in group)


def _units(axis: str) -> tuple[str, str]:
    """(position unit, force unit) of an axis."""
    return ("m", "N") if axis in ("x", "y", "z") else ("rad", "N·m")


# -- 1. design checks ---------------------------------------------------------------------------


def limit_text(check) -> str:
    """The check's limit with its sense: "low – high", "≥ x" (margins, rank) or "< x" (norms, |z|)."""
    limit = check.limit
    if isinstance(limit, (list, tuple)) and len(limit) == 2:
        return f"{fmt(limit[0])} – {fmt(limit[1])}"
    lower = check.name.endswith(("rank", "phase_margin")) or "at least" in check.description
    return ("≥ " if lower else "< ") + fmt(limit)


def _check_section(data) -> Section:
    report = data.checks
    sec = Section("Design checks", "checks")
    n, failed = len(report.checks), report.failed
    if failed:
        sec.add(
            Paragraph(
                f"**{len(failed)} of {n} design checks FAIL.** The design below does not meet its "
                "conditions; the failing checks come first, then every check."
            ),
            Table(
                ("failing check", "value", "limit", "what it checks"),
                tuple((c.name, fmt(c.value), limit_text(c), c.description) for c in failed),
                status=tuple(False for _ in failed),
            ),
        )
    else:
        sec.add(Paragraph(f"**All {n} design checks pass** (the gate of `mlrt-design check`)."))
    diverged = data.paper.diverged
    if diverged:
        sec.add(
            Paragraph(
                f"**{len(diverged)} experiment run(s) diverged:** "
                + "; ".join(f"{r.controller} {r.scenario} at t = {r.diverged_at:.3f} s" for r in diverged)
                + "."
            )
        )

    axes = list(report.axes)
    kinds: dict[str, dict[str, object]] = {}
    global_checks = []
    for c in report.checks:
        head, _, rest = c.name.partition(".")
        if head in report.axes:
            kinds.setdefault(rest, {})[head] = c
        else:
            global_checks.append(c)
    rows, status = [], []
    for kind, per_axis in kinds.items():
        first = next(iter(per_axis.values()))
        cells = [kind, limit_text(first)]
        for a in axes:
            c = per_axis.get(a)
            cells.append("—" if c is None else ("" if c.passed else "✗ ") + fmt(c.value))
        cells.append(first.description)
        rows.append(tuple(cells))
        status.append(all(c.passed for c in per_axis.values()))
    sec.add(
        Table(
            ("check", "limit", *(AXIS_LABELS[a] for a in axes), "what it checks"),
            tuple(rows),
            caption="Per-axis checks: the value on each axis (✗ marks a failing axis) against the limit.",
            status=tuple(status),
        )
    )
    if global_checks:
        sec.add(
            Table(
                ("check", "value", "limit", "what it checks"),
                tuple((c.name, fmt(c.value), limit_text(c), c.description) for c in global_checks),
                caption="Checks of the whole machine.",
                status=tuple(c.passed for c in global_checks),
            )
        )
    for note in report.notes:
        sec.add(Paragraph(f"Note: {note}"))
    return sec


# -- 2. configuration and assumptions -----------------------------------------------------------


def _config_section(data, config_source: str) -> Section:
    cfg = data.config
    m, c, ms, act = cfg.magnets, cfg.coils, cfg.mass, cfg.actuation
    sec = Section("Configuration and assumptions", "configuration")
    sec.add(
        Paragraph(
            f"Configuration: {config_source}; SHA-256 `{cfg.digest()}`. SI units throughout; tables "
            "show mm, µm, mrad, Hz where labelled. The publication (Xu, Zhang, Xu, Sensors 22 (2022) "
            "4270) gives no geometry or mass properties: the values marked assumed are the toolkit's "
            "defaults (BRIEF §6), chosen for a full-rank, well-conditioned Γ over the working range and "
            "enough authority inside ±4 A; change them in the configuration file."
        )
    )
    deg = math.degrees
    rows = [
        (
            "magnet ring",
            f"{m.n_segments} annular-sector segments, radii {m.r_inner * 1e3:g}–{m.r_outer * 1e3:g} mm, "
            f"height {m.height * 1e3:g} mm",
            "assumed",
        ),
        (
            "Halbach pattern",
            f"p = {m.pole_pairs} pole pairs, {m.n_segments // m.pole_pairs} segments per wavelength, "
            "axial–tangential B_r·(sin pθ_k e_θ + cos pθ_k e_z)",
            "assumed",
        ),
        ("remanence B_r", f"{m.remanence:g} T (recoil permeability 1)", "assumed"),
        (
            "coils",
            f"24 fan-shaped coils (8 phases × 3), {deg(c.span):g}° span, radii {c.r_inner * 1e3:g}–"
            f"{c.r_outer * 1e3:g} mm, bundle {c.bundle_width * 1e3:g} × {c.bundle_height * 1e3:g} mm, "
            f"{c.turns} turns, top face at z = {c.top_z * 1e3:g} mm",
            "assumed",
        ),
        (
            "phase layout and winding",
            "phase i at φ_i = (i−1)·45°, coil q at φ_i + q·15°; coils of a phase in series, signs "
            + ", ".join("+" if s > 0 else "−" for s in c.winding_signs),
            "assumed",
        ),
        ("mover mass m", f"{ms.mass:g} kg", "assumed"),
        ("inertia I_x, I_y, I_z", f"{ms.inertia_x:g}, {ms.inertia_y:g}, {ms.inertia_z:g} kg·m²", "assumed"),
        ("gravity g", f"{ms.gravity:g} m/s²", "assumed"),
        (
            "working range",
            f"z {cfg.working_range.gap_min * 1e3:g}–{cfg.working_range.gap_max * 1e3:g} mm, "
            f"|x|, |y| ≤ {cfg.working_range.xy_max * 1e3:g} mm, |α|, |β| ≤ {cfg.working_range.tilt_max * 1e3:g} "
            f"mrad, |γ| ≤ {cfg.working_range.turn_max:g} rad ({cfg.working_range.grid_points}-point grid "
            "per coordinate)",
            "assumed",
        ),
        (
            "sample rate",
            f"{act.sample_rate:g} Hz, computation delay {act.computation_delay_samples} samples",
            "publication (delay assumed)",
        ),
        ("amplifier limit", f"±{act.current_limit:g} A per phase", "publication"),
        (
            "PID targets",
            f"phase margin {cfg.pid.phase_margin_deg:g}° at a crossover of {cfg.pid.crossover_hz:g} Hz, "
            f"met by the {cfg.pid.tune_for} loop",
            "publication",
        ),
        ("observer", f"σ = L = {cfg.observer.sigma:g} rad/s, p = σ·x̂2", "publication"),
        (
            "ILC",
            f"Q: 2nd-order low-pass {cfg.ilc.q_cutoff_hz:g} Hz, ζ = {cfg.ilc.q_damping:g}; "
            f"G_ILC = {cfg.ilc.k_p:g} + {cfg.ilc.k_d:g}·s; a trial is one reference period "
            f"({', '.join(f'{k} {v:g} s' for k, v in TRIAL_PERIODS.items())})",
            "publication",
        ),
    ]
    sec.add(Table(("quantity", "value", "source"), tuple(rows), caption="Machine and controller parameters."))
    sec.add(
        Table(
            ("modelling choice", "what the toolkit does"),
            tuple(_modelling_choices(cfg)),
            caption="Modelling choices where the publication is silent or leaves a choice.",
        )
    )
    sec.add(Preformatted(cfg.to_toml(), summary="The full configuration (TOML, `mlrt-design config`)"))
    return sec


def _modelling_choices(cfg) -> list[tuple[str, str]]:
    sim = cfg.simulation
    noise, mm, foam = sim.noise, sim.mismatch, sim.polyfoam
    from mlrt_design.report.modelling import field_model_text

    return [
        ("magnet field", field_model_text(cfg)),
        (
            "force quadrature",
            f"Gauss–Legendre, {cfg.quadrature.nodes} nodes per axis over each coil's conductor volume (Eq. 1); "
            "torque about the pose origin",
        ),
        (
            "PID discretisation",
            f"{cfg.pid.discretization} at {cfg.actuation.sample_rate:g} Hz; margins reported for the continuous "
            "loop and for the sampled loop (plant held by ZOH, discretised controller, configured delay)",
        ),
        (
            "observer discretisation",
            "exact at the samples: error pole exp(−σT), gain σ_d = (1 − exp(−σT))/T, so a constant "
            "disturbance is estimated without bias; velocity x̂2 from a first-order-filtered backward "
            f"difference of the filtered position ({cfg.observer.velocity_filter_hz:g} Hz); "
            + (
                f"low-pass on D̂ at {cfg.observer.lowpass_hz:g} Hz"
                if cfg.observer.lowpass_hz > 0
                else "no low-pass on D̂"
            ),
        ),
        (
            "ILC filtering",
            f"{cfg.ilc.filtering} "
            + (
                "(Q forward then backward, phase 0)"
                if cfg.ilc.filtering == "zero-phase"
                else "(Q applied once)"
            )
            + "; the stored trial is treated as one period (circular convolution); the design check "
            "and the simulation use the same operator",
        ),
        (
            "sensor noise and filter",
            f"white noise {noise.position * 1e6:g} µm (x, y, z) and {noise.angle * 1e6:g} µrad (α, β, γ) 1σ "
            f"per raw sample at {noise.oversampling}× the control rate, running median of {noise.median_window}",
        ),
        (
            "plant mismatch",
            f"per-segment B_r error {mm.remanence * 100:g} % and polarisation error {math.degrees(mm.polarization_angle):g}° "
            f"1σ, per-coil turns error {mm.turns:g} turns 1σ (drawn once from seed {sim.seed}); mass error "
            f"{mm.mass * 100:g} %, inertia error {mm.inertia * 100:+g} %",
        ),
        (
            "polyfoam contact",
            f"above z = {foam.contact_height * 1e3:g} mm: max(0, k·δ + c·δ̇) with k = {foam.stiffness:g} N/m, "
            f"c = {foam.damping:g} N·s/m, plus seeded random force {foam.random_rms:g} N RMS band-limited to "
            f"{foam.random_bandwidth_hz:g} Hz",
        ),
        (
            "simulated plant",
            f"SISO tracks on the axis with the true force map, allocation and ±{cfg.actuation.current_limit:g} A "
            f"limit mapped onto it; circle on the coupled 6-DOF model; RK4 ({sim.rk4_substeps} step(s) per "
            "sample); runs start on the reference"
            + ("; weight fed forward" if sim.gravity_feedforward else ""),
        ),
    ]


# -- 3. magnetic model ---------------------------------------------------------------------------


def _magnetics_section(data, figures: dict) -> Section:
    from mlrt_design.report.modelling import conditioning_rows, constants_rows, coupling_tables

    sec = Section("Magnetic model and allocation", "magnetics")
    if "geometry" in figures:
        sec.add(figures["geometry"])
    header, rows, caption = constants_rows(data.force_constants)
    sec.add(Table(header, rows, caption=caption))
    if data.checks.wrench_map is not None:
        header, rows, caption = conditioning_rows(data.checks.wrench_map, data.config)
        sec.add(Table(header, rows, caption=caption))
    if "conditioning" in figures:
        sec.add(figures["conditioning"])
    for table in coupling_tables(data.coupling):
        sec.add(table)
    return sec


# -- 4. PID --------------------------------------------------------------------------------------


def _margin_cells(m, overshoot) -> tuple[str, ...]:
    return (
        fmt(m.crossover_hz),
        fmt(m.phase_margin_deg),
        fmt(m.gain_margin_upper_db),
        fmt(m.gain_margin_lower_db),
        fmt(m.delay_margin_s * 1e3 if math.isfinite(m.delay_margin_s) else m.delay_margin_s),
        fmt(m.sensitivity_peak),
        fmt(m.complementary_peak),
        fmt(m.bandwidth_hz),
        fmt(overshoot),
        fmt(m.pole_bound),
    )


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


def _pid_section(data, figures: dict, groups: list[list[str]]) -> Section:
    designs = data.checks.axes
    cfg = data.config
    sec = Section("PID loops", "pid")
    sec.add(
        Paragraph(
            f"Each axis's PID C(s) = K_p + K_i/s + K_d·s/(T_f·s + 1) is tuned on its plant 1/(θ s²) for "
            f"{cfg.pid.phase_margin_deg:g}° at {cfg.pid.crossover_hz:g} Hz ({cfg.pid.tune_for} loop exact); "
            "the free parameters give the largest K_i under Ms, Mt ≤ "
            f"{cfg.pid.max_sensitivity:g}, {cfg.pid.max_complementary_sensitivity:g} with 1/T_f "
            f"{cfg.pid.filter_ratio:g}× the crossover. The sampled loop holds the plant by ZOH and runs the "
            f"{cfg.pid.discretization}-discretised controller at {cfg.actuation.sample_rate:g} Hz with "
            f"{cfg.actuation.computation_delay_samples} sample(s) of computation delay; the gain margins "
            "are the upper one and the lower one of these conditionally stable loops (a gain reduced by "
            "more than the lower margin destabilises them)."
        )
    )
    rows = []
    for axis, d in designs.items():
        pos, force = _units(axis)
        g = d.pid.gains
        rows.append(
            (
                AXIS_LABELS[axis],
                f"{d.theta:.4g} {'kg' if pos == 'm' else 'kg·m²'}",
                f"{g.kp:.4g} {force}/{pos}",
                f"{g.ki:.4g} {force}/({pos}·s)",
                f"{g.kd:.4g} {force}·s/{pos}",
                f"{g.tf * 1e3:.4g} ms",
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
            rows.append((_axes_label(group), label, *_margin_cells(m, ov)[:-1]))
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
        configured = cfg.pid.discretization
        rows = tuple(
            (
                r["method"] + (" (configured)" if r["method"] == configured else ""),
                fmt(r["crossover_hz"]),
                fmt(r["phase_margin_deg"]),
                fmt(r["gain_margin_upper_db"]),
                fmt(r["gain_margin_lower_db"]),
                fmt(r["sensitivity_peak"]),
                fmt(r["complementary_peak"]),
                fmt(r["delay_margin_s"] * 1e3),
                fmt(r["overshoot_pct"]),
            )
            for r in table
        )
        sec.add(
            Table(
                ("loop", *_MARGIN_HEAD[:4], "Ms", "Mt", "delay margin [ms]", "overshoot [%]"),
                rows,
                caption=f"Discretisation methods compared on axes {_axes_label(group)}: the same continuous "
                f"gains discretised by each method, sampled at {cfg.actuation.sample_rate:g} Hz with "
                f"{cfg.actuation.computation_delay_samples} sample(s) of delay; the continuous loop first.",
                status=tuple(bool(r["stable"]) for r in table),
            )
        )
    for group in groups:
        for kind in ("bode", "nyquist", "sensitivity"):
            key = f"{kind}_{group[0]}"
            if key in figures:
                sec.add(figures[key])
    return sec


# -- 5. observer ---------------------------------------------------------------------------------


def _dob_section(data, figures: dict, groups: list[list[str]]) -> Section:
    from mlrt_design.design.dob import REJECTION_FREQUENCIES_HZ
    from mlrt_design.report.groups import dob_groups

    designs = data.checks.axes
    first = next(iter(designs.values())).dob
    sec = Section("Disturbance observer", "dob")
    sec.add(
        Paragraph(
            f"With L = σ = {first.sigma:g} rad/s the estimate D̂ follows a disturbance through a first-order "
            f"lag of bandwidth {first.bandwidth_hz:.4g} Hz. The sampled loop with the observer (PID + DOB, "
            "M2 and M4) is analysed at the configured computation delay and with one sample more. σ limits: "
            f"the largest σ that keeps that loop stable with PM ≥ {first.min_phase_margin_deg:g}°, and with "
            f"Ms ≤ {first.max_sensitivity:g} (∞: every σ up to 10⁶ rad/s does; the exact discrete observer's "
            "gain saturates at the deadbeat 1/T)."
        )
    )
    conf = first.configured
    for label, limit, bound in (
        (f"PM ≥ {first.min_phase_margin_deg:g}°", conf.max_sigma, "phase-margin"),
        (f"Ms ≤ {first.max_sensitivity:g}", conf.max_sigma_ms, "sensitivity"),
    ):
        if first.sigma > limit:
            sec.add(
                Paragraph(
                    f"**Note:** the configured σ = {first.sigma:g} rad/s is above the largest σ with {label} "
                    f"({fmt(limit)} rad/s, axis {AXIS_LABELS[first.axis]}): the sampled loop with the observer "
                    f"is stable (Ms {conf.sampled.sensitivity_peak:.3g}, PM {conf.sampled.phase_margin_deg:.3g}°) "
                    f"but outside the {bound} bound, which no design check gates."
                )
            )
    rows, status = [], []
    for axis, d in designs.items():
        v = d.dob.configured
        rows.append(
            (
                AXIS_LABELS[axis],
                fmt(v.sampled.pole_bound),
                fmt(v.sampled.phase_margin_deg),
                fmt(v.sampled.sensitivity_peak),
                fmt(v.sampled_one_delay.phase_margin_deg),
                fmt(v.sampled_one_delay.sensitivity_peak),
                fmt(v.max_sigma),
                fmt(v.max_sigma_one_delay),
                fmt(v.max_sigma_ms),
                fmt(v.max_sigma_ms_one_delay),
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
                f"σ limit PM ≥ {first.min_phase_margin_deg:g}° [rad/s]",
                "… +1 delay",
                f"σ limit Ms ≤ {first.max_sensitivity:g} [rad/s]",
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
        pos, force = _units(axis)
        rows.append(
            (
                AXIS_LABELS[axis],
                *(fmt(r, 3) for r in v.rejection_ratio),
                fmt(d.dob.improvement_below_hz),
                f"{fmt(v.noise_to_input_peak)} at {fmt(v.noise_to_input_peak_hz, 3)} Hz",
                fmt(float(d.dob.noise_pid.max())),
            )
        )
    sec.add(
        Table(
            (
                "axis",
                *(f"rejection ratio at {f:g} Hz" for f in REJECTION_FREQUENCIES_HZ),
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
        Paragraph(
            f"Optional low-pass on D̂ at {study.lowpass_hz:g} Hz: estimate bandwidth {study.bandwidth_hz:.4g} Hz, "
            f"sampled PM {study.sampled.phase_margin_deg:.4g}° (+1 delay {study.sampled_one_delay.phase_margin_deg:.4g}°), "
            f"Ms {study.sampled.sensitivity_peak:.4g}, σ limit (Ms) {fmt(study.max_sigma_ms)} rad/s, noise → input peak "
            f"{study.noise_to_input_peak:.4g} against {first.configured.noise_to_input_peak:.4g} without it "
            f"(axis {AXIS_LABELS[first.axis]})."
        )
    )
    for group in dob_groups(designs):
        key = f"dob_{group[0]}"
        if key in figures:
            sec.add(figures[key])
    if "sigma_sweep" in figures:
        sec.add(figures["sigma_sweep"])
    return sec


# -- 6. ILC --------------------------------------------------------------------------------------


def _ilc_section(data, figures: dict, groups: list[list[str]], comparisons) -> Section:
    designs = data.checks.axes
    cfg = data.config
    limit = cfg.checks.ilc_norm_max
    sec = Section("ILC convergence", "ilc")
    lifted = ", ".join(
        f"{x.trial} {x.period_s:g} s = {x.samples} samples" for x in next(iter(designs.values())).ilc.lifted
    )
    sec.add(
        Paragraph(
            "Theorem 1: the trial-to-trial error map contracts when ‖Q(1 − N_r·G_ILC)‖∞ < 1. The learning "
            f"factor is evaluated on a dense grid for the continuous loop, the sampled loop and the sampled "
            f"loop with the observer (M4); the lifted norm is the largest singular value of the map over one "
            f"trial of each repeated reference ({lifted}; {cfg.ilc.filtering} filtering, the one the "
            "simulation uses); "
            f"the plant family scales θ by 1 ± {cfg.ilc.plant_range:g}."
        )
    )
    rows, status = [], []
    for axis, d in designs.items():
        i = d.ilc
        family = max(i.family_continuous + i.family_sampled)
        values = (i.continuous.norm, i.sampled.norm, i.sampled_with_dob.norm, i.lifted_norm, family)
        rows.append(
            (
                AXIS_LABELS[axis],
                f"{i.continuous.norm:.4f} at {i.continuous.peak_hz:.3g} Hz",
                f"{i.sampled.norm:.4f} at {i.sampled.peak_hz:.3g} Hz",
                f"{i.sampled_with_dob.norm:.4f} at {i.sampled_with_dob.peak_hz:.3g} Hz",
                " / ".join(f"{x.norm:.4f}" for x in i.lifted),
                f"{family:.4f}",
                f"{i.predicted_ratio[-1]:.4f}",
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
                "lifted σ̄ (" + " / ".join(x.trial for x in next(iter(designs.values())).ilc.lifted) + ")",
                "plant family max",
                f"predicted e/e_0 after {designs[next(iter(designs))].ilc.trials} trials",
            ),
            tuple(rows),
            caption=f"ILC convergence per axis; green: every norm below {limit:g}. The predicted ratio is at "
            "the trial frequency 1/period.",
            status=tuple(status),
        )
    )
    for group in groups:
        key = f"learning_{group[0]}"
        if key in figures:
            sec.add(figures[key])
    if comparisons:
        from mlrt_design.design.sampling import measurement_lag
        from mlrt_design.sim.results import DISPLAY_UNITS

        sub = Section("Predicted and simulated convergence", "ilc-convergence")
        sub.add(
            Paragraph(
                "Per-trial e_RMS of the learning controllers on the undisturbed tracks: the design's prediction "
                "e_k = |ρ∞ + λᵏ(1 − ρ∞)|·e_0 at the trial frequency (e_0: the same loop without learning, M1 "
                "for M3 and M2 for M4, last trial) beside the simulation on the true table. The simulated "
                "error is that of the true position, while the controllers and the ILC see the median-filtered "
                f"measurement, which lags it by τ = {measurement_lag(data.config) * 1e3:.3g} ms: learning removes "
                "the measured error, and the true error tends to the lag τ·ẋ_d, whose RMS (the lag floor below) "
                "no learning from the measurement can go below; sensor noise and force ripple add to it."
            )
        )
        clean = [c for c in comparisons if c.clean is not None]
        if clean:
            worst = max(clean, key=lambda c: c.clean.max_deviation_after_first)
            first = max(clean, key=lambda c: abs(c.clean.relative_deviation[0]))
            sub.add(
                Paragraph(
                    "The same comparison on the loop the design analyses (left column of the figure): no sensor "
                    "noise, median window 1 (no lag), no plant mismatch, the design model θ·Ẍ = u + f_d as the "
                    "plant, and the prediction from that configuration. There the simulation follows the "
                    f"prediction within {100 * worst.clean.max_deviation_after_first:.2g} % "
                    f"(max |simulated/predicted − 1| over trials 2–{len(worst.clean.simulated)} of M3 and M4 on "
                    f"both tracks; largest for {worst.controller} on {worst.scenario}); trial 1 is off by up to "
                    f"{100 * abs(first.clean.relative_deviation[0]):.2g} % because the table starts at rest, not "
                    "in the periodic steady state the prediction assumes. The gap between the two columns is "
                    "what the default table adds to the analysed loop: sensor noise, the median filter's lag, "
                    "the plant mismatch and the true force map."
                )
            )
            rows = []
            for c in clean:
                name, factor = DISPLAY_UNITS[c.unit]
                rows.append(
                    (
                        c.scenario,
                        c.controller,
                        f"{100 * c.clean.max_deviation_after_first:.3g} %",
                        f"{100 * c.clean.relative_deviation[0]:.3g} %".replace("-", "−"),
                        f"{fmt(c.clean.simulated[-1] * factor)} {name}",
                        f"{fmt(c.simulated[-1] * factor)} {name}",
                        f"{fmt((c.simulated[-1] - c.clean.simulated[-1]) * factor)} {name}",
                        f"{fmt(c.lag_floor * factor)} {name}",
                    )
                )
            sub.add(
                Table(
                    (
                        "track",
                        "controller",
                        "clean: max |sim/pred − 1|, trials ≥ 2",
                        "clean: trial 1 sim/pred − 1",
                        "last trial e_RMS, clean",
                        "last trial e_RMS, default",
                        "default − clean",
                        "lag floor τ·RMS(ẋ_d)",
                    ),
                    tuple(rows),
                    caption="Prediction against simulation in the clean configuration, and what the default "
                    "table adds at the last trial.",
                )
            )
        for scenario in dict.fromkeys(c.scenario for c in comparisons):
            cs = [c for c in comparisons if c.scenario == scenario]
            name, factor = DISPLAY_UNITS[cs[0].unit]
            n = max(len(c.simulated) for c in cs)
            head = ["trial"]
            for c in cs:
                head += [f"{c.controller} predicted [{name}]", f"{c.controller} simulated [{name}]"]
            rows = []
            for k in range(n):
                row = [str(k + 1)]
                for c in cs:
                    row += [
                        fmt(c.predicted[k] * factor) if k < len(c.predicted) else "—",
                        fmt(c.simulated[k] * factor) if k < len(c.simulated) else "—",
                    ]
                rows.append(tuple(row))
            sub.add(
                Table(
                    tuple(head),
                    tuple(rows),
                    caption=f"{scenario} (axis {AXIS_LABELS[cs[0].axis]}); median-filter lag floor "
                    f"τ·RMS(ẋ_d) = {fmt(cs[0].lag_floor * factor)} {name}.",
                )
            )
        if "convergence_prediction" in figures:
            sub.add(figures["convergence_prediction"])
        sec.subsections.append(sub)
    return sec


# -- 7. experiments ------------------------------------------------------------------------------


def _experiment_section(data, figures: dict) -> Section:
    from mlrt_design.sim.scenarios import TABLES

    paper = data.paper
    sec = Section("Experiments", "experiments")
    sec.add(
        Paragraph(
            "The publication's experiments on the simulated table (BRIEF §4–5): M1 PID, M2 PIDDC, M3 LPID, "
            "M4 LPIDDC with the same parameters. e_RMS and e_M over the last trial (Track1, Track2: 22–24 s; "
            "circle: 4.4–4.8 s, contour error = distance to the desired circle)."
        )
    )
    for key in paper.table_keys():
        title = next(t for k, t, _ in TABLES if k == key)
        header, rows = paper.table(key)
        sub = Section(title, f"exp-{key}")
        sub.add(
            Table(
                tuple(header),
                tuple(tuple(r) for r in rows),
                caption=f"{title}: indices over the last trial.",
            )
        )
        if f"conv_{key}" in figures:
            sub.add(figures[f"conv_{key}"])
        for scenario in next(s for k, _, s in TABLES if k == key):
            if f"err_{scenario}" in figures:
                sub.add(figures[f"err_{scenario}"])
        sec.subsections.append(sub)
    step_cfg = data.config.simulation.step
    step = paper.step_table(step_interval=(step_cfg.start, step_cfg.end))
    if step is not None:
        from mlrt_design.sim.scenarios import RECOVERY_FACTOR, STEP_TABLE_TITLE

        sub = Section(STEP_TABLE_TITLE, "exp-step")
        sub.add(
            Paragraph(
                f"The step ({step_cfg.force:g} N on z, {step_cfg.torque:g} N·m on γ) acts from "
                f"{step_cfg.start:g} s to {step_cfg.end:g} s, before the last trial, so the last-trial indices "
                "above do not see it. This table shows where it does: e_max_all, the largest error after "
                "the first 0.5 s, and the recovery times after the step's onset and removal — the time "
                f"until |e| stays below {RECOVERY_FACTOR:g} × the same controller's e_M without "
                "disturbance (after removal: to the end of the run)."
            )
        )
        header, rows = step
        sub.add(
            Table(
                tuple(header),
                tuple(tuple(r) for r in rows),
                caption=f"{STEP_TABLE_TITLE}: step experiments, M1–M4.",
            )
        )
        sec.subsections.append(sub)
    return sec


# -- 8. provenance -------------------------------------------------------------------------------


_STAGE_LABELS = {
    "coupling": "coupling analysis (run beside the others when in a second process)",
    "coupling_wait": "waiting for the coupling analysis after the experiments",
}


def _provenance_section(data, prov: dict, generated: str) -> Section:
    sec = Section("Provenance", "provenance")
    rows = tuple((k, v) for k, v in prov["versions"].items())
    sec.add(
        Paragraph(
            f"Generated {generated} by `mlrt-design report`; configuration SHA-256 `{prov['config_sha256']}`. "
            "The numbers are also in results.json beside this file."
        ),
        Table(("package", "version"), rows, caption="Versions of the toolkit and its dependencies."),
    )
    timing = data.timing
    if timing:
        sec.add(
            Paragraph(
                "Wall time of the stages: "
                + ", ".join(
                    f"{_STAGE_LABELS.get(k, k.replace('_', ' '))} {v:.1f} s" for k, v in timing.items()
                )
                + "."
            )
        )
    return sec


def build_document(
    data, figures: dict[str, Figure], comparisons, prov: dict, *, generated: str, config_source: str
) -> Document:
    """The report `Document` from collected results and their rendered figures (key → Figure)."""
    from mlrt_design.report.groups import axis_groups

    groups = axis_groups(data.checks.axes)
    sections = [
        _check_section(data),
        _config_section(data, config_source),
        _magnetics_section(data, figures),
        _pid_section(data, figures, groups),
        _dob_section(data, figures, groups),
        _ilc_section(data, figures, groups, comparisons),
        _experiment_section(data, figures),
        _provenance_section(data, prov, generated),
    ]
    ok = data.passed and not data.paper.diverged
    return Document("MLRT stability report", ok, sections, meta={"generated": generated})
