"""Time-domain validation settings: the true plant's mismatch, noise, scenarios (publication Sect. 4).

The "true" table of a validation run differs from the design model in the ways listed
here. Every default is a physical assumption stated in its docstring, not a value tuned
to make a result come out; set a magnitude to 0 to switch that mismatch off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mlrt_design import _validate as v

#: largest simulation.n_trials: 1000 trials of 2 s, 2000 s of table time; at the default learning
#: gains the learning factor at the trial frequency is |λ| = 0.95, and 0.95^1000 ≈ 5e-23: any
#: learning study has converged long before
MAX_TRIALS = 1000
#: largest simulation.circle_trials: the same 2000 s in trials of 0.4 s
MAX_CIRCLE_TRIALS = 5000


@dataclass(frozen=True)
class SensorNoise:
    """Laser displacement sensors and the median filter in front of the controller."""

    position: float = 0.5e-6
    """white noise on every raw sample of x, y, z, 1σ [m]: a laser triangulation sensor read
    without averaging (~0.05 µm repeatability averaged, ~0.5 µm single-shot, assumed)"""
    angle: float = 5.0e-6
    """white noise on every raw sample of α, β, γ, 1σ [rad]: the noise of two sensors ~0.1 m apart
    (0.5 µm·√2 / 0.14 m ≈ 5 µrad, assumed)"""
    oversampling: int = 10
    """raw sensor samples per controller sample [-]: the sensors run at oversampling × the
    control rate (10 kHz by default; laser triangulation sensors sample at 2–50 kHz, assumed)"""
    median_window: int = 5
    """raw samples in the running median filter in front of the controller (odd; 1 = off) [-];
    5 raw samples at 10 kHz span 0.4 ms, so the filter delays a smooth signal by 0.2 ms.
    At the control rate (oversampling = 1) a 3-sample median delays it by a whole sample."""

    def __post_init__(self):
        v.non_negative("simulation.noise.position", self.position)
        v.non_negative("simulation.noise.angle", self.angle)
        v.positive_int("simulation.noise.oversampling", self.oversampling)
        if self.oversampling > 100:
            v.fail("simulation.noise.oversampling", "<= 100", self.oversampling)
        v.positive_int("simulation.noise.median_window", self.median_window)
        if self.median_window % 2 == 0 or self.median_window > 9:
            v.fail("simulation.noise.median_window", "an odd integer from 1 to 9", self.median_window)


@dataclass(frozen=True)
class PlantMismatch:
    """How the true table's force map and mass properties differ from the design model.

    The force-map errors are drawn once per configuration (one physical table, the same
    in every run) from `config.simulation.seed`; they make the realised wrench
    Γ_true(p)·I differ from the one the allocation Γ_model(p)⁺ assumes, as a
    position-dependent ripple that repeats every trial.
    """

    remanence: float = 0.01
    """per-segment relative error of the remanence B_r, 1σ [-] (sintered NdFeB magnets of
    one grade vary by about ±1–2 % in B_r, assumed)"""
    polarization_angle: float = math.radians(1.0)
    """per-segment error of the polarisation direction, 1σ [rad] (magnetisation direction
    tolerance of about ±2–3°, taken as 3σ, assumed)"""
    turns: float = 0.5
    """per-coil error of the effective number of turns, 1σ [turns] (hand- or machine-wound
    coils of 100 turns, ±1 turn, assumed)"""
    mass: float = 0.0
    """relative error of the mover mass the controller assumes [-] (the table can be weighed
    to better than 0.1 %, so 0 by default)"""
    inertia: float = 0.03
    """relative error of the three moments of inertia the controller assumes [-] (inertias
    come from a CAD estimate that misses screws, cables and glue, assumed +3 %)"""

    def __post_init__(self):
        v.in_range("simulation.mismatch.remanence", self.remanence, 0.0, 0.2)
        v.in_range("simulation.mismatch.polarization_angle", self.polarization_angle, 0.0, 0.2)
        v.in_range("simulation.mismatch.turns", self.turns, 0.0, 10.0)
        v.in_range("simulation.mismatch.mass", self.mass, -0.5, 0.5)
        v.in_range("simulation.mismatch.inertia", self.inertia, -0.5, 0.5)


@dataclass(frozen=True)
class StepDisturbance:
    """Scenario 2 (publication Sect. 4): a step force on z or torque on γ."""

    force: float = 1.5
    """step force on z in Track1 [N] (publication: 1.5 N)"""
    torque: float = 1.45
    """step torque on γ in Track2 [N·m] (publication: 1450 N·mm)"""
    start: float = 5.0
    """time the step is applied [s]"""
    end: float = 6.0
    """time the step is removed [s]"""

    def __post_init__(self):
        v.finite("simulation.step.force", self.force)
        v.finite("simulation.step.torque", self.torque)
        v.non_negative("simulation.step.start", self.start)
        if not self.end > self.start:
            v.fail("simulation.step.end", f"> simulation.step.start = {self.start}", self.end)


@dataclass(frozen=True)
class Polyfoam:
    """Scenario 4 (assumed model): a foam block fixed above the table presses on it.

    Contact force on the table, along −z, when the table's top is above the foam's
    lower face (δ = z − contact_height > 0): max(0, k·δ + c·δ̇) + f_r(t), where f_r is
    seeded Gaussian noise low-pass filtered (2nd-order Butterworth) to `random_bandwidth_hz`
    and scaled to `random_rms`; no force without contact.
    """

    contact_height: float = 2.3e-3
    """air gap z at which the table touches the foam [m]; below the Track1 stroke
    (2.5–3.5 mm) so the block is always pressed, 0.2–1.2 mm deep (assumed)"""
    stiffness: float = 2000.0
    """contact stiffness k [N/m]: soft polyurethane foam, E ≈ 50 kPa, 20 × 20 mm pad, 10 mm
    thick (k = E·A/t, assumed)"""
    damping: float = 100.0
    """contact damping c [N·s/m]: loss factor ≈ 0.15 at the 0.5 Hz stroke (c = η·k/ω, assumed)"""
    random_rms: float = 0.5
    """RMS of the random contact force f_r [N] (assumed: of the order of 1 N, peaks ≈ 1.5 N; the publication gives no figure)"""
    random_bandwidth_hz: float = 5.0
    """bandwidth of f_r [Hz] (slow creep and stick–slip of the foam, assumed)"""

    def __post_init__(self):
        v.finite("simulation.polyfoam.contact_height", self.contact_height)
        v.non_negative("simulation.polyfoam.stiffness", self.stiffness)
        v.non_negative("simulation.polyfoam.damping", self.damping)
        v.non_negative("simulation.polyfoam.random_rms", self.random_rms)
        v.in_range("simulation.polyfoam.random_bandwidth_hz", self.random_bandwidth_hz, 1e-3, 100.0)


@dataclass(frozen=True)
class Vibration:
    """A non-repetitive force on the mover that the sensors do not cause: floor vibration
    transmitted through the frame, cable drag, air currents (input side: the observer sees it).

    Seeded Gaussian noise through a 2nd-order Butterworth low-pass at `bandwidth_hz`, scaled to
    the RMS below over the run and held over each controller sample, on the tracked axis of the
    Track1 (z) and Track2 (γ) experiments. The circle's x and y get none (not modelled).
    """

    force: float = 0.0
    """RMS force on z [N], 0 to 5 N (0 by default: the design is judged on an isolated table;
    `mlrt-design calibrate` identifies it from measurements; 5 N is a third of the mover's weight,
    far beyond any vibration a levitated table survives)"""
    torque: float = 0.0
    """RMS torque on γ [N·m], 0 to 0.5 N·m (0 by default, as the force; 0.5 N·m is a third of the
    1.45 N·m step of scenario 2)"""
    bandwidth_hz: float = 20.0
    """bandwidth of the force [Hz], 0.1 to 200 Hz (floor vibration of a laboratory building has most
    of its energy between a few Hz and ~30 Hz, VC-curve practice; assumed, not fitted)"""

    def __post_init__(self):
        v.in_range("simulation.vibration.force", self.force, 0.0, 5.0, unit="N")
        v.in_range("simulation.vibration.torque", self.torque, 0.0, 0.5, unit="N·m")
        v.in_range("simulation.vibration.bandwidth_hz", self.bandwidth_hz, 0.1, 200.0, unit="Hz")


@dataclass(frozen=True)
class Periodic:
    """A trial-synchronous force on the mover: the repeatable part of the force-map error and of
    the force ripple along the repeated trajectory (input side: the observer sees it; a learning
    law can remove it, since it repeats every trial).

    A force-map error is a function of the position along the stroke, f(q), and the Track1 and
    Track2 references are q = q_c + A·sin(ωt) (Sect. 4), so along the trajectory
    f(q(t)) = Σ_k a_k·T_k(s(t)), s = (q_d − q_c)/A = sin(ωt), T_k the Chebyshev polynomials
    (T_1(s) = s, T_2(s) = 2s² − 1 = −cos 2ωt): the amplitudes of the first two harmonics of the
    trial's period with the phases of a position-dependent force, fixed by this convention (a
    velocity-dependent force, 90° from it, is not modelled). Signed [N or N·m], applied per
    sample with the step disturbance on the tracked axis of Track1 (z) and Track2 (γ); the
    circle's x and y get none (their repeatable error is `lateral`). 0 by default (the design is
    judged on the table's own force map, `simulation.mismatch`; `mlrt-design calibrate`
    identifies these from measurements).
    """

    force_1: float = 0.0
    """amplitude of T_1 on z, the part of the force error proportional to z − z_c [N], −5 to 5 N
    (5 N is a third of the mover's weight, far beyond any force-map error of a working table)"""
    force_2: float = 0.0
    """amplitude of T_2 on z, the part of the force error quadratic in z − z_c [N], −5 to 5 N"""
    torque_1: float = 0.0
    """amplitude of T_1 on γ [N·m], −0.5 to 0.5 N·m (a third of the 1.45 N·m step of scenario 2)"""
    torque_2: float = 0.0
    """amplitude of T_2 on γ [N·m], −0.5 to 0.5 N·m"""

    def __post_init__(self):
        for name in ("force_1", "force_2"):
            v.in_range(f"simulation.periodic.{name}", getattr(self, name), -5.0, 5.0, unit="N")
        for name in ("torque_1", "torque_2"):
            v.in_range(f"simulation.periodic.{name}", getattr(self, name), -0.5, 0.5, unit="N·m")

    @property
    def active(self) -> bool:
        """Any amplitude is not 0."""
        return any((self.force_1, self.force_2, self.torque_1, self.torque_2))


@dataclass(frozen=True)
class LateralForceMap:
    """The x–y part of the force-map error, to first order in the displacement from the stator's
    x–y origin (the circle's centre): f_xy = K·(x, y) (input side), with K split into its parts

        K = [[k_r + k_a, k_s − k_t],
             [k_s + k_t, k_r − k_a]]

    k_r radial (positive pushes the mover away from the centre: a magnetic negative stiffness the
    allocation's model does not have), k_a and k_s anisotropic (along x/y and along the
    diagonals), k_t rotational (a force along the circle, anticlockwise for k_t > 0). Along the
    circle of radius R the radial force is R·(k_r + k_a·cos 2θ + k_s·sin 2θ): a constant part and
    one at twice the trial frequency, repeated every trial (a learning law can remove it). The
    seeded force-map mismatch of `mismatch` barely reaches the circle (M1 circle e_RMS 9.49 µm
    with it, 9.58 µm with Γ_true = Γ_model): this is a table's own x–y error beyond it. 0 by
    default; `mlrt-design calibrate` identifies k_r and k_a from the circle's cells. Each part
    within ±5000 N/m: 3 N at the circle's 0.6 mm radius, an eighth of the mover's weight (the
    bound of the other repeatable and random forces).
    """

    radial: float = 0.0
    """k_r, the isotropic part [N/m], −5000 to 5000 (positive: away from the centre)"""
    anisotropic: float = 0.0
    """k_a, the part stiffer on x than on y [N/m], −5000 to 5000"""
    shear: float = 0.0
    """k_s, the anisotropic part along the diagonals [N/m], −5000 to 5000"""
    rotational: float = 0.0
    """k_t, the antisymmetric part: a force along the circle [N/m], −5000 to 5000"""

    def __post_init__(self):
        for name in ("radial", "anisotropic", "shear", "rotational"):
            v.in_range(f"simulation.lateral.{name}", getattr(self, name), -5000.0, 5000.0, unit="N/m")

    @property
    def matrix(self) -> tuple[float, float, float, float]:
        """(k_xx, k_xy, k_yx, k_yy) [N/m]: K row by row (class docstring)."""
        r, a, s, t = self.radial, self.anisotropic, self.shear, self.rotational
        return (r + a, s - t, s + t, r - a)


@dataclass(frozen=True)
class Measurement:
    """What the sensors report beyond their noise (measurement side: the observer does not see it)."""

    latency: float = 0.0
    """time between a position and the sensor's report of it [s], 0 to 2 ms: each raw sample reports
    x(t − τ) ≈ x(t) − τ·ẋ(t) (first order; the phase error at the 21 Hz crossover is below 0.1 %
    for τ ≤ 1 ms). 0 by default (the delay of the median filter and the computation delay are
    modelled apart); 2 ms is two control samples, beyond any digital laser sensor's output latency"""

    def __post_init__(self):
        v.in_range("simulation.measurement.latency", self.latency, 0.0, 2e-3, unit="s")


@dataclass(frozen=True)
class DivergenceBounds:
    """A run ends as diverged when a tracking error leaves these bounds (or is not finite), or when
    the current limit holds the command back on over a quarter of a `saturation_time` window."""

    translation: float = 1.0e-3
    """largest |x_d − x| on x, y, z before a run is declared diverged [m] (the working range
    is ±0.5 mm in z around the nominal 3 mm gap; 1 mm is far outside any tracking error); at most
    0.1 m, far beyond any air gap"""
    rotation: float = 0.05
    """largest |error| on α, β, γ [rad] (half the γ working range), at most π"""
    saturation_time: float = 0.25
    """window [s] in which the ±current_limit may hold the command back on at most a quarter of
    the samples: a stable loop saturates only during transients (the 1.5 N step needs no saturation
    at all); an unstable loop on the real amplifiers does not grow without bound but settles
    into a limit cycle at the current limit, which this catches (0.25 s: several periods of any
    such cycle, well under the shortest trial, 0.4 s); at most 2000 s, the longest allowed run"""

    def __post_init__(self):
        v.in_range("simulation.divergence.translation", self.translation, 0.0, 0.1, low_open=True, unit="m")
        v.in_range("simulation.divergence.rotation", self.rotation, 0.0, math.pi, low_open=True, unit="rad")
        # the window becomes a sample count (saturation_time × sample rate): 1e300 s overflowed it
        v.in_range(
            "simulation.divergence.saturation_time",
            self.saturation_time,
            0.0,
            2000.0,
            low_open=True,
            unit="s",
        )


@dataclass(frozen=True)
class SimulationSettings:
    """How the simulated ("true") table differs from the design model, and run settings."""

    seed: int = 20220611
    """seed of every random element of a run (noise, mismatch, foam force) [-]"""
    n_trials: int = 12
    """trials of the repeated Track1/Track2 trajectory per run (12 × 2 s = 24 s) [-], 1 to 1000
    (2000 s of table time; at the default learning gains the error at the trial frequency
    approaches its converged value by |λ| = 0.95 per trial, to 0.95^1000 ≈ 5e-23 after 1000)"""
    circle_trials: int = 12
    """trials of the circle per run (12 × 0.4 s = 4.8 s; indices over the last) [-], 2 to 5000
    (the same 2000 s; one 0.4 s trial ends before the 0.5 s start transient after which e_M is taken)"""
    rk4_substeps: int = 1
    """classical Runge–Kutta steps per controller sample for the true plant [-]; one step of
    1 ms already agrees with 16 to ~1e-6 of the tracking error (4th-order convergence, see
    tests/test_sim_plant.py)"""
    start_on_reference: bool = True
    """a run starts with the table on the reference, at its position and velocity at t = 0 (as
    after a smooth lead-in), the controllers at rest; false: at rest at the start position, a
    start transient that is not repeated and that the ILC then has to unlearn [-]"""
    gravity_feedforward: bool = True
    """the allocation adds the weight m·g (model mass) to the commanded F_z, so the PID's
    integrator does not hold the table [-]"""
    codegen: bool = True
    """run the per-sample loop as C compiled with the system compiler (cached on disk) when one
    is available; false: CasADi's virtual machine (same numbers, about 4× slower) [-]"""
    noise: SensorNoise = field(default_factory=SensorNoise)
    mismatch: PlantMismatch = field(default_factory=PlantMismatch)
    step: StepDisturbance = field(default_factory=StepDisturbance)
    polyfoam: Polyfoam = field(default_factory=Polyfoam)
    vibration: Vibration = field(default_factory=Vibration)
    periodic: Periodic = field(default_factory=Periodic)
    lateral: LateralForceMap = field(default_factory=LateralForceMap)
    measurement: Measurement = field(default_factory=Measurement)
    divergence: DivergenceBounds = field(default_factory=DivergenceBounds)

    def __post_init__(self):
        v.positive_int("simulation.seed", self.seed, minimum=0)
        v.positive_int(
            "simulation.n_trials", self.n_trials, maximum=MAX_TRIALS, hint="2000 s of table time at most"
        )
        v.positive_int(
            "simulation.circle_trials",
            self.circle_trials,
            minimum=2,
            maximum=MAX_CIRCLE_TRIALS,
            hint="e_M is the largest error after the 0.5 s start transient; one circle trial is 0.4 s",
        )
        v.positive_int("simulation.rk4_substeps", self.rk4_substeps)
        if self.rk4_substeps > 64:
            v.fail("simulation.rk4_substeps", "<= 64", self.rk4_substeps)
        if not isinstance(self.start_on_reference, bool):
            v.fail("simulation.start_on_reference", "true or false", self.start_on_reference)
        if not isinstance(self.codegen, bool):
            v.fail("simulation.codegen", "true or false", self.codegen)
        if not isinstance(self.gravity_feedforward, bool):
            v.fail("simulation.gravity_feedforward", "true or false", self.gravity_feedforward)
        for name, kind in (
            ("noise", SensorNoise),
            ("mismatch", PlantMismatch),
            ("step", StepDisturbance),
            ("polyfoam", Polyfoam),
            ("vibration", Vibration),
            ("periodic", Periodic),
            ("measurement", Measurement),
            ("divergence", DivergenceBounds),
        ):
            if not isinstance(getattr(self, name), kind):
                v.fail(f"simulation.{name}", f"a {kind.__name__} table", getattr(self, name))
