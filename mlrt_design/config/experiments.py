"""The experiments (Sect. 4) as data: one registry every other module iterates over or asks.

An `Experiment` is everything a run, the design check and the report need to know about one of
the publication's experiments: its reference (`Reference`: sinusoids on pose coordinates), its
disturbances (names of `DISTURBANCES`, whose models live in `mlrt_design.sim.scenarios`), its
trial (one reference period; trials of equal length share a `trial` name, the design check's
lifted and back-to-back maps are evaluated per trial) and trial count (the
``config.simulation`` key holding it), the windows its indices are taken over
(`Experiment.last_trial_window`, `Experiment.settle`), its tracked axis (``"xy"``: the contour
error of an x–y circle) and whether it needs the coupled 6-DOF table, and the table of results it
belongs to.

The publication's eight experiments are registered below, in the publication's order (the order
seeds each experiment's random sequences, `sim.plan.scenario_rngs`). Adding an experiment is one
`register_experiment` call; `unregister_experiment` removes it again. `check` (the trial lengths),
`simulate`/`paper` (reference, disturbances, trials, error), the measured data and the report
(tables, windows, step table) then handle it.

- Track1 / Track2: z_d = 3 + 0.5·sin(πt) mm, γ_d = 0.1·sin(πt) rad: ω = π rad/s, period 2 s.
- Circle: x_d = 0.6·cos(5πt) mm, y_d = 0.6·sin(5πt) mm: ω = 5π rad/s, period 0.4 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from mlrt_design._validate import fail, one_of, positive

__all__ = [
    "Wave",
    "Reference",
    "Experiment",
    "DISTURBANCES",
    "POSE",
    "register_experiment",
    "unregister_experiment",
    "get_experiment",
    "experiments",
    "experiment_names",
    "result_tables",
    "step_experiments",
    "undisturbed_experiment",
    "window_groups",
    "trial_periods",
    "TRACK_OMEGA",
    "CIRCLE_OMEGA",
    "TRACK1_CENTRE",
    "TRACK1_AMPLITUDE",
    "TRACK2_AMPLITUDE",
    "CIRCLE_RADIUS",
    "TRIAL_PERIODS",  # noqa: F822 (module __getattr__: read from the registry)
    "HARMONIC_FRACTION",
    "LEARNING_BAND_HZ",
    "trial_samples",
    "trial_lengths",
]

TRACK_OMEGA = math.pi
"""angular frequency of the Track1 and Track2 references [rad/s] (period 2 s)"""
CIRCLE_OMEGA = 5.0 * math.pi
"""angular frequency of the circle reference [rad/s] (period 0.4 s)"""
TRACK1_CENTRE = 3.0e-3  # z_d centre [m] (publication: 3 mm)
TRACK1_AMPLITUDE = 0.5e-3  # [m]
TRACK2_AMPLITUDE = 0.1  # [rad]
CIRCLE_RADIUS = 0.6e-3  # [m]

#: the pose coordinates a reference moves, in the plant's order
POSE: tuple[str, ...] = ("x", "y", "z", "alpha", "beta", "gamma")
#: the disturbance models an experiment may switch on (`mlrt_design.sim.scenarios`): "step" (the
#: force or torque of config.simulation.step on the tracked axis), "complex" (the state- and
#: time-dependent force on z or torque on γ of Sect. 4), "polyfoam" (the foam block's contact on z)
DISTURBANCES: tuple[str, ...] = ("step", "complex", "polyfoam")


@dataclass(frozen=True)
class Wave:
    """One reference component: pose[axis] = centre + amplitude·shape(ω·t) [m or rad].

    shape: "sin" or "cos"; centre None: no offset (the coordinate oscillates about 0; a z wave
    names its centre, the gap).
    """

    axis: str
    amplitude: float
    shape: str = "sin"
    centre: float | None = None

    def __post_init__(self) -> None:
        one_of("wave.axis", self.axis, POSE)
        one_of("wave.shape", self.shape, ("sin", "cos"))

    def value(self, omega: float, t: np.ndarray) -> np.ndarray:
        wave = self.amplitude * (np.sin(omega * t) if self.shape == "sin" else np.cos(omega * t))
        return wave if self.centre is None else self.centre + wave

    def rate(self, omega: float, t: float) -> float:
        if self.shape == "sin":
            return self.amplitude * omega * math.cos(omega * t)
        return -self.amplitude * omega * math.sin(omega * t)

    @property
    def largest(self) -> float:
        """Largest |value| [m or rad] (the centre's side of the stroke)."""
        return self.amplitude if self.centre is None else self.centre + self.amplitude


@dataclass(frozen=True)
class Reference:
    """The repeated desired pose: `waves` at angular frequency `omega` [rad/s]; the coordinates
    no wave moves stay at rest (z at config.working_range.nominal_gap, the others at 0)."""

    omega: float
    waves: tuple[Wave, ...]

    def __post_init__(self) -> None:
        positive("reference.omega", self.omega)
        axes = [w.axis for w in self.waves]
        if len(set(axes)) != len(axes):
            fail("reference.waves", "one wave per pose coordinate", tuple(axes))

    @property
    def period(self) -> float:
        """One trial: one period 2π/ω [s]."""
        return 2.0 * math.pi / self.omega

    def wave(self, axis: str) -> Wave | None:
        return next((w for w in self.waves if w.axis == axis), None)

    def pose(self, t: np.ndarray, nominal_gap: float) -> np.ndarray:
        """(6, len(t)) desired pose (x, y, z, α, β, γ) at times t [s] [m, rad]."""
        t = np.asarray(t, dtype=float)
        pose = np.zeros((6, t.size))
        pose[2] = nominal_gap
        for w in self.waves:
            pose[POSE.index(w.axis)] = w.value(self.omega, t)
        return pose

    def rate(self, t: float) -> np.ndarray:
        """(6,) exact time derivative of `pose` at time t [s] [m/s, rad/s]."""
        rate = np.zeros(6)
        for w in self.waves:
            rate[POSE.index(w.axis)] = w.rate(self.omega, t)
        return rate


@dataclass(frozen=True)
class Experiment:
    """One experiment: a reference, its disturbances, trials, index windows, axis and table.

    Attributes
    ----------
    name : str
        The CLI name (``--scenario``).
    index : int
        The publication's scenario number (1 none, 2 step, 3 complex, 4 polyfoam; 0 for the
        circle).
    track : str
        The trajectory's name ("track1", …), also the key of the results table it is a column
        of.
    label : str
        The trajectory's short name in prose ("Track1", "circle").
    description : str
        The trajectory in a phrase ("Track1 (z)", "the circle").
    title : str
        The caption of that results table.
    axis : str
        The tracked axis ("z", "gamma"; "xy": the contour error of an x–y circle).
    reference : Reference
        The desired pose.
    disturbances : tuple[str, ...]
        Names of `DISTURBANCES`; empty: undisturbed.
    trial : str
        The name of its trial length ("track": 2 s, "circle": 0.4 s; the design check's
        per-trial figures are named by it); default: its `track`.
    trials_key : str
        The ``config.simulation`` key holding the trial count.
    coupled : bool
        Whether it needs the 6-DOF table (moving x and y).
    settle : float
        e_max_all is the largest error after this time [s].
    """

    name: str
    index: int
    track: str
    label: str
    description: str
    title: str
    axis: str
    reference: Reference
    disturbances: tuple[str, ...] = ()
    trial: str = ""
    trials_key: str = "n_trials"
    coupled: bool = False
    settle: float = 0.5

    def __post_init__(self) -> None:
        if not self.trial:
            object.__setattr__(self, "trial", self.track)
        one_of("experiment.axis", self.axis, (*POSE, "xy"))
        for kind in self.disturbances:
            one_of("experiment.disturbances", kind, DISTURBANCES)
        one_of("experiment.trials_key", self.trials_key, ("n_trials", "circle_trials"))
        if self.contour and not self.coupled:
            fail("experiment.coupled", f"True for the x–y contour experiment {self.name!r}", self.coupled)

    @property
    def period(self) -> float:
        """One trial [s]: one period of the reference."""
        return self.reference.period

    @property
    def contour(self) -> bool:
        """Whether its error is the contour error of an x–y circle (else r − x on `axis`)."""
        return self.axis == "xy"

    @property
    def contour_radius(self) -> float:
        """The circle's radius [m] (the x wave's amplitude), for the contour error."""
        return self.reference.wave("x").amplitude

    @property
    def tracked_axes(self) -> tuple[str, ...]:
        """The coordinates whose reference and position its error is made of."""
        return ("x", "y") if self.contour else (self.axis,)

    @property
    def unit(self) -> str:
        """SI unit of the tracked coordinate and its errors."""
        return "rad" if self.axis in ("alpha", "beta", "gamma") else "m"

    @property
    def disturbance(self) -> str:
        """The disturbances in words: "none", or their names joined by "+"."""
        return "+".join(self.disturbances) if self.disturbances else "none"

    def disturbed_by(self, kind: str) -> bool:
        """Whether disturbance `kind` (one of `DISTURBANCES`) acts in this experiment."""
        one_of("disturbance", kind, DISTURBANCES)
        return kind in self.disturbances

    @property
    def error_limit(self) -> float:
        """Largest plausible error [m or rad]: the tracked reference's amplitude (the circle's radius)."""
        return self.reference.wave(self.tracked_axes[0]).amplitude

    @property
    def largest_reference(self) -> float:
        """Largest |reference| of the tracked axes [m or rad] (centre + amplitude)."""
        return self.reference.wave(self.tracked_axes[0]).largest

    def n_trials(self, config: Any) -> int:
        """Trials per run: config.simulation.<trials_key>."""
        return getattr(config.simulation, self.trials_key)

    def samples(self, sample_rate: float) -> int:
        """Samples of one trial at `sample_rate` [Hz]."""
        return trial_samples(self.period, sample_rate)

    def last_trial_window(self, config: Any) -> tuple[float, float]:
        """(start, end) [s] of the last trial, where e_RMS and e_M are taken:
        ((n − 1)·period, n·period) with n its trial count in `config`."""
        n = self.n_trials(config)
        return ((n - 1) * self.period, n * self.period)


_REGISTRY: dict[str, Experiment] = {}


def register_experiment(experiment: Experiment, *, replace: bool = False) -> Experiment:
    """Add `experiment` to the registry (after the ones there); returns it.

    An experiment of an existing trial name must have that trial's period, and one of an existing
    table that table's title. `replace` allows re-registering a name (in its old place).
    """
    if not isinstance(experiment, Experiment):
        fail("experiment", "an Experiment", experiment)
    if experiment.name in _REGISTRY and not replace:
        fail("experiment.name", "a name not registered yet (replace=True to replace it)", experiment.name)
    for other in _REGISTRY.values():
        if other.name == experiment.name:
            continue
        if other.trial == experiment.trial and other.period != experiment.period:
            fail(
                "experiment.trial",
                f"a new trial name: {other.trial!r} is {other.period:g} s long ({other.name})",
                experiment.trial,
            )
        if other.track == experiment.track and other.title != experiment.title:
            fail("experiment.title", f"{other.title!r}, the title of table {other.track!r}", experiment.title)
    _REGISTRY[experiment.name] = experiment
    return experiment


def unregister_experiment(name: str) -> None:
    """Remove experiment `name` from the registry (a test's, or one replaced by another)."""
    one_of("experiment", name, experiment_names())
    del _REGISTRY[name]


def get_experiment(name: str) -> Experiment:
    """The experiment called `name`; `ConfigError` naming the registered ones otherwise."""
    one_of("scenario", name, experiment_names())
    return _REGISTRY[name]


def experiments() -> tuple[Experiment, ...]:
    """Every registered experiment, in registration order (the publication's first)."""
    return tuple(_REGISTRY.values())


def experiment_names() -> tuple[str, ...]:
    """The registered experiments' names, in registration order (the names `--scenario` takes)."""
    return tuple(_REGISTRY)


def registry() -> MappingProxyType:
    """A read-only live view of the registry: name → `Experiment`."""
    return MappingProxyType(_REGISTRY)


def result_tables() -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """The tables of results: (key, title, experiments as columns), one per `Experiment.track`,
    in the order of their first experiments."""
    out: dict[str, tuple[str, list[str]]] = {}
    for e in _REGISTRY.values():
        out.setdefault(e.track, (e.title, []))[1].append(e.name)
    return tuple((key, title, tuple(names)) for key, (title, names) in out.items())


def step_experiments() -> tuple[str, ...]:
    """The experiments with the step disturbance (the step-rejection table's columns)."""
    return tuple(e.name for e in _REGISTRY.values() if "step" in e.disturbances)


def undisturbed_experiment(*, track: str | None = None, axis: str | None = None) -> Experiment | None:
    """The first undisturbed experiment on `track` (or of tracked `axis`), or None: the baseline
    of a disturbed one (the step table's recovery threshold), an axis's identification and
    convergence runs."""
    for e in _REGISTRY.values():
        if e.disturbances or (track is not None and e.track != track):
            continue
        if axis is not None and (e.axis != axis or e.coupled):
            continue
        return e
    return None


def window_groups(
    config: Any, names: tuple[str, ...] | None = None
) -> tuple[tuple[str, tuple[float, float]], ...]:
    """The last-trial windows of experiments `names` (default all), each with the trajectories
    that share it: (("Track1, Track2", (22.0, 24.0)), ("circle", (4.4, 4.8))) by default."""
    groups: dict[tuple[float, float], list[str]] = {}
    for e in _REGISTRY.values():
        if names is None or e.name in names:
            labels = groups.setdefault(e.last_trial_window(config), [])
            if e.label not in labels:
                labels.append(e.label)
    return tuple((", ".join(labels), window) for window, labels in groups.items())


def trial_periods() -> dict[str, float]:
    """One ILC trial (one reference period) of each trial name [s]: {"track": 2.0, "circle": 0.4}
    for the publication's experiments."""
    out: dict[str, float] = {}
    for e in _REGISTRY.values():
        out.setdefault(e.trial, e.period)
    return out


def __getattr__(name: str):
    # TRIAL_PERIODS: the registry's trial periods when read (`trial_periods`)
    if name == "TRIAL_PERIODS":
        return trial_periods()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: a harmonic is significant when its amplitude is at least this fraction of the largest
#: non-constant harmonic of the same signal (−60 dB) [-]
HARMONIC_FRACTION = 1e-3

LEARNING_BAND_HZ = 5.5
"""Upper edge of the band [0, 5.5 Hz] that holds the experiments' significant harmonics [Hz].

The repetitive signals the ILC learns are the references and the complex disturbances (the
step occurs once per run and the polyfoam's force is random: neither repeats from trial to
trial). Along the reference, one trial of each is periodic in the trial period, so its
spectrum is harmonics of 0.5 Hz (Track1/Track2) or 2.5 Hz (circle). The highest harmonic of
amplitude ≥ `HARMONIC_FRACTION` × the largest: Track1's force, 2.0 Hz; the references, 0.5 and
2.5 Hz; Track2's torque, 5.5 Hz (its e^(−10γ) and atan(20γ) terms fall off slowest; 0.11 % of
the largest harmonic there, 0.036 % at 6.5 Hz). The tracking error these cause falls off
faster still (by the loop's disturbance-to-position gain), so the force spectrum is the
conservative measure. tests/test_design_ilc_synthesis.py re-derives the value from the
simulation's disturbance expressions (`design.pd_law.significant_band_hz`).
"""


def trial_samples(period: float, sample_rate: float) -> int:
    """N = round(period · sample_rate): samples of one trial of `period` [s] at `sample_rate` [Hz]."""
    return int(round(period * sample_rate))


def trial_lengths(sample_rate: float) -> dict[str, int]:
    """N of every trial name at `sample_rate` [Hz]: {"track": 2000, "circle": 400} at 1 kHz."""
    return {name: trial_samples(period, sample_rate) for name, period in trial_periods().items()}


def _publication() -> None:
    """Register the publication's eight experiments, in its order."""
    tracks = (
        (
            "track1",
            "Track1",
            "Track1 (z)",
            "Track1 (z), tracking error",
            "z",
            Reference(TRACK_OMEGA, (Wave("z", TRACK1_AMPLITUDE, centre=TRACK1_CENTRE),)),
            ((), ("step",), ("complex",), ("polyfoam",)),
        ),
        (
            "track2",
            "Track2",
            "Track2 (γ)",
            "Track2 (γ), tracking error",
            "gamma",
            Reference(TRACK_OMEGA, (Wave("gamma", TRACK2_AMPLITUDE),)),
            ((), ("step",), ("complex",)),
        ),
    )
    for track, label, description, title, axis, ref, kinds in tracks:
        for index, kind in enumerate(kinds, start=1):
            name = f"{track}-{kind[0] if kind else 'none'}"
            register_experiment(
                Experiment(name, index, track, label, description, title, axis, ref, kind, trial="track")
            )
    circle = Reference(CIRCLE_OMEGA, (Wave("x", CIRCLE_RADIUS, "cos"), Wave("y", CIRCLE_RADIUS, "sin")))
    register_experiment(
        Experiment(
            "circle",
            0,
            "circle",
            "circle",
            "the circle",
            "Circle (x–y), contour error",
            "xy",
            circle,
            trial="circle",
            trials_key="circle_trials",
            coupled=True,
        )
    )


_publication()
