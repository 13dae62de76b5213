"""An identification experiment on the simulated table: a periodic multisine in closed loop.

The table holds its operating point (z = 3 mm, the centre of Track1, or γ = 0) under the
configured feedback (M1: PID, or M2: PID + observer; no learning, which would cancel the
excitation) while a multisine is added to the reference (through the loop's ILC input: e =
(r + u_ILC) − y). The multisine is periodic in one ILC trial (`samples_per_trial`: 2 s, lines
every 0.5 Hz) with Schroeder phases φ_k = −π·k(k − 1)/K (low crest factor, deterministic) and
equal amplitudes on K log-spaced lines from `f_min_hz` to `f_max_hz` (`lines_per_decade`),
scaled to the RMS `amplitude`.
The run is `periods` back-to-back periods on the simulated table of `sim.plan.build_plan`
(force map, mass properties, sensor noise with its median filter, computation delay, current
limit), the first `transient_periods` discarded.

What is measured: the plant P from the applied command u_applied (the delayed, limited
controller output) to the measured position (the median filter's output), both recorded, by
the indirect method P = Y/U (`design.frf.estimate_frf`). It is the sampled plant with the
median's lag, the force map's gain error and the true mass included (`design.loops.loop_parts`'
``plant`` for the true θ); the computation delay is the controller's and is not in it.

Random elements: the sensor noise, from config.simulation.seed (its own child of the seed
sequence, so it does not change the experiments' noise).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mlrt_design._validate import in_range, one_of, positive_int
from mlrt_design.config import Config
from mlrt_design.config.experiments import get_experiment, undisturbed_experiment
from mlrt_design.design.frf import MeasuredFrf, estimate_frf
from mlrt_design.errors import SimulationDiverged
from mlrt_design.sim._kernels import NumpyCall
from mlrt_design.sim.controllers import axis_controller, get_controller
from mlrt_design.sim.loop import LoopSettings, initial_state
from mlrt_design.sim.plan import build_plan
from mlrt_design.sim.plant import sensor_noise
from mlrt_design.sim.siso import rest_input
from mlrt_design.sim.truth import SimulatedTable

__all__ = [
    "IdentificationData",
    "identification_experiment",
    "identify_frf",
    "multisine",
    "AXES",
    "CONTROLLERS",
    "DEFAULT_AMPLITUDE",
]

#: axes the experiment runs on (the publication's single-axis experiments, Sect. 4)
AXES = ("z", "gamma")
#: feedback the table holds during the experiment (no learning)
CONTROLLERS = ("M1", "M2")
#: default RMS excitation [m or rad]: 50 µm on z (10 % of Track1's 0.5 mm), 0.5 mrad on γ (0.5 % of
#: Track2's 0.1 rad); 100 times the raw sensor noise's 1σ on either (0.5 µm, 5 µrad)
DEFAULT_AMPLITUDE = {"z": 50e-6, "gamma": 0.5e-3}
#: default top of the excited band [Hz]: 10 × the PID crossover (21 Hz), past the observer loop's
#: sensitivity peak (~100–140 Hz); above it the median filter of noisy samples is no longer the
#: pure lag of the design model (`design.sampling.measurement_lag`)
F_MAX_HZ = 200.0
#: default excited lines per decade of the quasi-logarithmic multisine
LINES_PER_DECADE = 40
#: scenario whose plant, noise and controller the experiment borrows, per axis: the axis's first
#: undisturbed experiment of the registry (Track1, Track2), and the centre of its reference
_SCENARIO = {a: undisturbed_experiment(axis=a).name for a in ("z", "gamma")}
_OPERATING_POINT = {a: get_experiment(_SCENARIO[a]).reference.wave(a).centre or 0.0 for a in _SCENARIO}


def multisine(n: int, lines: np.ndarray, amplitude: float) -> np.ndarray:
    """One period (n samples) of Σ_k cos(2πkt/n + φ_k) over `lines`, Schroeder phases
    φ_k = −π·k(k − 1)/K (K = len(lines)), scaled to the RMS `amplitude`."""
    k = np.asarray(lines, dtype=int)
    spec = np.zeros(n // 2 + 1, dtype=complex)
    idx = np.arange(1, k.size + 1)
    spec[k] = np.exp(-1j * np.pi * idx * (idx - 1) / k.size)
    x = np.fft.irfft(spec, n)
    return x * (amplitude / np.sqrt(np.mean(x**2)))


@dataclass(frozen=True)
class IdentificationData:
    """The recorded experiment: u (P, N) applied command [N or N·m] and y (P, N) measured position
    [m or rad], one steady-state period per row; lines: the excited DFT lines; excitation (N,):
    one period of the reference offset [m or rad]; info: the settings."""

    axis: str
    sample_time: float
    lines: np.ndarray
    excitation: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    info: dict = field(default_factory=dict)

    def estimate(self) -> MeasuredFrf:
        """The plant's FRF with coherence and σ (`design.frf.estimate_frf`)."""
        return estimate_frf(
            self.u,
            self.y,
            self.sample_time,
            self.lines,
            axis=self.axis,
            source="mlrt-design frf: identification experiment on the simulated table",
            info=self.info,
        )


