"""The physical parameters a calibration may identify: keys, units, bounds and the reason for each.

Three kinds, reported apart:

- **input side** (``side="input"``): forces on the mover that the observer sees (it estimates
  every force that enters with the command, Sect. 3.2): the non-repetitive vibration force on z and
  torque on γ (`config.simulation.vibration`) and the polyfoam block's random contact force
  (`config.simulation.polyfoam.random_rms`, the assumed contact model);
- **measurement side** (``side="measurement"``): what the sensors add, which the observer cannot
  tell from motion (it sees the measurement only) and which learning can act on only where it
  repeats: the raw-sample noise on translations and rotations (`config.simulation.noise`) and
  the sensors' latency (`config.simulation.measurement.latency`);
- **the data set's controller** (``side="dataset-controller"``): details the data set leaves
  unstated, identified only as labelled assumptions about the controller that produced it
  (`config.dataset`), never applied to the configured design: the low-pass filter on D̂.

Every parameter is searched in a transformed coordinate — log10 for the magnitudes, which span
decades; linear for the latency, whose lower bound is 0 — between physical bounds stated with
their reason. The parameters that change the compiled loop (none of the plant ones: they are
per-sample signals; the D̂ filter of the data set's controller is compiled, ~0.3 s per value)
are listed in `COMPILED`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mlrt_design._validate import fail
from mlrt_design.config import Config
from mlrt_design.sim.controllers import get_controller
from mlrt_design.sim.scenarios import get_scenario

__all__ = [
    "CalibrationParameter",
    "PARAMETERS",
    "PARAMETER_NAMES",
    "DEFAULT_PARAMETERS",
    "COMPILED",
    "get_parameter",
    "apply_parameters",
    "parameter_values",
]


@dataclass(frozen=True)
class CalibrationParameter:
    """One identifiable parameter.

    name: short name (CLI, tables); key: the dotted configuration key it sets; unit: SI unit of
    the key; low, high: physical bounds [unit]; scale: "log" (searched as log10) or "linear";
    side: "input", "measurement" or "dataset-controller"; axes: the experiment axes whose runs it
    changes ("z", "gamma", "xy"); dc_only: it changes only runs with the disturbance
    compensation (M2, M4); reason: why the bounds are what they are; display: (factor, unit) for
    tables.
    """

    name: str
    key: str
    unit: str
    low: float
    high: float
    scale: str
    side: str
    axes: tuple[str, ...]
    reason: str
    display: tuple[float, str]
    dc_only: bool = False
    disturbances: tuple[str, ...] | None = None

    def to_search(self, value: float) -> float:
        """The search coordinate of a value [unit]: log10(value) or value."""
        return math.log10(value) if self.scale == "log" else float(value)

    def from_search(self, x: float) -> float:
        """The value [unit] of a search coordinate."""
        return 10.0**x if self.scale == "log" else float(x)

    @property
    def search_bounds(self) -> tuple[float, float]:
        return self.to_search(self.low), self.to_search(self.high)

    def affects(self, controller: str, scenario: str) -> bool:
        """Whether the parameter changes the run of `controller` on `scenario`."""
        if self.dc_only and not get_controller(controller).dc:
            return False
        scen = get_scenario(scenario)
        if self.disturbances is not None and scen.disturbance not in self.disturbances:
            return False
        return scen.axis in self.axes


#: every identifiable parameter: name, configuration key, unit, physical bounds with their reason, side
PARAMETERS: tuple[CalibrationParameter, ...] = (
    CalibrationParameter(
        "noise_position",
        "simulation.noise.position",
        "m",
        0.05e-6,
        20e-6,
        "log",
        "measurement",
        ("z", "xy"),
        "raw-sample noise of a laser triangulation sensor, 1σ: from 0.05 µm (averaged repeatability "
        "of the best sensors) to 20 µm (the coarsest class read single-shot at 10 kHz)",
        (1e6, "µm"),
    ),
    CalibrationParameter(
        "noise_angle",
        "simulation.noise.angle",
        "rad",
        0.5e-6,
        200e-6,
        "log",
        "measurement",
        ("gamma", "xy"),
        "raw-sample noise of an angle from two sensors ~0.1 m apart, 1σ: 0.05–20 µm of sensor "
        "noise over 0.1 m gives 0.5–200 µrad",
        (1e6, "µrad"),
    ),
    CalibrationParameter(
        "latency",
        "simulation.measurement.latency",
        "s",
        0.0,
        1.0e-3,
        "linear",
        "measurement",
        ("z", "gamma", "xy"),
        "output latency of a digital displacement sensor and its interface, 0 to 1 ms (one control "
        "sample); beyond it the publication's observer (σ = 1000) no longer holds the step",
        (1e3, "ms"),
    ),
    CalibrationParameter(
        "vibration_force",
        "simulation.vibration.force",
        "N",
        1e-4,
        2.0,
        "log",
        "input",
        ("z",),
        "RMS non-repetitive force on z (floor vibration, cable drag): 0.1 mN to 2 N (an eighth of the "
        "mover's weight; a floor exciting more would not be used for a precision stage)",
        (1.0, "N"),
    ),
    CalibrationParameter(
        "vibration_torque",
        "simulation.vibration.torque",
        "N·m",
        1e-5,
        0.3,
        "log",
        "input",
        ("gamma",),
        "RMS non-repetitive torque on γ: 0.01 mN·m to 0.3 N·m (a fifth of the 1.45 N·m step of scenario 2)",
        (1e3, "N·mm"),
    ),
    CalibrationParameter(
        "foam_random",
        "simulation.polyfoam.random_rms",
        "N",
        0.01,
        5.0,
        "log",
        "input",
        ("z",),
        "RMS of the foam block's random contact force (the assumed polyfoam model of Sect. 4 scenario "
        "4): 0.01 N (a foam that only creeps) to 5 N (a third of the mover's weight, the block then "
        "lifting the table off its gap)",
        (1.0, "N"),
        disturbances=("polyfoam",),
    ),
    CalibrationParameter(
        "observer_lowpass",
        "dataset.observer_lowpass_hz",
        "Hz",
        5.0,
        450.0,
        "log",
        "dataset-controller",
        ("z", "gamma", "xy"),
        "a low-pass filter on D̂ (Sect. 3.2 allows one for noise and does not give it): from 5 Hz "
        "(an observer slower than the 21 Hz loop would reject nothing) to 450 Hz (just below the "
        "500 Hz Nyquist frequency)",
        (1.0, "Hz"),
        dc_only=True,
    ),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
#: identified when the caller names none
DEFAULT_PARAMETERS: tuple[str, ...] = PARAMETER_NAMES
#: parameters whose every new value recompiles the loop
COMPILED: frozenset[str] = frozenset({"observer_lowpass"})


def get_parameter(name: str) -> CalibrationParameter:
    """The parameter called `name` (one of `PARAMETER_NAMES`)."""
    for p in PARAMETERS:
        if p.name == name:
            return p
    fail("parameters", "names from " + ", ".join(PARAMETER_NAMES), name)
    raise AssertionError  # unreachable: fail raises


def parameter_values(config: Config, names: tuple[str, ...]) -> dict[str, float]:
    """The values [SI] the configuration holds for `names` (a D̂ filter of 0 = as configured:
    `observer.lowpass_hz`, or the upper bound when that is off too)."""
    out = {}
    for name in names:
        p = get_parameter(name)
        section, *rest = p.key.split(".")
        value = getattr(config, section)
        for part in rest:
            value = getattr(value, part)
        if name == "observer_lowpass" and value == 0.0:
            value = config.observer.lowpass_hz or p.high
        out[name] = float(value)
    return out


def apply_parameters(config: Config, values: dict[str, float]) -> Config:
    """`config` with the calibration parameters' keys set to `values` [SI] (nothing else changed)."""
    data = config.to_dict()
    for name, value in values.items():
        p = get_parameter(name)
        node = data
        *path, last = p.key.split(".")
        for part in path:
            node = node[part]
        node[last] = float(value)
    return Config.from_dict(data)
