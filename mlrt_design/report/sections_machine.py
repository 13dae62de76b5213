"""The configuration and magnetic-model sections: parameters with their source, modelling
choices, force constants, Γ's conditioning and the coupling left after allocation."""

from __future__ import annotations

import math

from mlrt_design.config.experiments import trial_periods
from mlrt_design.config.machine import COIL_PITCH, COILS_PER_PHASE, N_PHASES, PHASE_PITCH
from mlrt_design.report.document import Preformatted, Prose, Quantity, Section, Table, Text, Values
from mlrt_design.report.labels import AXIS_LABELS
from mlrt_design.report.publication import CITATION, PUBLICATION_VALUES, source_label

__all__ = ["config_section", "magnetics_section", "coil_count"]


def coil_count() -> int:
    """Coils of the stator: phases × coils per phase (config.machine)."""
    return N_PHASES * COILS_PER_PHASE


def _mm(x: float) -> str:
    return f"{x * 1e3:g}"


def _parameter_rows(cfg) -> list[tuple[Text, Text, Text]]:
    m, c, ms, act, wr = cfg.magnets, cfg.coils, cfg.mass, cfg.actuation, cfg.working_range
    deg = math.degrees
    periods = ", ".join(f"{k} {v:g} s" for k, v in trial_periods().items())
    rows = [
        (
            "magnet ring",
            f"{m.n_segments} annular-sector segments, radii {_mm(m.r_inner)}–{_mm(m.r_outer)} mm, "
            f"height {_mm(m.height)} mm",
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
            f"{coil_count()} fan-shaped coils ({N_PHASES} phases × {COILS_PER_PHASE}), {deg(c.span):g}° span, "
            f"radii {_mm(c.r_inner)}–{_mm(c.r_outer)} mm, bundle {_mm(c.bundle_width)} × "
            f"{_mm(c.bundle_height)} mm, {c.turns} turns, top face at z = {_mm(c.top_z)} mm",
            "assumed",
        ),
        (
            "phase layout and winding",
            f"phase i at φ_i = (i−1)·{deg(PHASE_PITCH):g}°, coil q at φ_i + q·{deg(COIL_PITCH):g}°; coils of a "
            "phase in series, signs " + ", ".join("+" if s > 0 else "−" for s in c.winding_signs),
            "assumed",
        ),
        ("mover mass m", f"{ms.mass:g} kg", "assumed"),
        ("inertia I_x, I_y, I_z", f"{ms.inertia_x:g}, {ms.inertia_y:g}, {ms.inertia_z:g} kg·m²", "assumed"),
        ("gravity g", f"{ms.gravity:g} m/s²", "assumed"),
        (
            "working range",
            f"z {_mm(wr.gap_min)}–{_mm(wr.gap_max)} mm, |x|, |y| ≤ {_mm(wr.xy_max)} mm, |α|, |β| ≤ "
            f"{_mm(wr.tilt_max)} mrad, |γ| ≤ {wr.turn_max:g} rad ({wr.grid_points}-point grid per coordinate)",
            "assumed",
        ),
        (
            "sample rate",
            f"{act.sample_rate:g} Hz, computation delay {act.computation_delay_samples} samples",
            source_label(cfg, "actuation.sample_rate", assumed=("delay assumed",)),
        ),
        (
            "amplifier limit",
            f"±{act.current_limit:g} A per phase",
            source_label(cfg, "actuation.current_limit"),
        ),
        (
            "PID targets",
            f"phase margin {cfg.pid.phase_margin_deg:g}° at a crossover of {cfg.pid.crossover_hz:g} Hz, "
            f"met by the {cfg.pid.tune_for} loop",
            source_label(cfg, "pid.phase_margin_deg", "pid.crossover_hz"),
        ),
        (
            "observer",
            f"σ = L = {cfg.observer.sigma:g} rad/s, p = σ·x̂2",
            source_label(cfg, "observer.sigma"),
        ),
        (
            "ILC",
            f"Q: 2nd-order low-pass {cfg.ilc.q_cutoff_hz:g} Hz, ζ = {cfg.ilc.q_damping:g}; "
            f"G_ILC = {cfg.ilc.k_p:g} + {cfg.ilc.k_d:g}·s; a trial is one reference period ({periods})",
            source_label(cfg, "ilc.q_cutoff_hz", "ilc.q_damping", "ilc.k_p", "ilc.k_d"),
        ),
        (
            "trials per run",
            f"{cfg.simulation.n_trials} (tracks), {cfg.simulation.circle_trials} (circle)",
            source_label(cfg, "simulation.n_trials", "simulation.circle_trials"),
        ),
    ]
    return [(Text(a), Text(b), Text(s)) for a, b, s in rows]


