"""The publication's experiments (Sect. 4): references and external disturbances.

Every disturbance is a force (Track1, N) or torque (Track2, N·m) on the table, the f_d of
θ·Ẍ = u + f_d (Eq. 7), evaluated from the *true* state inside the plant's integration.
Time-only, piecewise-constant parts (the step) are passed per sample; the polyfoam's random
force is a seeded sequence at the sample rate, interpolated linearly between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import signal

from mlrt_design._validate import one_of
from mlrt_design.config import Config
from mlrt_design.config.experiments import CIRCLE_OMEGA, TRACK_OMEGA  # shared with the design check
from mlrt_design.config.simulation import Polyfoam

__all__ = [
    "SCENARIOS",
    "SCENARIO_NAMES",
    "Scenario",
    "get_scenario",
    "reference",
    "reference_rate",
    "external_force",
    "disturbance_weights",
    "held_disturbance",
    "foam_random_force",
    "vibration_force",
    "periodic_force",
    "TABLES",
    "STEP_SCENARIOS",
    "STEP_TABLE_TITLE",
    "RECOVERY_FACTOR",
]

TRACK1_CENTRE = 3.0e-3  # z_d centre [m] (publication: 3 mm)
TRACK1_AMPLITUDE = 0.5e-3  # [m]
TRACK2_AMPLITUDE = 0.1  # [rad]
CIRCLE_RADIUS = 0.6e-3  # [m]


@dataclass(frozen=True)
class Scenario:
    """One experiment of the publication (Sect. 4).

    name: CLI name; index: the publication's scenario number (1 none, 2 step, 3 complex,
    4 polyfoam; 0 for the circle); track: "track1", "track2" or "circle"; disturbance:
    "none", "step", "complex" or "polyfoam"; axis: the tracked axis ("z", "gamma"; "xy" for
    the circle); period: one trial [s]; coupled: whether it needs the 6-DOF model.
    """

    name: str
    index: int
    track: str
    disturbance: str
    axis: str
    period: float
    coupled: bool

    @property
    def unit(self) -> str:
        """SI unit of the tracked coordinate and its errors."""
        return "rad" if self.axis == "gamma" else "m"

    def n_trials(self, config: Config) -> int:
        """Trials per run (config.simulation.n_trials, or circle_trials for the circle)."""
        sim = config.simulation
        return sim.circle_trials if self.track == "circle" else sim.n_trials


def _make() -> dict[str, Scenario]:
    out = {}
    for track, axis in (("track1", "z"), ("track2", "gamma")):
        kinds = ("none", "step", "complex", "polyfoam") if track == "track1" else ("none", "step", "complex")
        for index, kind in enumerate(kinds, start=1):
            name = f"{track}-{kind}"
            out[name] = Scenario(name, index, track, kind, axis, 2.0 * math.pi / TRACK_OMEGA, False)
    out["circle"] = Scenario("circle", 0, "circle", "none", "xy", 2.0 * math.pi / CIRCLE_OMEGA, True)
    return out


#: name → scenario, in the publication's order
SCENARIOS: dict[str, Scenario] = _make()
#: the scenario names accepted by `--scenario`
SCENARIO_NAMES: tuple[str, ...] = tuple(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    """The scenario called `name`; `MlrtInputError` naming the allowed ones otherwise."""
    one_of("scenario", name, SCENARIO_NAMES)
    return SCENARIOS[name]


def reference(scenario: Scenario, t: np.ndarray, config: Config) -> np.ndarray:
    """Desired pose at times t [s]: array (6, len(t)) of (x, y, z, α, β, γ) [m, rad].

    Track1: z_d = 3 + 0.5·sin(πt) mm; Track2: γ_d = 0.1·sin(πt) rad at the nominal gap;
    circle: x_d = 0.6·cos(5πt) mm, y_d = 0.6·sin(5πt) mm at the nominal gap.
    """
    t = np.asarray(t, dtype=float)
    pose = np.zeros((6, t.size))
    pose[2] = config.working_range.nominal_gap
    if scenario.track == "track1":
        pose[2] = TRACK1_CENTRE + TRACK1_AMPLITUDE * np.sin(TRACK_OMEGA * t)
    elif scenario.track == "track2":
        pose[5] = TRACK2_AMPLITUDE * np.sin(TRACK_OMEGA * t)
    else:
        pose[0] = CIRCLE_RADIUS * np.cos(CIRCLE_OMEGA * t)
        pose[1] = CIRCLE_RADIUS * np.sin(CIRCLE_OMEGA * t)
    return pose


def reference_rate(scenario: Scenario, t: float, config: Config) -> np.ndarray:
    """Time derivative of `reference` at time t [s]: (6,) [m/s, rad/s] (exact, for the start state)."""
    del config  # the rates do not depend on the nominal gap
    rate = np.zeros(6)
    if scenario.track == "track1":
        rate[2] = TRACK1_AMPLITUDE * TRACK_OMEGA * math.cos(TRACK_OMEGA * t)
    elif scenario.track == "track2":
        rate[5] = TRACK2_AMPLITUDE * TRACK_OMEGA * math.cos(TRACK_OMEGA * t)
    else:
        rate[0] = -CIRCLE_RADIUS * CIRCLE_OMEGA * math.sin(CIRCLE_OMEGA * t)
        rate[1] = CIRCLE_RADIUS * CIRCLE_OMEGA * math.cos(CIRCLE_OMEGA * t)
    return rate


def _complex_force(z, t):
    """F_dis = sin(2 z_p) + sin(4πt) + arccot(z_p) + e^(−z_p) [N], z_p = z in mm (Sect. 4, the complex disturbance)."""
    zp = 1e3 * z
    # arccot(x) = π/2 − atan(x): the branch continuous through 0, equal to atan(1/x) for x > 0
    return ca.sin(2.0 * zp) + ca.sin(4.0 * math.pi * t) + (0.5 * math.pi - ca.atan(zp)) + ca.exp(-zp)


def _complex_torque(g, t):
    """T_dis = 0.6·[sin(2πt + π/2) + cos(3γ + π/2) + e^(−10γ) + atan(20γ) + 30γ² + sin(πt) + 1.5] [N·m]."""
    bracket = (
        ca.sin(2.0 * math.pi * t + 0.5 * math.pi)
        + ca.cos(3.0 * g + 0.5 * math.pi)
        + ca.exp(-10.0 * g)
        + ca.atan(20.0 * g)
        + 30.0 * g**2
        + ca.sin(math.pi * t)
        + 1.5
    )
    return 0.6 * bracket  # the publication's 600 N·mm per unit


def _foam_force(z, zdot, f_random, foam: Polyfoam):
    """Contact force of the polyfoam block on the table along z [N] (negative: pushes down)."""
    depth = z - foam.contact_height
    elastic = ca.fmax(0.0, foam.stiffness * depth + foam.damping * zdot)
    return -ca.if_else(depth > 0.0, elastic + f_random, 0.0)


def disturbance_weights(scenario: Scenario) -> tuple[float, float]:
    """(complex, foam) switches of `scenario`'s state-dependent disturbances: 1.0 on, 0.0 off."""
    return float(scenario.disturbance == "complex"), float(scenario.disturbance == "polyfoam")


