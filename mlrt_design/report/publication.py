"""The publication's parameter values, in one place, so the report labels a value "publication"
only while the configuration still holds it.

F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for Repetitive
Trajectory Tracking", Sensors 22 (2022) 4270: Sect. 3 (PID tuned for a phase margin of 68.5° at
a 21 Hz crossover, discretised by zero-order hold at 1 kHz; observer σ = L = 1000, Eq. 15; ILC
Q a 2nd-order low-pass at 60 Hz with damping 0.707, G_ILC = 0.05 + 0.001·s, Eq. 18) and Sect. 4
(amplifiers ±4 A; 12 trials of 2 s per track run, the circle's indices over 4.4–4.8 s).
"""

from __future__ import annotations

import math

from mlrt_design.config import Config

__all__ = ["PUBLICATION_VALUES", "CITATION", "config_value", "source_label"]

CITATION = "Xu, Zhang, Xu, Sensors 22 (2022) 4270"

#: configuration path → the publication's value (SI units, as the configuration holds them)
PUBLICATION_VALUES: dict[str, float | str] = {
    "actuation.sample_rate": 1000.0,
    "actuation.current_limit": 4.0,
    "pid.phase_margin_deg": 68.5,
    "pid.crossover_hz": 21.0,
    "pid.discretization": "zoh",
    "observer.sigma": 1000.0,
    "ilc.q_cutoff_hz": 60.0,
    "ilc.q_damping": 0.707,
    "ilc.k_p": 0.05,
    "ilc.k_d": 0.001,
    "simulation.n_trials": 12,
    "simulation.circle_trials": 12,
}


def config_value(config: Config, path: str):
    """The value at dotted `path` of `config` (e.g. "actuation.current_limit")."""
    node = config
    for part in path.split("."):
        node = getattr(node, part)
    return node


def _equal(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)


def source_label(config: Config, *paths: str, assumed: tuple[str, ...] = ()) -> str:
    """Where the values at `paths` come from: "publication" while every one equals the
    publication's, else "configuration (publication: …)" naming the publication's values;
    `assumed` lists what the toolkit assumes beside them (e.g. "delay assumed")."""
    changed = [p for p in paths if not _equal(config_value(config, p), PUBLICATION_VALUES[p])]
    if changed:
        label = (
            "configuration (publication: "
            + ", ".join(
                f"{p.rsplit('.', 1)[-1]} = {PUBLICATION_VALUES[p]:g}"
                if not isinstance(PUBLICATION_VALUES[p], str)
                else f"{p.rsplit('.', 1)[-1]} = {PUBLICATION_VALUES[p]}"
                for p in changed
            )
            + ")"
        )
    else:
        label = "publication"
    return label + (f" ({', '.join(assumed)})" if assumed else "")
