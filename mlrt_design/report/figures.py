"""Draw the report's figures (PNG) from the collected result objects; each figure comes from the
plotting modules (`mlrt_design.plotting`) or a result's `.plot()`, drawn once per group of
identical axes. Drawing only: every curve is already in the results."""

from __future__ import annotations

import io

from mlrt_design.report.document import Figure
from mlrt_design.report.labels import AXIS_LABELS

__all__ = ["render_figures", "png", "DPI"]

#: figure resolution [dpi]: sharp at the report's width, a few tens of kB per figure
DPI = 90


def png(fig) -> bytes:
    """A matplotlib Figure as PNG bytes (no metadata, so the bytes depend only on the drawing)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def _labels(group: list[str]) -> str:
    return ", ".join(AXIS_LABELS[a] for a in group)


def _for_group(group: list[str]) -> str:
    if len(group) == 1:
        return f"axis {AXIS_LABELS[group[0]]}"
    return f"axes {_labels(group)} (identical normalised loops: their gains are θ times one PID)"


def render_figures(data) -> dict[str, Figure]:
    """Every figure of the report, keyed as `content.build_document` expects."""
    from mlrt_design.config.experiments import result_tables
    from mlrt_design.report.convergence import plot_comparisons
    from mlrt_design.report.groups import axis_groups, dob_groups

    figs: dict[str, Figure] = {}

    def add(key: str, name: str, fig, caption: str) -> None:
        figs[key] = Figure(name, png(fig), caption)

    from mlrt_design.magnetics import coils, magnet_segments
    from mlrt_design.plotting.geometry import plot_geometry, plot_turn_sweep
    from mlrt_design.report.sections_machine import coil_count

    add(
        "geometry",
        "geometry",
        plot_geometry(data.config, magnet_segments(data.config), coils(data.config)),
        f"Geometry: the magnet ring's {data.config.magnets.n_segments} segments with their polarisation, "
        f"the {coil_count()} coils coloured by phase.",
    )
    add(
        "conditioning",
        "gamma_turn_sweep",
        plot_turn_sweep(data.turn_sweep),
        "Γ as the table turns: singular values of Γ_s (torques divided by the coils' mean radius) over "
        "one electrical period at the nominal gap, and the condition number at the smallest, nominal and "
        "largest gap.",
    )

    designs = data.checks.axes
    for group in axis_groups(designs):
        d = designs[group[0]]
        who = _for_group(group)
        add(
            f"bode_{group[0]}",
            f"bode_{group[0]}",
            d.plot("bode"),
            f"Bode plot of the loop gain L, continuous and sampled, {who}.",
        )
        add(
            f"nyquist_{group[0]}",
            f"nyquist_{group[0]}",
            d.plot("nyquist"),
            f"Nyquist plot of L (dashed: negative frequencies), {who}; the circle around −1 has radius 1/Ms.",
        )
        add(
            f"sensitivity_{group[0]}",
            f"sensitivity_{group[0]}",
            d.plot("sensitivity"),
            f"Sensitivity |S| = |1/(1 + L)| and complementary sensitivity |T| = |L/(1 + L)|, {who}.",
        )
        add(
            f"learning_{group[0]}",
            f"learning_{group[0]}",
            d.plot("learning"),
            f"ILC learning factor |Q(1 − N_r·G_ILC)| against frequency, {who}; convergence needs it "
            "below the line at 1 at every frequency.",
        )
    for group in dob_groups(designs):
        d = designs[group[0]]
        add(
            f"dob_{group[0]}",
            f"dob_{group[0]}",
            d.plot("dob"),
            f"Disturbance observer, {'axis' if len(group) == 1 else 'axes'} {_labels(group)}: disturbance → "
            "position and sensor noise → input, PID alone and with the observer (sampled loops).",
        )
    first = designs[next(iter(designs))]
    add(
        "sigma_sweep",
        "dob_sigma_sweep",
        first.plot("sigma"),
        "Sampled loop with the observer against σ: phase margin and sensitivity peak, at the configured "
        "delay and one sample more (the same on every axis: the margins are dimensionless).",
    )
    if data.comparisons:
        add(
            "convergence_prediction",
            "ilc_predicted_vs_simulated",
            plot_comparisons(data.comparisons),
            "ILC convergence per trial, design prediction (lines) and simulation (markers). Left: clean "
            "configuration (no noise, no median lag, no mismatch, design-model plant); right: the report's "
            "configuration.",
        )
    tuning = getattr(data, "tuning", None)
    if tuning is not None:
        from mlrt_design.plotting.design import plot_learning_comparison

        add(
            "tuning_learning",
            "tuning_learning_factor",
            plot_learning_comparison(tuning.frequencies_hz, tuning.curves, band_hz=tuning.band_hz),
            "Learning factor |Q(1 − L·N_r)| against frequency, the configured and the tuned PD law: nominal "
            "loop (solid) and worst member of the plant family (dashed); convergence needs it below 1.",
        )
        obs = tuning.result.observer
        add(
            "tuning_tradeoff",
            "tuning_observer_tradeoff",
            obs.tradeoff.plot(marks=(("configured", obs.before), ("tuned", obs.after))),
            "Observer trade-off along σ at the tuned velocity filter: rejection at 2 Hz against the worst Ms "
            "over the plant family (left) and against the noise gain (right); stars: the configured and the "
            "tuned design (the configured one at its own velocity filter).",
        )
        if tuning.comparisons:
            add(
                "tuning_convergence",
                "tuning_ilc_predicted_vs_simulated",
                plot_comparisons(tuning.comparisons),
                "The tuned design's ILC convergence per trial, design prediction (lines) and simulation "
                "(markers); left: the clean configuration, right: the report's.",
            )
    frf = getattr(data, "frf", None)
    if frf is not None:
        add(
            "frf",
            "frf_measured",
            frf.plot(),
            f"Measured plant FRF of axis {AXIS_LABELS[frf.report.axis]} (points, with their 95 % bounds "
            "simultaneous over the points) against the model's nominal sampled plant (line) and the plant "
            "family's envelope (shaded: |P| of θ × (1 ± plant_range), the phase of one more sample of delay): "
            "|P|, then magnitude and phase relative to the model; ringed: points outside the envelope.",
        )
    paper = data.paper
    for key in paper.table_keys():
        title = next(t for k, t, _ in result_tables() if k == key)
        add(
            f"conv_{key}",
            f"convergence_{key}",
            paper.plot_convergence(key),
            f"{title}: e_RMS of every trial, M1–M4.",
        )
        for scenario in next(s for k, _, s in result_tables() if k == key):
            if any(r.scenario == scenario for r in paper.runs):
                add(
                    f"err_{scenario}",
                    f"error_{scenario}",
                    paper.plot_errors(scenario),
                    f"{scenario}: error against time, M1–M4.",
                )
    measurement = getattr(data, "measurement", None)
    if measurement is not None:
        if measurement.calibration is not None:
            add(
                "measured_calibration",
                "measured_calibration",
                measurement.calibration.plot(),
                "Model against measurement: simulated / measured of every measured cell for the default "
                "(open) and the calibrated (filled) simulated table, the band of a factor 1.5 shaded; right: "
                "the singular values of the calibration's range-scaled Jacobian (below the dashed line: a "
                "direction of the parameters the data cannot see).",
            )
        else:
            from mlrt_design.plotting.measured import plot_comparison

            add(
                "measured_comparison",
                "measured_comparison",
                plot_comparison(measurement.default),
                "Model against measurement: simulated / measured of every measured cell for the default "
                "simulated table, the band of a factor 1.5 shaded.",
            )
        if measurement.logs:
            from mlrt_design.plotting.measured import plot_overlay

            table = "calibrated" if measurement.calibration is not None else "default"
            for i, (log, simulated) in enumerate(measurement.overlays()):
                add(
                    f"measured_overlay_{i}",
                    f"measured_overlay_{i}_{log.controller}_{log.scenario}",
                    plot_overlay(log, simulated),
                    f"{log.controller} {log.scenario}: the measured log `{log.source}` against the {table} "
                    "simulated table (sensor signal): error traces and per-trial e_RMS.",
                )
    mc = getattr(data, "robustness", None)
    if mc is not None:
        add(
            "robustness_distributions",
            "robustness_distributions",
            mc.plot_distributions(),
            f"Monte Carlo, {mc.summary['samples']} built tables: distributions of the metrics with their "
            "limits drawn.",
        )
        add(
            "robustness_sensitivity",
            "robustness_sensitivity",
            mc.plot_sensitivity(),
            "Sensitivity ranking: Spearman's rank correlation of each tolerance with "
            + (
                "the failing checks' margins."
                if mc.summary.get("sensitivity")
                else "the watched metrics (no check failed on any sampled table)."
            ),
        )
    deployed = getattr(data, "deployment", None)
    if deployed is not None:
        from mlrt_design.plotting.deployment import plot_step_times

        add(
            "deployment_timing",
            "deployment_timing",
            plot_step_times(deployed.timing),
            "Exported controller: histogram of the execution time per sample (log counts); "
            "orange: samples during which the process was switched out by the scheduler.",
        )
    return figs
