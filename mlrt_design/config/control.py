"""Controller parameters shared by M1–M4 (publication Sect. 3) and the design-check limits."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from mlrt_design import _validate as v
from mlrt_design.config.learning import ConstrainedSettings, NormOptimalSettings, law_names

Discretization = Literal["zoh", "tustin", "forward-euler", "backward-euler"]
IlcFiltering = Literal["zero-phase", "causal"]
#: a registered learning-law name (`mlrt_design.config.learning.law_names`)
IlcLaw = str


@dataclass(frozen=True)
class PidSettings:
    """PID tuning targets, identical for every axis (gains scale with the axis's θ)."""

    crossover_hz: float = 21.0
    """gain-crossover target [Hz] (publication: 21 Hz, from a 15 ms response time), from 0.1 Hz to
    below Nyquist (the slowest repeated reference runs at 0.5 Hz, which a loop crossing over below
    0.1 Hz cannot track; the design's frequency grids start at 1 mHz)"""
    phase_margin_deg: float = 68.5
    """phase-margin target [deg] (publication: 68.5°)"""
    discretization: Discretization = "tustin"
    """controller discretisation: tustin (default), zoh (the publication's wording), forward-euler,
    backward-euler.

    Why Tustin and not ZOH. The step-invariant (ZOH) transform is exact for a *plant* driven
    by a held input; applied to the controller it turns kd·s/(tf·s + 1) into
    (kd/tf)·(z − 1)/(z − e^(−T/tf)), whose low-frequency gain is kd·jω times
    T/(tf·(1 − e^(−T/tf))). With the default tf = 1/(10·ω_c) = 0.76 ms < T = 1 ms this factor
    is 1.80: the derivative action, which dominates |C| at crossover, grows 1.8-fold and the
    sampled crossover moves from 21 Hz to 37.5 Hz (PM 66.9° there, a different loop from the
    one designed). Tustin maps jω to j(2/T)·tan(ωT/2), within 1 % of jω at 21 Hz, so the
    sampled loop keeps the designed crossover; what remains is the ZOH hold's half-sample
    delay, ≈ ω_c·T/2 = 3.8° of phase (sampled PM 64.7° at 21.0 Hz). The analysis reports the
    sampled margins of every method side by side (`PidAnalysis.by_method`); set tune_for =
    "sampled" to make the sampled loop itself meet the targets."""
    tune_for: Literal["continuous", "sampled"] = "continuous"
    """which loop meets the targets exactly: the continuous one (publication) or the sampled one"""
    filter_ratio: float = 10.0
    """derivative-filter pole 1/tf over the crossover frequency [-] (tuning rule: one decade), 0.1
    to 1000 (below, the filter takes all the phase lead the tuning needs; above, 1/tf is beyond the
    Nyquist frequency of the fastest allowed sample rate and the PID's frequency response overflows)"""
    max_sensitivity: float = 1.4
    """bound on the sensitivity peak Ms under which ki is maximised [-] (MIGO, Åström–Hägglund)"""
    max_complementary_sensitivity: float = 1.4
    """bound on the complementary-sensitivity peak Mt under which ki is maximised [-]"""

    def __post_init__(self):
        v.in_range("pid.crossover_hz", self.crossover_hz, 0.1, float("inf"), closed=False, unit="Hz")
        v.in_range("pid.phase_margin_deg", self.phase_margin_deg, 0.0, 90.0, closed=False)
        v.one_of(
            "pid.discretization", self.discretization, ("zoh", "tustin", "forward-euler", "backward-euler")
        )
        v.one_of("pid.tune_for", self.tune_for, ("continuous", "sampled"))
        v.in_range("pid.filter_ratio", self.filter_ratio, 0.1, 1000.0)
        v.in_range("pid.max_sensitivity", self.max_sensitivity, 1.0, float("inf"), closed=False)
        v.in_range(
            "pid.max_complementary_sensitivity",
            self.max_complementary_sensitivity,
            1.0,
            float("inf"),
            closed=False,
        )


@dataclass(frozen=True)
class ObserverSettings:
    """Nonlinear disturbance observer, DC term (Eq. 9–16)."""

    sigma: float = 1000.0
    """observer gain σ = L [rad/s]: estimate bandwidth for a constant disturbance; at most 1e7
    (100 × the fastest allowed sample rate: the sampled observer is unstable long before)"""
    lowpass_hz: float = 0.0
    """optional first-order low-pass on the estimate D̂ [Hz]; 0 = off"""
    velocity_filter_hz: float = 200.0
    """bandwidth of the filtered-derivative velocity estimate x̂2 from the position [Hz]"""
    min_phase_margin_deg: float = 45.0
    """phase margin the sampled loop with the observer must keep; the analysis reports the
    largest σ that keeps it [deg] (45°: the usual lower limit for a well-damped loop)"""
    max_sensitivity: float = 2.0
    """sensitivity peak Ms the sampled loop with the observer must keep (2: gain margin ≥ 6 dB,
    PM ≥ 29°); the analysis reports the largest σ that keeps it [-]"""
    lowpass_study_hz: float = 100.0
    """low-pass cut-off on D̂ whose effect the analysis reports when lowpass_hz is 0 (off) [Hz]"""
    max_noise_gain_ratio: float = 2.0
    """bound `mlrt-design tune` keeps on the observer's noise gain: the peak of sensor noise →
    commanded force with the observer over the same peak with the PID alone, worst over the plant
    family [-] (2: the observer may at most double, +6 dB, the noise reaching the coils; the
    publication's σ = 1000 rad/s with the 200 Hz filter has 27.1 over the family, at its member
    θ × 0.7 with one more sample of delay, and 9.3 on the nominal loop; measured as ∞-norms,
    `design.observer_synthesis.observer_metrics`)"""

    def __post_init__(self):
        v.in_range("observer.sigma", self.sigma, 0.0, 1e7, low_open=True, unit="rad/s")
        v.in_range("observer.min_phase_margin_deg", self.min_phase_margin_deg, 0.0, 90.0, closed=False)
        v.positive("observer.lowpass_study_hz", self.lowpass_study_hz)
        v.in_range("observer.max_sensitivity", self.max_sensitivity, 1.0, float("inf"), closed=False)
        v.non_negative("observer.lowpass_hz", self.lowpass_hz)
        v.positive("observer.velocity_filter_hz", self.velocity_filter_hz)
        v.in_range(
            "observer.max_noise_gain_ratio", self.max_noise_gain_ratio, 1.0, float("inf"), closed=False
        )


@dataclass(frozen=True)
class IlcSettings:
    """Iterative learning control, ILC term (Eq. 18).

    The trial length is not a setting: the ILC stores one period of the repeated reference, 2 s
    for Track1/Track2 and 0.4 s for the circle (`mlrt_design.config.experiments.TRIAL_PERIODS`,
    shared by the simulation and the design check, which checks every one of them).
    """

    q_cutoff_hz: float = 60.0
    """cut-off of the second-order low-pass Q [Hz], from 1 mHz (where the design's frequency grids
    start) to below Nyquist"""
    q_damping: float = 0.707
    """damping ratio of Q [-], above 0, at most 10 (ζ = 10 is already two real poles 400× apart,
    a first-order Q at cut-off/(2ζ): set the cut-off instead)"""
    k_p: float = 0.05
    """proportional learning gain k_ip [-], |k_p| ≤ 1000: convergence (Theorem 1) needs
    |1 − N_r·G_ILC| < 1 where Q passes, so |k_p| < 2 where the loop tracks (N_r ≈ 1); the bound
    leaves room for any study and keeps the learning factor finite"""
    k_d: float = 0.001
    """derivative learning gain k_id [s], |k_d| ≤ 1000 s (the same reason as k_p:
    |k_d|·2π·f < 2 up to the Q cut-off f)"""
    filtering: IlcFiltering = "zero-phase"
    """how Q and G_ILC act on a stored trial: zero-phase (forward–backward) or causal"""
    plant_range: float = 0.3
    """relative ±range of θ over which convergence is checked for robustness [-]"""
    law: IlcLaw = "pd"
    """learning law M3 and M4 run and `check` gates, one of the registered laws
    (`mlrt_design.design.laws`): "pd" (Eq. 18, G_ILC·z^lead, gated by the sampled ∞-norm over the
    plant family), "norm-optimal" or "constrained" (lifted laws, gated by the lifted map's largest
    singular value over the plant family)"""
    lead: int = 0
    """samples of lead ℓ of the PD learning function L = (k_ip + k_id·δ)·z^ℓ, applied to the
    stored trial (a phase lead ωℓT that offsets the loop's lag) [samples] (0: the publication's
    Eq. 18)"""
    band_hz: float = 0.0
    """upper edge of the band [0, band_hz] in which the PD synthesis maximises the learning
    speed [Hz]; 0: the experiments' significant harmonics
    (`mlrt_design.config.experiments.LEARNING_BAND_HZ`)"""
    synthesis_margin: float = 0.1
    """margin the PD synthesis keeps below 1 for the sampled ∞-norm and the lifted largest
    singular value over the plant family [-] (0.1: every family member contracts by ≥ 10 %
    per trial at its worst frequency)"""
    noise_gain_max: float = 2.0
    """bound the PD synthesis keeps on the learning's noise gain: the ratio of the stationary
    tracking error's standard deviation with and without learning for non-repetitive
    (trial-to-trial random) error, worst frequency and family member [-]
    (`design.pd_law.noise_gain`; √2 is the least any law with λ = 0 at 0 Hz can have)"""
    converged_error_max: float = 0.01
    """bound the PD synthesis keeps on the converged error ratio |e_∞/e_0| = |1 − Q|/|1 − Q + Q·L·N_r|
    in the band, worst family member [-] (without it the learning factor is made small by a Q
    that forgets, not by learning)"""
    norm_optimal: NormOptimalSettings = field(default_factory=NormOptimalSettings)
    """weights of the norm-optimal law (law = "norm-optimal"; the constrained law's cost too)"""
    constrained: ConstrainedSettings = field(default_factory=ConstrainedSettings)
    """command bound and QP of the constrained law (law = "constrained")"""

    def __post_init__(self):
        v.in_range("ilc.q_cutoff_hz", self.q_cutoff_hz, 1e-3, float("inf"), closed=False, unit="Hz")
        v.in_range("ilc.q_damping", self.q_damping, 0.0, 10.0, low_open=True)
        v.in_range("ilc.k_p", self.k_p, -1000.0, 1000.0)
        v.in_range("ilc.k_d", self.k_d, -1000.0, 1000.0, unit="s")
        v.in_range("ilc.plant_range", self.plant_range, 0.0, 1.0, closed=False)
        v.one_of("ilc.law", self.law, law_names())
        v.positive_int("ilc.lead", self.lead, minimum=0)
        v.non_negative("ilc.band_hz", self.band_hz)
        v.in_range("ilc.synthesis_margin", self.synthesis_margin, 0.0, 1.0, closed=False)
        v.in_range("ilc.noise_gain_max", self.noise_gain_max, 1.0, float("inf"), closed=False)
        v.in_range("ilc.converged_error_max", self.converged_error_max, 0.0, 1.0, closed=False)


@dataclass(frozen=True)
class CheckLimits:
    """Limits the design checks compare against."""

    phase_margin_tolerance_deg: float = 1.0
    """allowed |phase margin − target| of the tuned (continuous or sampled) loop [deg]"""
    sampled_phase_margin_min_deg: float = 45.0
    """smallest acceptable phase margin of the sampled PID loop (configured method and delay) [deg]"""
    ilc_norm_max: float = 1.0
    """ILC convergence requires ‖Q(1 − N_r·G_ILC)‖∞ below this [-]"""
    ilc_transient_growth_max: float = 2.0
    """largest worst-case transient growth max_k ‖A_c^k‖ of the back-to-back trial map [-]: how
    much larger the feed-forward and the carried loop state may get than where they started
    before they shrink (2: at most double, +6 dB, the bound the observer's and the learning's
    noise gains are held to; a monotonically convergent map has 1, the publication's law 1.19)"""
    condition_number_max: float = 100.0
    """largest acceptable condition number of Γ over the working range [-]"""

    def __post_init__(self):
        v.positive("checks.phase_margin_tolerance_deg", self.phase_margin_tolerance_deg)
        v.in_range(
            "checks.sampled_phase_margin_min_deg", self.sampled_phase_margin_min_deg, 0.0, 90.0, closed=False
        )
        v.positive("checks.ilc_norm_max", self.ilc_norm_max)
        v.in_range(
            "checks.ilc_transient_growth_max", self.ilc_transient_growth_max, 1.0, float("inf"), closed=False
        )
        v.positive("checks.condition_number_max", self.condition_number_max)
