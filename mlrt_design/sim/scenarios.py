"""The experiments' signals (Sect. 4): references and the models of the external disturbances.

The experiments themselves are data in `mlrt_design.config.experiments` (the registry: reference,
disturbances, trials, windows, axis); this module evaluates them for a run.

Every disturbance is a force (Track1, N) or torque (Track2, N·m) on the table, the f_d of
θ·Ẍ = u + f_d (Eq. 7), evaluated from the *true* state inside the plant's integration.
Time-only, piecewise-constant parts (the step) are passed per sample; the polyfoam's random
force is a seeded sequence at the sample rate, interpolated linearly between samples.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np
from scipy import signal

from mlrt_design.config import Config
from mlrt_design.config.experiments import (  # the registry: shared with the design check and the report
    CIRCLE_OMEGA,
    CIRCLE_RADIUS,
    TRACK1_AMPLITUDE,
    TRACK1_CENTRE,
    TRACK2_AMPLITUDE,
    TRACK_OMEGA,
    Experiment,
    experiment_names,
    get_experiment,
    register_experiment,
    registry,
    result_tables,
    step_experiments,
    unregister_experiment,
)
from mlrt_design.config.simulation import Polyfoam

__all__ = [
    "SCENARIOS",
    "SCENARIO_NAMES",  # noqa: F822 (module __getattr__: read from the registry)
    "Scenario",
    "Experiment",
    "get_scenario",
    "register_experiment",
    "unregister_experiment",
    "reference",
    "reference_rate",
    "external_force",
    "disturbance_weights",
    "held_disturbance",
    "foam_random_force",
    "vibration_force",
    "periodic_force",
    "TABLES",  # noqa: F822 (module __getattr__: read from the registry)
    "STEP_SCENARIOS",  # noqa: F822 (module __getattr__: read from the registry)
    "STEP_TABLE_TITLE",
    "RECOVERY_FACTOR",
    "TRACK_OMEGA",
    "CIRCLE_OMEGA",
    "TRACK1_CENTRE",
    "TRACK1_AMPLITUDE",
    "TRACK2_AMPLITUDE",
    "CIRCLE_RADIUS",
]

#: one experiment of the publication (Sect. 4): `mlrt_design.config.experiments.Experiment`
Scenario = Experiment


def get_scenario(name: str) -> Scenario:
    """The experiment called `name` (`config.experiments.get_experiment`); `ConfigError` naming
    the registered ones otherwise."""
    return get_experiment(name)


#: name → experiment, in registration order (the publication's first): a live, read-only view of
#: the registry (`config.experiments.register_experiment`)
SCENARIOS = registry()


def __getattr__(name: str):
    # read from the registry when asked for, so that a registered experiment is in them:
    # SCENARIO_NAMES (the names accepted by `--scenario`), TABLES ((key, title, experiments) of
    # the results tables), STEP_SCENARIOS (the step experiments of the step-rejection table)
    if name == "SCENARIO_NAMES":
        return experiment_names()
    if name == "TABLES":
        return result_tables()
    if name == "STEP_SCENARIOS":
        return step_experiments()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def reference(scenario: Scenario, t: np.ndarray, config: Config) -> np.ndarray:
    """Desired pose at times t [s]: array (6, len(t)) of (x, y, z, α, β, γ) [m, rad]
    (`Experiment.reference`; z at the nominal gap unless the reference moves it).

    Track1: z_d = 3 + 0.5·sin(πt) mm; Track2: γ_d = 0.1·sin(πt) rad at the nominal gap;
    circle: x_d = 0.6·cos(5πt) mm, y_d = 0.6·sin(5πt) mm at the nominal gap.
    """
    return scenario.reference.pose(t, config.working_range.nominal_gap)


def reference_rate(scenario: Scenario, t: float, config: Config) -> np.ndarray:
    """Time derivative of `reference` at time t [s]: (6,) [m/s, rad/s] (exact, for the start state)."""
    del config  # the rates do not depend on the nominal gap
    return scenario.reference.rate(t)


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
    return float("complex" in scenario.disturbances), float("polyfoam" in scenario.disturbances)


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
    """The step disturbance (scenario 2's) per sample (held over [t_k, t_k+1)); zeros otherwise."""
    t = np.asarray(t, dtype=float)
    if "step" not in scenario.disturbances:
        return np.zeros(t.size)
    step = config.simulation.step
    size = step.force if scenario.axis == "z" else step.torque
    # half a sample of slack so that 5.000 s counts as on and 6.000 s as off despite rounding
    h = 1.0 / config.actuation.sample_rate
    on = (t >= step.start - 0.5 * h) & (t < step.end - 0.5 * h)
    return np.where(on, size, 0.0)


@functools.lru_cache(maxsize=32)
def _low_pass(bandwidth_hz: float, sample_rate: float) -> np.ndarray:
    """Second-order sections of the 2nd-order Butterworth low-pass of `band_limited_noise`
    (designed once per corner: a calibration draws thousands of runs at a few corners)."""
    return signal.butter(2, bandwidth_hz, fs=sample_rate, output="sos")


def band_limited_noise(
    n_samples: int, rms: float, bandwidth_hz: float, sample_rate: float, rng: np.random.Generator
) -> np.ndarray:
    """Seeded Gaussian noise through a 2nd-order Butterworth low-pass at `bandwidth_hz` (after a
    settling lead-in of 10 filter time constants), scaled to `rms` over the n_samples values."""
    lead = int(math.ceil(10.0 * sample_rate / (2.0 * math.pi * bandwidth_hz)))
    white = rng.standard_normal(n_samples + lead)
    # a copy: scipy's sosfilt takes a writable array, and the cached design must stay as designed
    coloured = signal.sosfilt(_low_pass(float(bandwidth_hz), float(sample_rate)).copy(), white)[lead:]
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
    if a1 == 0.0 and a2 == 0.0:  # also every experiment tracking no z or γ (the circle)
        return np.zeros(t.size)
    s = np.sin(scenario.reference.omega * t)
    return a1 * s + a2 * (2.0 * s * s - 1.0)


STEP_TABLE_TITLE = "Step rejection (whole run after 0.5 s)"
#: recovery threshold = this factor × e_M of the same controller's undisturbed experiment on the track
RECOVERY_FACTOR = 2.0