def external_force(axis: str, polyfoam: Polyfoam, q, qdot, t, held, f_random, complex_on, foam_on):
    """f_d on `axis` ("z" [N] or "gamma" [N·m]) as a CasADi expression, at true position q, rate qdot, time t.

    polyfoam: the foam block's parameters (config.simulation.polyfoam); held: the per-sample, piecewise-constant part (the step); f_random: the foam's random
    force at time t [N]; complex_on, foam_on: 0/1 switches (numbers or SX) of the complex
    disturbance and of the polyfoam contact (z only).
    """
    if axis == "z":
        return held + complex_on * _complex_force(q, t) + foam_on * _foam_force(q, qdot, f_random, polyfoam)
    if axis == "gamma":
        return held + complex_on * _complex_torque(q, t)
    return held


def held_disturbance(scenario: Scenario, t: np.ndarray, config: Config) -> np.ndarray:
    """The step disturbance of scenario 2 per sample (held over [t_k, t_k+1)); zeros otherwise."""
    t = np.asarray(t, dtype=float)
    if scenario.disturbance != "step":
        return np.zeros(t.size)
    step = config.simulation.step
    size = step.force if scenario.axis == "z" else step.torque
    # half a sample of slack so that 5.000 s counts as on and 6.000 s as off despite rounding
    h = 1.0 / config.actuation.sample_rate
    on = (t >= step.start - 0.5 * h) & (t < step.end - 0.5 * h)
    return np.where(on, size, 0.0)


