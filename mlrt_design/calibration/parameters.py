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
  (`config.dataset`), never applied to the configured design: the low-pass filter on D̂, shared
  or per axis (z and γ apart: one filter need not serve both axes' step rejection), and the
  effective learning gains (a scale on k_ip and k_id of Eq. 18), which only M3/M4 cells reach.

The input side also holds the repeatable part of the force-map error: along the Track1/Track2
stroke the trial-synchronous force (`config.simulation.periodic`), the first two Chebyshev
harmonics of the position (`sim.scenarios.periodic_force`), which the noise cannot stand in for
since learning removes it and not the noise; in the x–y plane, which the circle tracks, its first
order in the displacement, f_xy = K·(x, y) (`config.simulation.lateral`: its radial and
anisotropic parts are identified, a constant and a twice-per-trial radial error on the circle,
which its e_RMS and e_M tell apart).

Every parameter is searched in a transformed coordinate — log10 for the magnitudes, which span
decades; linear for the latency, whose lower bound is 0; asinh(v / v₀) for the signed amplitudes
of the periodic force, logarithmic above v₀ and linear through 0 — between physical bounds stated
with their reason. None of them changes the compiled loop: the plant's are per-sample signals,
and the data set's observer reaches the loop as its matrices (`sim.loop.OBSERVER_SIGNAL`). A
per-axis D̂ filter overrides the shared one on its axis (`overrides`): fitted together, the
shared one reaches only the circle.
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
    "get_parameter",
    "apply_parameters",
    "parameter_values",
    "reaches",
    "needed_cells",
]


