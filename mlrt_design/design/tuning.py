"""Tune the design: the observer first, then the learning law on the loop with that observer.

Order: the learning law converges over a family that holds the loop *with* the observer
(`design.family`), so it must be synthesised for the observer the table will run; the
observer's design does not depend on the learning law (the ILC adds a feed-forward to the
reference, outside the feedback loop). `tune` therefore runs `synthesize_observer` on the
input configuration and `synthesize_learning` (`design.ilc_synthesis`) on its result, and puts
the two syntheses' before/after figures into one table per axis.

Every loop of the design is the same on every axis once normalised by θ (the PID is tuned per
axis for the same crossover and margin, the observer uses the axis's θ): both syntheses run on
one axis and hold for all (the observer's per-axis figures are computed and tested equal).
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.design.observer_synthesis import ObserverSynthesis, synthesize_observer
from mlrt_design.dynamics import AXES

__all__ = ["TuneResult", "tune", "TABLE_ROWS", "changed_keys"]

Progress = Callable[[int, int, str], None]

#: rows of the before/after table: (source, key, label, unit); source "learning" or "observer"
TABLE_ROWS = (
    ("learning", "learning_factor_band", "learning factor in the band (nominal loop)", "-"),
    ("learning", "trials_to_10x", "trials to a 10× reduction of a repetitive error", "trials"),
    ("learning", "sampled_norm_family", "sampled ∞-norm ‖Q(1 − L·N_r)‖∞, worst over the family", "-"),
    ("learning", "lifted_norm_family", "lifted σ̄ over the family and the trial lengths", "-"),
    ("learning", "noise_gain", "learning law's noise gain (non-repetitive error, worst)", "-"),
    ("observer", "sigma", "observer gain σ", "rad/s"),
    ("observer", "velocity_filter_hz", "velocity filter", "Hz"),
    ("observer", "effective_bandwidth_hz", "estimate bandwidth D → D̂ (sampled, with the filter)", "Hz"),
    ("observer", "ms", "Ms with the observer, configured delay", "-"),
    ("observer", "ms_extra_delay", "Ms with the observer, one more sample of delay", "-"),
    ("observer", "ms_family", "Ms with the observer, worst over the family", "-"),
    ("observer", "rejection_2hz", "rejection at 2 Hz, |T_dy| with / without the observer", "-"),
    ("observer", "noise_gain", "observer's noise gain, noise → input peak with / without", "-"),
)

#: share of the progress bar the observer synthesis takes (it is the shorter one)
_OBSERVER_SHARE = 0.35
_STEPS = 100


def changed_keys(before: Config, after: Config) -> list[tuple[str, Any, Any]]:
    """(dotted key, before, after) of every parameter that differs between two configurations."""
    out = []
    a, b = before.to_dict(), after.to_dict()

    def walk(x, y, prefix):
        for k in x:
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(x[k], dict):
                walk(x[k], y[k], key)
            elif x[k] != y[k]:
                out.append((key, x[k], y[k]))

    walk(a, b, "")
    return out


@dataclass(frozen=True)
class TuneResult:
    """Result of `tune`.

    Attributes
    ----------
    original : Config
        The input configuration.
    config : Config
        The tuned configuration (the input one where a synthesis was infeasible).
    observer : ObserverSynthesis
        The observer's synthesis.
    learning : LearningSynthesis
        The learning law's synthesis, run on the observer's result.
    feasible : bool
        Both syntheses met their constraints.
    binding : str
        What binds in each, readable ("observer: …; learning: …").
    """

    original: Config
    config: Config
    observer: ObserverSynthesis
    learning: Any
    feasible: bool
    binding: str
    frf: Any = None
    """with a measured FRF (`tune --frf`): `frf_checks.FrfCheckReport` of the tuned design on it
    (every check must pass for the result to be feasible); None without"""

    def table(self) -> list[dict]:
        """One row per (axis, quantity): axis, source, key, label, unit, before, after."""
        rows = []
        for axis in AXES:
            obs_before, obs_after = self.observer.axes[axis]
            for source, key, label, unit in TABLE_ROWS:
                if source == "observer":
                    before, after = obs_before.get(key), obs_after.get(key)
                else:
                    before, after = self.learning.before.get(key), self.learning.after.get(key)
                rows.append(
                    {
                        "axis": axis,
                        "source": source,
                        "key": key,
                        "label": label,
                        "unit": unit,
                        "before": before,
                        "after": after,
                    }
                )
        return rows

    def changed(self) -> list[tuple[str, Any, Any]]:
        """(dotted key, before, after) of every tuned parameter."""
        return changed_keys(self.original, self.config)

    def to_toml(self, source: str | None = None) -> str:
        """The tuned configuration as a complete commented TOML document, headed by what changed.

        source: where the input configuration came from (a file name), for the header."""
        origin = f"from {source}" if source else "from the embedded defaults (the publication's design)"
        text = [
            f"Tuned by `mlrt-design tune` {origin}.",
            f"Observer: {self.observer.binding} binds.",
            f"Learning: {self.learning.binding} binds.",
        ]
        if self.frf is not None:
            fig = self.frf.figures
            text.append(
                f"Also constrained by a measured FRF of axis {self.frf.axis} ({fig['points']} points, "
                f"{fig['band_hz'][0]:.3g}–{fig['band_hz'][1]:.3g} Hz): every check --frf on it passes."
            )
        lines = ["# " + w for t in text for w in textwrap.wrap(t, 94)]
        lines.append("# Tuned keys (before -> after):")
        for key, a, b in self.changed() or [("(none)", "", "")]:
            lines.append(f"#   {key}: {a!r} -> {b!r}" if key != "(none)" else "#   (none)")
        return "\n".join(lines) + "\n" + self.config.to_toml()

    def to_dict(self) -> dict:
        return json_safe(
            {
                "feasible": self.feasible,
                "binding": self.binding,
                "changed": [{"key": k, "before": a, "after": b} for k, a, b in self.changed()],
                "table": self.table(),
                "observer": self.observer.to_dict(),
                "learning": self.learning.to_dict(),
                "frf": None if self.frf is None else self.frf.to_dict(),
            }
        )

    def _repr_html_(self) -> str:
        head = "<tr><th>quantity</th><th>unit</th><th>before</th><th>after</th></tr>"
        rows = "".join(
            f"<tr><td>{r['label']}</td><td>{r['unit']}</td><td>{_num(r['before'])}</td>"
            f"<td>{_num(r['after'])}</td></tr>"
            for r in self.table()
            if r["axis"] == "z"
        )
        verdict = "feasible" if self.feasible else "infeasible"
        return f"<b>Tuned design</b> ({verdict}; binding: {self.binding})<table>{head}{rows}</table>"


def _num(x) -> str:
    if isinstance(x, bool) or x is None:
        return str(x)
    if isinstance(x, (int, float)):
        return f"{x:.4g}"
    return str(x)


def tune(
    config: Config,
    *,
    progress: Progress | None = None,
    band_hz: float | None = None,
    learning_synthesis: Callable[..., Any] | None = None,
    frf=None,
) -> TuneResult:
    """Synthesise the observer, then the learning law on the loop with that observer.

    Parameters
    ----------
    config : Config
        The design to start from (the embedded default: the publication's).
    progress : callable, optional
        `progress(done, total, label)` across both syntheses.
    band_hz : float, optional
        Upper edge of the learning band [Hz] (default: config.ilc.band_hz, else the experiments'
        significant harmonics; `design.ilc_synthesis.learning_band_hz`).
    learning_synthesis : callable, optional
        Replaces `design.ilc_synthesis.synthesize_learning` (same signature and result).
    frf : design.frf.MeasuredFrf, optional
        A measured plant (`tune --frf`): both syntheses constrain it as one more family member
        on its usable points (the observer: Ms; the learning law: its M3 and M4 loops under the
        same bounds), and the tuned design must pass `frf_checks.frf_checks` on it — what they
        cannot change (the PID's phase margin, the family's coverage) makes the result infeasible,
        named in `binding`.

    Returns
    -------
    TuneResult
        The tuned configuration and both syntheses' figures.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 15–18 and Theorem 1.
    """
    if learning_synthesis is None:
        from mlrt_design.design.ilc_synthesis import synthesize_learning as learning_synthesis

    split = int(_STEPS * _OBSERVER_SHARE)

    def part(offset: int, width: int) -> Progress:
        def tell(done: int, total: int, label: str) -> None:
            if progress is not None:
                progress(offset + min(int(width * done / max(total, 1)), width), _STEPS, label)

        return tell

    extra = {} if frf is None else {"frf": frf}
    obs = synthesize_observer(config, progress=part(0, split), **extra)
    learning = learning_synthesis(
        obs.config, band_hz=band_hz, progress=part(split, _STEPS - split - 1), **extra
    )
    feasible = bool(obs.feasible and learning.feasible)
    binding = f"observer: {obs.binding}; learning: {learning.binding}"
    measured = None
    if frf is not None:
        from mlrt_design.design.frf_checks import frf_checks

        measured = frf_checks(learning.config if feasible else config, frf)
        if not measured.ok:
            feasible = False
            binding += "; measured FRF: " + "; ".join(
                f"{c.name} fails (value {_num(c.value)}, limit {_num(c.limit)})" for c in measured.failed
            )
    if progress is not None:
        progress(_STEPS, _STEPS, "tuned" if feasible else "no design meets the constraints")
    return TuneResult(
        config, learning.config if feasible else config, obs, learning, feasible, binding, measured
    )