def band_limited_noise(
    n_samples: int, rms: float, bandwidth_hz: float, sample_rate: float, rng: np.random.Generator
) -> np.ndarray:
    """Seeded Gaussian noise through a 2nd-order Butterworth low-pass at `bandwidth_hz` (after a
    settling lead-in of 10 filter time constants), scaled to `rms` over the n_samples values."""
    lead = int(math.ceil(10.0 * sample_rate / (2.0 * math.pi * bandwidth_hz)))
    white = rng.standard_normal(n_samples + lead)
    sos = signal.butter(2, bandwidth_hz, fs=sample_rate, output="sos")
    coloured = signal.sosfilt(sos, white)[lead:]
    actual = float(np.sqrt(np.mean(coloured**2)))
    return coloured * (rms / actual) if actual > 0 else coloured


def foam_random_force(n_samples: int, config: Config, rng: np.random.Generator) -> np.ndarray:
    """Seeded band-limited random force at the sample instants, (n_samples + 1,) [N]:
    `band_limited_noise` at polyfoam.random_bandwidth_hz, RMS polyfoam.random_rms over the run."""
    foam = config.simulation.polyfoam
    return band_limited_noise(
        n_samples + 1, foam.random_rms, foam.random_bandwidth_hz, config.actuation.sample_rate, rng
    )


def vibration_force(
    scenario: Scenario, n_samples: int, config: Config, rng: np.random.Generator
) -> np.ndarray:
    """The non-repetitive force on the tracked axis per sample, (n_samples,) [N or N·m]
    (config.simulation.vibration): `band_limited_noise` on z (Track1) or γ (Track2); zeros for the
    circle and when the RMS is 0 (the generator is then not drawn from)."""
    vib = config.simulation.vibration
    size = {"z": vib.force, "gamma": vib.torque}.get(scenario.axis, 0.0)
    if size == 0.0:
        return np.zeros(n_samples)
    return band_limited_noise(n_samples, size, vib.bandwidth_hz, config.actuation.sample_rate, rng)


def periodic_force(scenario: Scenario, t: np.ndarray, config: Config) -> np.ndarray:
    """The trial-synchronous force on the tracked axis per sample, (len(t),) [N or N·m]
    (config.simulation.periodic): f = a_1·T_1(s) + a_2·T_2(s), s = sin(ωt) the normalised
    position along the Track1/Track2 stroke (`reference`), T_1(s) = s, T_2(s) = 2s² − 1; the
    same every trial (the trial is one period). Zeros for the circle.
    """
    t = np.asarray(t, dtype=float)
    per = config.simulation.periodic
    a1, a2 = {"z": (per.force_1, per.force_2), "gamma": (per.torque_1, per.torque_2)}.get(
        scenario.axis, (0.0, 0.0)
    )
    if scenario.track not in ("track1", "track2") or (a1 == 0.0 and a2 == 0.0):
        return np.zeros(t.size)
    s = np.sin(TRACK_OMEGA * t)
    return a1 * s + a2 * (2.0 * s * s - 1.0)


#: table layout of the publication: (title, scenarios as columns)
TABLES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    (
        "track1",
        "Track1 (z), tracking error",
        ("track1-none", "track1-step", "track1-complex", "track1-polyfoam"),
    ),
    ("track2", "Track2 (γ), tracking error", ("track2-none", "track2-step", "track2-complex")),
    ("circle", "Circle (x–y), contour error", ("circle",)),
)

#: the step experiments of the step-rejection table (not in TABLES: no convergence figure of its own)
STEP_SCENARIOS: tuple[str, ...] = ("track1-step", "track2-step")
STEP_TABLE_TITLE = "Step rejection (whole run after 0.5 s)"
#: recovery threshold = this factor × e_M of the same controller's "none" experiment
RECOVERY_FACTOR = 2.0