def _modelling_rows(data) -> list[tuple[Text, Text]]:
    cfg = data.config
    sim = cfg.simulation
    noise, mm, foam = sim.noise, sim.mismatch, sim.polyfoam
    acc = data.field_accuracy
    field = (
        f"exact field of the {cfg.magnets.n_segments} uniformly magnetised annular-sector segments "
        "(Magpylib's closed form, sampled once per geometry), fitted as a harmonic (Fourier in φ) × "
        "Chebyshev (r, z) series evaluated in CasADi"
    )
    if acc is not None:
        field += (
            f" ({acc.harmonics} harmonics, {acc.coefficients} coefficients); measured against the exact "
            f"ring at {acc.n_points} quadrature nodes at the nominal pose: {Quantity(100 * acc.rms_relative, '%', 2)} "
            f"relative RMS, {Quantity(100 * acc.max_relative, '%', 2)} of max |B| at worst"
        )
    rows = [
        ("magnet field", field),
        (
            "force quadrature",
            f"Gauss–Legendre, {cfg.quadrature.nodes} nodes per axis over each coil's conductor volume (Eq. 1); "
            "torque about the pose origin",
        ),
        (
            "PID discretisation",
            f"{cfg.pid.discretization} at {cfg.actuation.sample_rate:g} Hz"
            + (
                ""
                if source_label(cfg, "pid.discretization") == "publication"
                else f" (the publication: {PUBLICATION_VALUES['pid.discretization']})"
            )
            + "; margins reported for the continuous loop and for the sampled loop (plant held by ZOH, "
            "discretised controller, configured delay), and for every method side by side",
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
            f"per-segment B_r error {mm.remanence * 100:g} % and polarisation error "
            f"{math.degrees(mm.polarization_angle):g}° 1σ, per-coil turns error {mm.turns:g} turns 1σ (drawn "
            f"once from seed {sim.seed}); mass error {mm.mass * 100:g} %, inertia error {mm.inertia * 100:+g} %",
        ),
        (
            "polyfoam contact",
            f"above z = {_mm(foam.contact_height)} mm: max(0, k·δ + c·δ̇) with k = {foam.stiffness:g} N/m, "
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
    return [(Text(a), Text(b)) for a, b in rows]


def config_section(data, config_source: str) -> Section:
    """Configuration source and hash, parameters with their source, modelling choices, the TOML."""
    cfg = data.config
    sec = Section("Configuration and assumptions", "configuration")
    sec.add(
        Prose(
            "configuration",
            {
                "source": config_source,
                "digest": cfg.digest(),
                "citation": CITATION,
                "current_limit": Quantity(cfg.actuation.current_limit, "A", 4),
            },
        ),
        Table(
            ("quantity", "value", "source"),
            tuple(_parameter_rows(cfg)),
            caption="Machine and controller parameters.",
        ),
        Table(
            ("modelling choice", "what the toolkit does"),
            tuple(_modelling_rows(data)),
            caption="Modelling choices where the publication is silent or leaves a choice.",
        ),
        Preformatted(cfg.to_toml(), summary="The full configuration (TOML, `mlrt-design config`)"),
    )
    return sec


def _pose_text(p) -> str:
    """A pose in mm and mrad."""
    x, y, z, a, b, g = (float(v) * 1e3 for v in p)
    return (
        f"x {Quantity(x, 'mm', 3)}, y {Quantity(y, 'mm', 3)}, z {Quantity(z, 'mm', 3)}, "
        f"α {Quantity(a, 'mrad', 3)}, β {Quantity(b, 'mrad', 3)}, γ {Quantity(g, 'mrad', 4)}"
    )


def _constants_table(c) -> Table:
    rows = tuple(
        (
            Text(str(i + 1)),
            Quantity(float(c.vertical_force_constants[i])),
            Quantity(float(c.torque_constants_z[i])),
            Quantity(float(c.levitation_currents[i])),
            Quantity(float(c.weight_torque_currents[i])),
        )
        for i in range(len(c.vertical_force_constants))
    )
    rows += (
        (
            Text("peak over γ / ‖I‖₂"),
            Quantity(c.peak_vertical_force_constant),
            Quantity(c.peak_torque_constant_z),
            Quantity(c.levitation_current_norm),
            Quantity(c.weight_torque_current_norm),
        ),
    )
    context = {
        "gap": Quantity(float(c.pose[2]) * 1e3, "mm"),
        "weight": Quantity(c.weight, "N"),
        "torque": Quantity(c.torque_z, "N·m"),
    }
    return Table(
        (
            "phase",
            "F_z constant [N/A]",
            "T_z constant [N·m/A]",
            "hold weight [A]",
            f"weight + {Quantity(c.torque_z, 'N·m')} [A]",
        ),
        rows,
        caption=Prose("caption_force_constants", context),
    )


def _conditioning_table(w: dict) -> Table:
    rows = [
        (
            Text("smallest rank of Γ"),
            Quantity(int(w["rank"])),
            Text(f"pole-count rule: {w.get('expected_rank')}"),
        ),
        (Text("largest condition number κ(Γ_s)"), Quantity(w["max_condition_number"]), Text("")),
        (Text("… at pose"), Text(_pose_text(w["worst_pose"])), Text("")),
        (
            Text("singular values there [N/A]"),
            Values(tuple(Quantity(float(x)) for x in w["worst_singular_values"]), brackets=True),
            Text(""),
        ),
        (Text("κ at the nominal pose"), Quantity(w["nominal_condition_number"]), Text("")),
        (Text("smallest singular value [N/A]"), Quantity(w["min_singular_value"]), Text("")),
        (Text("… at pose"), Text(_pose_text(w["min_singular_value_pose"])), Text("")),
        (Text("poses evaluated"), Quantity(int(w["n_poses"])), Text("")),
    ]
    if w.get("explanation"):
        rows.append((Text("rank"), Text(w["explanation"]), Text("")))
    return Table(
        ("quantity", "value", "note"),
        tuple(rows),
        caption=Prose("caption_conditioning", {"scaling": w.get("scaling", "")}),
    )


def _coupling_tables(coupling) -> list[Table]:
    rows = tuple(
        (
            Text(name.replace("_", " ")),
            Quantity(s.allocation_interaction),
            Quantity(s.allocation_gain_error),
            Quantity(s.plant_interaction_crossover),
            Quantity(s.plant_interaction_band),
            Quantity(coupling.decentralized_margin(name)),
            Quantity(s.hold_current_max),
        )
        for name, s in coupling.schemes.items()
    )
    schemes = Table(
        (
            "allocation",
            "ρ_PF(ΓΓ⁺)",
            "max |H_ii − 1|",
            "ρ_PF(G(jω_c))",
            "ρ_PF(G) over ω_c/10…10ω_c",
            "decentralised margin 1 − ρ_PF·|t|",
            "max hold current [A]",
        ),
        rows,
        caption=Prose(
            "caption_coupling",
            {
                "n_poses": coupling.n_poses,
                "t_crossover": Quantity(coupling.complementary_sensitivity_crossover, digits=3),
            },
        ),
        status=tuple(coupling.decentralized_margin(n) > 0 for n in coupling.schemes),
    )
    per_axis = Table(
        (
            "axis",
            "κ = K_ii/(θω_c²), nominal",
            "SISO gain error",
            "largest off-diagonal/diagonal",
            "from axis",
        ),
        tuple(
            (
                Text(AXIS_LABELS.get(r["axis"], r["axis"])),
                Quantity(r["stiffness_ratio_nominal"]),
                Quantity(r["siso_gain_error"]),
                Quantity(r["off_diagonal_ratio"]),
                Text(AXIS_LABELS.get(r["partner"], str(r["partner"]))),
            )
            for r in coupling.table("tracking")
        ),
        caption=Prose("caption_coupling_axes", {}),
    )
    return [schemes, per_axis]


def magnetics_section(data, figures: dict) -> Section:
    """Geometry figure, force constants, Γ over the working range and one turn, coupling."""
    sec = Section("Magnetic model and allocation", "magnetics")
    sec.add(figures.get("geometry"), _constants_table(data.force_constants))
    if data.checks.wrench_map is not None:
        sec.add(_conditioning_table(data.checks.wrench_map))
    sec.add(figures.get("conditioning"), *_coupling_tables(data.coupling))
    return sec
