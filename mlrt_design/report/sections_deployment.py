"""The "Deployment" section (``mlrt-design report --deployment``): the controller exported to C.

From `report.deployment.DeploymentData`: what was exported (law, precision, signals, state and
ILC memory, the files), the equivalence of the compiled C with the simulation in the loop (double
and single precision), the per-sample timing against the 20 µs target with its histogram and the
trial boundary, and the library's size. Nothing is computed here.
"""

from __future__ import annotations

from mlrt_design.report.deployment import TRIALS
from mlrt_design.report.document import Prose, Quantity, Section, Table, Text

__all__ = ["deployment_section"]


def _us(value: float | None) -> Quantity:
    """A time given in µs, shown in ms from 1 ms up."""
    if value is not None and value >= 1000.0:
        return Quantity(value / 1000.0, "ms", 3)
    return Quantity(value, "µs", 3)


def deployment_section(data, figures: dict) -> Section | None:
    """The section, or None when the report was collected without ``deployment=True``."""
    d = getattr(data, "deployment", None)
    if d is None:
        return None
    info, eq, t = d.export, d.equivalence, d.timing.summary()
    no = info["norm_optimal_if_exported"]
    sec = Section("Deployment: the exported C controller", "deployment")
    context = {
        "law": info["learning_law"],
        "precision": info["precision"],
        "axes": ", ".join(info["axes"]),
        "n_trial": info["trial_samples"],
        "state_bytes": Quantity(info["state_bytes_lp64"], "B", 6),
        "ilc_bytes": Quantity(info["ilc_memory_bytes"], "B", 6),
        "norm_optimal_mib": Quantity(no["dense_bytes_total"] / 2**20, "MiB", 3),
        "run": d.run,
        "trials": TRIALS,
        "position_rel": Quantity(eq["position_rel"], digits=2),
        "u_applied_rel": Quantity(eq["u_applied_rel"], digits=2),
        "tolerance": Quantity(eq["tolerance_rel"], digits=1),
        "single_currents": Quantity(1e6 * eq["single_currents_A"], "µA", 2),
        "single_position": Quantity(1e9 * eq["single_position_m"], "nm", 2),
        "noise": Quantity(1e9 * eq["sensor_noise_m"], "nm", 3),
        "samples": t["samples"],
        "cflags": t["cflags"],
        "preempted": t["preempted_samples"],
        "met": t["target_met"],
    }
    sec.add(*(Prose(name, context) for name in ("deployment", "deployment_equivalence", "deployment_timing")))
    s, c, b = t["step_us"], t["step_not_preempted_us"], t["boundary_us"]
    rows = [
        (Text("step, all samples"), Quantity(s["n"]), _us(s["median"]), _us(s["p99"]), _us(s["p99.9"]), _us(s["worst"])),
        (
            Text("step, not pre-empted"),
            Quantity(c["n"]),
            _us(c.get("median")),
            _us(c.get("p99")),
            _us(c.get("p99.9")),
            _us(c.get("worst")),
        ),
        (Text("trial boundary (all axes)"), Quantity(b["n"]), _us(b.get("median")), _us(b.get("p99")),
         _us(b.get("p99.9")), _us(b.get("worst"))),
    ]  # fmt: skip
    sec.add(
        Table(
            ("timed call", "calls", "median", "99th", "99.9th", "worst"),
            tuple(rows),
            caption=f"Execution time of the exported C ({t['cflags']}), pinned to core {t['pinned_core']}; "
            "target: 99.9th percentile of the step ≤ 20 µs (2 % of the 1 ms period).",
            status=(t["target_met"], None, None),
        )
    )
    size = d.library_bytes
    sec.add(
        Table(
            ("part", "bytes"),
            (
                (Text("code and constants (text)"), Quantity(size["text"], "B", 6)),
                (Text("initialised data"), Quantity(size["data"], "B", 6)),
                (Text("zeroed data (bss)"), Quantity(size["bss"], "B", 6)),
                (Text("state per instance (mlrt_state, LP64)"), Quantity(info["state_bytes_lp64"], "B", 6)),
            ),
            caption="Size of the static library libmlrt_controller.a (size -t) and of one controller instance.",
        )
    )
    sec.add(figures.get("deployment_timing"))
    return sec