def identification_experiment(
    config: Config,
    axis: str = "z",
    *,
    amplitude: float | None = None,
    periods: int = 32,
    transient_periods: int = 2,
    f_min_hz: float | None = None,
    f_max_hz: float | None = None,
    lines_per_decade: int = LINES_PER_DECADE,
    controller: str = "M2",
    force_map: bool = True,
    table: SimulatedTable | None = None,
) -> IdentificationData:
    """Run the multisine experiment (module docstring) and record u and y.

    Parameters
    ----------
    config : Config
        The design and the simulated table (simulation.mismatch, noise, seed).
    axis : {"z", "gamma"}
        The axis excited.
    amplitude : float, optional
        RMS of the reference offset [m or rad]; default `DEFAULT_AMPLITUDE`; at most 0.5 mm or
        0.05 rad.
    periods : int, optional
        Periods run, 3 to 500 (each one ILC trial, 2 s).
    transient_periods : int, optional
        Leading periods discarded, ≥ 1 and at most periods − 2 (at least two are averaged).
    f_min_hz, f_max_hz : float, optional
        Band of the excited lines [Hz]; default the first line (0.5 Hz) to `F_MAX_HZ`.
    lines_per_decade : int, optional
        Excited lines per decade, log-spaced (a quasi-logarithmic multisine: the power goes to
        fewer lines, each with a higher signal-to-noise ratio), 1 to 1000; every line of the band
        when that is more than there are.
    controller : {"M1", "M2"}
        Feedback during the experiment.
    force_map : bool, optional
        The table's force map along the axis (True) or the design model θ·q̈ = u + f_d with the
        true θ (False).
    table : SimulatedTable, optional
        The simulated table (default `truth.default_table(config)`).

    Returns
    -------
    IdentificationData

    Raises
    ------
    MlrtInputError
        A setting outside its range (named).
    SimulationDiverged
        The loop left finite values (an unstable loop, or an excitation beyond the current limit).
    """
    one_of("axis", axis, AXES)
    one_of("controller", controller, CONTROLLERS)
    positive_int("periods", periods, minimum=3, maximum=500)
    positive_int("lines_per_decade", lines_per_decade, minimum=1, maximum=1000)
    positive_int(
        "transient_periods",
        transient_periods,
        minimum=1,
        maximum=periods - 2,
        hint="two periods are averaged at least",
    )
    amp = DEFAULT_AMPLITUDE[axis] if amplitude is None else float(amplitude)
    in_range(
        "amplitude",
        amp,
        0.0,
        5e-4 if axis == "z" else 0.05,
        low_open=True,
        unit="m" if axis == "z" else "rad",
    )
    plan = build_plan(config, controller, _SCENARIO[axis], force_map=force_map, table=table)
    n, h = plan.samples_per_trial, plan.sample_time
    df = 1.0 / (n * h)
    fs = 1.0 / h
    lo = df if f_min_hz is None else float(f_min_hz)
    hi = min(F_MAX_HZ, 0.45 * fs) if f_max_hz is None else float(f_max_hz)
    in_range("f_min_hz", lo, df, 0.5 * fs, unit="Hz", hint=f"the lines are multiples of {df:g} Hz")
    in_range("f_max_hz", hi, lo, 0.5 * fs * (1 - 1e-9), unit="Hz", hint="from f_min_hz to below Nyquist")
    k_lo, k_hi = max(int(np.ceil(lo / df - 1e-9)), 1), min(int(np.floor(hi / df + 1e-9)), n // 2 - 1)
    count = max(int(np.ceil(np.log10(max(k_hi, 1) / max(k_lo, 1)) * lines_per_decade)) + 1, 1)
    lines = np.unique(np.round(np.geomspace(k_lo, max(k_hi, k_lo), count)).astype(int))
    lines = lines[(lines >= 1) & (lines < n // 2)]
    if lines.size == 0:
        in_range("f_max_hz", hi, lo + df, 0.5 * fs, unit="Hz", hint="the band holds no line")
    ex = multisine(n, lines, amp)

    spec = get_controller(controller)
    settings = LoopSettings.from_config(config)
    r0 = _OPERATING_POINT[axis]
    x = initial_state(
        settings, (axis_controller(config, axis),), [r0], [0.0], rest_input(config, (axis,)), spec.dc
    )
    ss = np.random.SeedSequence([config.simulation.seed, 5, AXES.index(axis)])
    noise = sensor_noise(config, periods * n, np.random.default_rng(ss), (axis,)).reshape(-1, periods * n)
    template = plan.trial_signals(0, np.zeros((1, n)))
    us, ys, limited = [], [], 0
    trial = NumpyCall(plan.trial_function)
    for p in range(periods):
        sig = dict(template)
        sig.update(
            reference=np.full((1, n), r0),
            ilc=ex[None, :],
            time=(p * n + np.arange(n)) * h,
            held=np.zeros(n),
            foam_start=np.zeros(n),
            foam_end=np.zeros(n),
            noise=noise[:, p * n : (p + 1) * n],
        )
        x_end, out = trial(x, plan.step.signals.pack(sig, n))
        out = plan.step.outputs.unpack(out)
        if not (np.all(np.isfinite(out["measured"])) and np.all(np.isfinite(out["u_applied"]))):
            raise SimulationDiverged(
                f"identification on {axis}: the loop diverged in period {p + 1}", time=p * n * h
            )
        x = x_end.ravel()
        limited += int(np.sum(out["limit_factor"][0] < 1.0 - 1e-12))
        us.append(out["u_applied"][0])
        ys.append(out["measured"][0])
    keep = slice(transient_periods, periods)
    info = {
        "controller": controller,
        "amplitude_rms": amp,
        "periods": periods,
        "transient_periods": transient_periods,
        "f_min_hz": float(lines[0] * df),
        "f_max_hz": float(lines[-1] * df),
        "lines": int(lines.size),
        "excitation": "Schroeder-phase multisine on the reference, periodic in one trial",
        "plant": plan.model,
        "seed": config.simulation.seed,
        "limit_fraction": limited / (periods * n),
    }
    return IdentificationData(axis, h, lines, ex, np.array(us)[keep], np.array(ys)[keep], info)


def identify_frf(config: Config, axis: str = "z", **options) -> MeasuredFrf:
    """`identification_experiment(config, axis, **options).estimate()`: the plant's measured FRF."""
    return identification_experiment(config, axis, **options).estimate()
