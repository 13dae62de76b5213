"""Report tables of the magnetic model and the coupling analysis, read from their result objects."""

from __future__ import annotations

from mlrt_design.report.document import Table

__all__ = ["field_model_text", "constants_rows", "conditioning_rows", "coupling_tables"]


def _f(x, digits: int = 4) -> str:
    from mlrt_design.report.content import fmt

    return fmt(x, digits)


def field_model_text(config) -> str:
    """One sentence on the flux-density model (see `mlrt_design.magnetics.field`)."""
    return (
        f"exact field of the {config.magnets.n_segments} uniformly magnetised annular-sector segments "
        "(Magpylib's closed form, sampled once per geometry), fitted as a harmonic (Fourier in φ) × "
        "Chebyshev (r, z) series, ≈1e-4 relative, evaluated in CasADi"
    )


def _pose(p) -> str:
    p = [float(x) for x in p]
    return (
        f"x {p[0] * 1e3:.3g} mm, y {p[1] * 1e3:.3g} mm, z {p[2] * 1e3:.3g} mm, "
        f"α {p[3] * 1e3:.3g} mrad, β {p[4] * 1e3:.3g} mrad, γ {p[5] * 1e3:.4g} mrad"
    )


def constants_rows(constants) -> tuple[tuple[str, ...], tuple[tuple[str, ...], ...], str]:
    """(header, rows, caption) of the force constants per phase (`magnetics.ForceConstants`)."""
    c = constants
    rows = tuple(
        (
            str(i + 1),
            _f(float(c.vertical_force_constants[i])),
            _f(float(c.torque_constants_z[i])),
            _f(float(c.levitation_currents[i])),
            _f(float(c.weight_torque_currents[i])),
        )
        for i in range(len(c.vertical_force_constants))
    )
    rows += (
        (
            "peak over γ / ‖I‖₂",
            _f(c.peak_vertical_force_constant),
            _f(c.peak_torque_constant_z),
            _f(c.levitation_current_norm),
            _f(c.weight_torque_current_norm),
        ),
    )
    caption = (
        f"Per phase at the nominal pose (z = {c.pose[2] * 1e3:g} mm): vertical force constant Γ[F_z, i], "
        f"torque constant Γ[T_z, i], and the minimum-norm currents Γ⁺·W that hold the weight "
        f"m·g = {c.weight:.4g} N, alone and with {c.torque_z:g} N·m about z. Last row: the largest "
        "constants over one electrical period of γ, and the 2-norms of the current vectors."
    )
    header = (
        "phase",
        "F_z constant [N/A]",
        "T_z constant [N·m/A]",
        "hold weight [A]",
        f"weight + {c.torque_z:g} N·m [A]",
    )
    return header, rows, caption


def conditioning_rows(data: dict, config) -> tuple[tuple[str, ...], tuple[tuple[str, ...], ...], str]:
    """(header, rows, caption) of Γ's rank and conditioning over the working range (its to_dict())."""
    rows = [
        ("smallest rank of Γ", f"{data['rank']} (pole-count rule: {data.get('expected_rank')})"),
        ("largest condition number κ(Γ_s)", _f(data["max_condition_number"])),
        ("… at pose", _pose(data["worst_pose"])),
        ("singular values there [N/A]", _f(data["worst_singular_values"])),
        ("κ at the nominal pose", _f(data["nominal_condition_number"])),
        ("smallest singular value [N/A]", _f(data["min_singular_value"])),
        ("… at pose", _pose(data["min_singular_value_pose"])),
        ("poses evaluated", str(data["n_poses"])),
    ]
    if data.get("explanation"):
        rows.append(("rank", data["explanation"]))
    caption = f"Γ over the working range. Scaling: {data.get('scaling', '')}."
    return ("quantity", "value"), tuple(rows), caption


def coupling_tables(coupling) -> list[Table]:
    """The coupling left after allocation: per allocation set-up, and per axis."""
    tables = []
    rows = []
    for name, s in coupling.schemes.items():
        rows.append(
            (
                name.replace("_", " "),
                _f(s.allocation_interaction),
                _f(s.allocation_gain_error),
                _f(s.plant_interaction_crossover),
                _f(s.plant_interaction_band),
                _f(coupling.decentralized_margin(name)),
                _f(s.hold_current_max),
            )
        )
    tables.append(
        Table(
            (
                "allocation",
                "ρ_PF(ΓΓ⁺)",
                "max |H_ii − 1|",
                "ρ_PF(G(jω_c))",
                "ρ_PF(G) over ω_c/10…10ω_c",
                "decentralised margin 1 − ρ_PF·|t|",
                "max hold current [A]",
            ),
            tuple(rows),
            caption=(
                f"Coupling left after allocation, worst case over {coupling.n_poses} poses of the working range. "
                "ρ_PF is the Perron–Frobenius interaction measure (0: decoupled; the SISO design is safe while "
                f"ρ_PF·|t(jω_c)| < 1, |t(jω_c)| = {coupling.complementary_sensitivity_crossover:.3g}). "
                "fixed: Γ⁺ at the nominal pose; tracking: Γ⁺ at the measured pose (±δ); mover torques: "
                "torque commands rotated into the mover frame. The simulation allocates with the tracking "
                "set-up (stator-frame torques); the fixed one is shown for contrast."
            ),
            status=tuple(coupling.decentralized_margin(n) > 0 for n in coupling.schemes),
        )
    )
    labels = {"x": "x", "y": "y", "z": "z", "alpha": "α", "beta": "β", "gamma": "γ"}
    rows = tuple(
        (
            labels.get(r["axis"], r["axis"]),
            _f(r["stiffness_ratio_nominal"]),
            _f(r["siso_gain_error"]),
            _f(r["off_diagonal_ratio"]),
            labels.get(r["partner"], str(r["partner"])),
        )
        for r in coupling.table("tracking")
    )
    tables.append(
        Table(
            (
                "axis",
                "κ = K_ii/(θω_c²), nominal",
                "SISO gain error",
                "largest off-diagonal/diagonal",
                "from axis",
            ),
            rows,
            caption="Per axis, tracking allocation, worst case over the working range: the magnetic stiffness "
            "relative to θω_c² at the nominal pose (< 0 restores), the gain error "
            "|G_ii(jω_c)·θ·(jω_c)² − 1| of the axis's plant against θ s² (0: exact), and the largest "
            "response to another axis's command of equivalent size relative to the axis's own at ω_c "
            "(torques compared as forces at the ring's mean radius).",
        )
    )
    return tables