@dataclass(frozen=True)
class CalibrationParameter:
    """One identifiable parameter.

    Attributes
    ----------
    name : str
        Short name (CLI, tables).
    key : str
        The dotted configuration key it sets.
    unit : str
        SI unit of the key.
    low, high : float
        Physical bounds [unit].
    scale : str
        "log" (searched as log10), "linear", or "asinh" (searched as asinh(value /
        unit_scale), signed).
    side : str
        "input", "measurement" or "dataset-controller".
    axes : tuple[str, ...]
        The experiment axes whose runs it changes ("z", "gamma", "xy").
    reason : str
        Why the bounds are what they are.
    display : tuple[float, str]
        (factor, unit) for tables: the value [unit] times factor, in that unit.
    dc_only : bool
        It changes only runs with the disturbance compensation (M2, M4).
    disturbances : tuple[str, ...] or None
        It changes only runs of experiments with one of these disturbances; None: any.
    ilc_only : bool
        It changes only runs with learning (M3, M4).
    unit_scale : float
        The scale of the "asinh" search coordinate [unit].
    overrides : str or None
        The parameter this one replaces on its axes when set.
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
    ilc_only: bool = False
    unit_scale: float = 1.0
    overrides: str | None = None

    def to_search(self, value: float) -> float:
        """The search coordinate of a value [unit]: log10(value), asinh(value / unit_scale) or value."""
        if self.scale == "log":
            return math.log10(value)
        if self.scale == "asinh":
            return math.asinh(value / self.unit_scale)
        return float(value)

    def from_search(self, x: float) -> float:
        """The value [unit] of a search coordinate."""
        if self.scale == "log":
            return 10.0**x
        if self.scale == "asinh":
            return self.unit_scale * math.sinh(x)
        return float(x)

    @property
    def search_bounds(self) -> tuple[float, float]:
        return self.to_search(self.low), self.to_search(self.high)

    def affects(self, controller: str, scenario: str) -> bool:
        """Whether the parameter changes the run of `controller` on `scenario`."""
        spec = get_controller(controller)
        if (self.dc_only and not spec.dc) or (self.ilc_only and not spec.ilc):
            return False
        scen = get_scenario(scenario)
        if self.disturbances is not None and not set(scen.disturbances) & set(self.disturbances):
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
    CalibrationParameter(
        "periodic_force_1",
        "simulation.periodic.force_1",
        "N",
        -2.0,
        2.0,
        "asinh",
        "input",
        ("z",),
        "trial-synchronous force on z proportional to z − z_c along the stroke (T_1: the slope of the "
        "force-map error), signed, within ±2 N (an eighth of the mover's weight, as the vibration); "
        "searched as asinh(f / 1 mN): below 1 mN it moves the tracking error by less than 0.01 µm",
        (1.0, "N"),
        unit_scale=1e-3,
    ),
    CalibrationParameter(
        "periodic_force_2",
        "simulation.periodic.force_2",
        "N",
        -2.0,
        2.0,
        "asinh",
        "input",
        ("z",),
        "trial-synchronous force on z quadratic in z − z_c (T_2, at twice the trial frequency: the "
        "curvature of the force-map error), signed, within ±2 N as T_1",
        (1.0, "N"),
        unit_scale=1e-3,
    ),
    CalibrationParameter(
        "periodic_torque_1",
        "simulation.periodic.torque_1",
        "N·m",
        -0.3,
        0.3,
        "asinh",
        "input",
        ("gamma",),
        "trial-synchronous torque on γ proportional to γ along the stroke (T_1), signed, within "
        "±0.3 N·m (a fifth of the 1.45 N·m step of scenario 2, as the vibration); searched as "
        "asinh(T / 0.1 mN·m)",
        (1e3, "N·mm"),
        unit_scale=1e-4,
    ),
    CalibrationParameter(
        "periodic_torque_2",
        "simulation.periodic.torque_2",
        "N·m",
        -0.3,
        0.3,
        "asinh",
        "input",
        ("gamma",),
        "trial-synchronous torque on γ quadratic in γ (T_2), signed, within ±0.3 N·m as T_1",
        (1e3, "N·mm"),
        unit_scale=1e-4,
    ),
    CalibrationParameter(
        "observer_lowpass_z",
        "dataset.observer_lowpass_hz_z",
        "Hz",
        5.0,
        450.0,
        "log",
        "dataset-controller",
        ("z",),
        "the D̂ low-pass filter of the z observer alone (the data set's step peaks on z and on γ "
        "need not share one): the bounds of the shared filter",
        (1.0, "Hz"),
        dc_only=True,
        overrides="observer_lowpass",
    ),
    CalibrationParameter(
        "observer_lowpass_gamma",
        "dataset.observer_lowpass_hz_gamma",
        "Hz",
        5.0,
        450.0,
        "log",
        "dataset-controller",
        ("gamma",),
        "the D̂ low-pass filter of the γ observer alone: the bounds of the shared filter",
        (1.0, "Hz"),
        dc_only=True,
        overrides="observer_lowpass",
    ),
    CalibrationParameter(
        "lateral_radial",
        "simulation.lateral.radial",
        "N/m",
        -5000.0,
        5000.0,
        "asinh",
        "input",
        ("xy",),
        "the radial part k_r of the x–y force-map error (positive away from the centre), signed, "
        "within ±5000 N/m (3 N at the circle's 0.6 mm radius, an eighth of the mover's weight, as "
        "the other forces); searched as asinh(k / 10 N/m): below 10 N/m (6 mN on the circle) it "
        "moves the contour error by less than 0.1 µm",
        (1.0, "N/m"),
        unit_scale=10.0,
    ),
    CalibrationParameter(
        "lateral_anisotropic",
        "simulation.lateral.anisotropic",
        "N/m",
        0.0,
        5000.0,
        "asinh",
        "input",
        ("xy",),
        "the anisotropic part k_a of the x–y force-map error, 0 to 5000 N/m: along the circle it "
        "moves the contour error at twice the trial frequency, and its sign (and the diagonal part "
        "k_s) only shifts that error's phase, which e_RMS and e_M do not see, so its size is "
        "identified, with the x axis the stiffer by convention",
        (1.0, "N/m"),
        unit_scale=10.0,
    ),
    CalibrationParameter(
        "learning_gain_scale",
        "dataset.learning_gain_scale",
        "-",
        0.1,
        30.0,
        "log",
        "dataset-controller",
        ("z", "gamma", "xy"),
        "the data set's learning gains k_ip, k_id relative to the configured G_ILC (Eq. 18): from 0.1 "
        "(a law ten times slower, learning 0.5 % per trial at the publication's k_ip = 0.05) to 30 "
        "(k_ip = 1.5: Theorem 1 needs k_ip < 2 where the loop tracks, so faster laws diverge)",
        (1.0, "×"),
        ilc_only=True,
    ),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
#: identified when the caller names none: the family whose every term earns its place on the
#: publication's data set. With all of `PARAMETER_NAMES` the fit of the shipped cells had
#: χ² 799, AIC 825, BIC 838 against χ² 706, AIC 720, BIC 727 for the first seven (the periodic
#: force takes over part of the Track1 error there and the unreachable circle cells grow); the
#: x–y force-map error's radial and anisotropic parts reach the circle, and with them the fit has
#: χ² 64, AIC 82, BIC 91 (ΔAIC of each alone: +2.2 and +304). The periodic terms, the per-axis D̂
#: filters and the learning-gain scale are asked for by name (``--parameters``) when a data set
#: has the cells that reach them (M3/M4, step peaks per axis)
DEFAULT_PARAMETERS: tuple[str, ...] = (
    "noise_position",
    "noise_angle",
    "latency",
    "vibration_force",
    "vibration_torque",
    "foam_random",
    "observer_lowpass",
    "lateral_radial",
    "lateral_anisotropic",
)


def get_parameter(name: str) -> CalibrationParameter:
    """The parameter called `name` (one of `PARAMETER_NAMES`)."""
    for p in PARAMETERS:
        if p.name == name:
            return p
    fail("parameters", "names from " + ", ".join(PARAMETER_NAMES), name)
    raise AssertionError  # unreachable: fail raises


def parameter_values(config: Config, names: tuple[str, ...]) -> dict[str, float]:
    """The values [SI] the configuration holds for `names` (a D̂ filter of 0 = as configured: a
    per-axis one the shared `dataset.observer_lowpass_hz`, that one `observer.lowpass_hz`, or the
    upper bound when that is off too)."""
    out = {}
    for name in names:
        p = get_parameter(name)
        section, *rest = p.key.split(".")
        value = getattr(config, section)
        for part in rest:
            value = getattr(value, part)
        if p.key.startswith("dataset.observer_lowpass_hz") and value == 0.0:
            value = config.dataset.observer_lowpass_hz or config.observer.lowpass_hz or p.high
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


def _key_value(config: Config, key: str):
    section, *rest = key.split(".")
    value = getattr(config, section)
    for part in rest:
        value = getattr(value, part)
    return value


def reaches(p: CalibrationParameter, run: tuple[str, str], names: tuple[str, ...], config: Config) -> bool:
    """Whether `p` changes the run (controller, scenario) when `names` are fitted on `config`: it
    affects the run and no parameter that overrides it on the run's axis is fitted or set."""
    if not p.affects(*run):
        return False
    for q in PARAMETERS:
        if q.overrides == p.name and q.affects(*run) and (q.name in names or _key_value(config, q.key)):
            return False
    return True


def needed_cells(p: CalibrationParameter, names: tuple[str, ...], config: Config) -> str:
    """The cells that would reach `p` when `names` are fitted on `config`, in words ("a cell of M3
    or M4 on Track1 (z) or Track2 (γ) or the circle")."""
    from mlrt_design.config.experiments import experiments
    from mlrt_design.sim.controllers import CONTROLLER_NAMES

    runs = [
        (c, e.name) for c in CONTROLLER_NAMES for e in experiments() if reaches(p, (c, e.name), names, config)
    ]
    if not runs:
        return "no cell (another fitted or set parameter overrides it on every axis)"
    controllers = list(dict.fromkeys(c for c, _ in runs))
    scenarios = list(dict.fromkeys(s for _, s in runs))
    order = [e.name for e in experiments()]  # the trajectories in the registry's order
    where = " or ".join(
        dict.fromkeys(get_scenario(s).description for s in sorted(scenarios, key=order.index))
    )
    if p.disturbances is not None:
        where += " with the " + " or ".join(p.disturbances) + " disturbance"
    return f"a cell of {' or '.join(controllers)} on {where}"
