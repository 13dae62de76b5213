"""Figures of merit of a PD / phase-lead learning law over the plant family (Eq. 18, Eq. 25).

The law: u_k = Q·(u_{k−1} + L·e_{k−1}), L = (k_ip + k_id·δ)·z^ℓ (δ the configured difference,
ℓ samples of lead on the stored trial; `design.ilc`). Per frequency f and loop N_r:

- learning factor λ = Q(1 − L·N_r): the per-trial contraction of the deviation from the
  converged input and error (Eq. 25);
- converged error ratio |e_∞/e_0| = |1 − Q| / |1 − Q + Q·L·N_r| (`converged_ratio`);
- noise gain √(1 + |Q·L·N_r|²/(1 − |λ|²)) (`noise_gain`): the amplification of non-repetitive
  error by the learning.

The learning band: [0, `LEARNING_BAND_HZ`] by default, the experiments' significant harmonics
(`significant_band_hz` derives it). `pd_metrics` evaluates a configuration's PD law over
`design.family.plant_family`; `design.ilc_synthesis` optimises it with the same kernel
(`family_responses`, `pd_factors`), vectorised over candidate laws.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from mlrt_design import _validate as v
from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.config.experiments import HARMONIC_FRACTION, LEARNING_BAND_HZ
from mlrt_design.design.carried import carried_loop, eq18_carried_map
from mlrt_design.design.convergence import (
    convergence_norm,  # the check's own refined ∞-norm
    lifted_norm,
)
from mlrt_design.design.family import plant_family
from mlrt_design.design.hinf import peak_gain
from mlrt_design.design.ilc import trial_lengths

__all__ = [
    "METRIC_KEYS",
    "PdMetrics",
    "pd_metrics",
    "learning_band_hz",
    "significant_band_hz",
    "noise_gain",
    "converged_ratio",
    "FamilyResponses",
    "family_responses",
    "pd_factors",
    "REFERENCE_AXIS",
    "metric_dict",
]

REFERENCE_AXIS = "z"
"""the axis whose loops are analysed: every axis's loop is the same up to θ (the PID gains scale
with θ, `design.pid.axis_pid`), so one is representative of all"""

METRIC_KEYS = (
    "learning_factor_band",
    "trials_to_10x",
    "sampled_norm_family",
    "lifted_norm_family",
    "noise_gain",
)


def learning_band_hz(config: Config, band_hz: float | None = None) -> float:
    """Upper edge of the learning band [Hz]: `band_hz`, else config.ilc.band_hz, else the
    experiments' significant harmonics (`mlrt_design.config.experiments.LEARNING_BAND_HZ`)."""
    if band_hz is None:
        band_hz = config.ilc.band_hz or LEARNING_BAND_HZ
    v.positive("band_hz", band_hz)
    nyquist = 0.5 * config.actuation.sample_rate
    if not band_hz < nyquist:
        v.fail("band_hz", f"below the Nyquist frequency {nyquist:g} Hz", band_hz)
    return float(band_hz)


def significant_band_hz(
    signals: Mapping[str, np.ndarray], periods: Mapping[str, float], fraction: float = HARMONIC_FRACTION
) -> float:
    """Highest significant harmonic [Hz] of periodic signals sampled over one period each.

    A harmonic k/period of a signal is significant when its amplitude is at least `fraction` of
    the signal's largest non-constant harmonic. Returns the largest such frequency over the
    signals (the derivation of `LEARNING_BAND_HZ`).
    """
    top = 0.0
    for name, x in signals.items():
        amp = np.abs(np.fft.rfft(np.asarray(x, dtype=float)))[1:]
        k = np.nonzero(amp >= fraction * amp.max())[0]
        top = max(top, (int(k.max()) + 1) / float(periods[name]))
    return top


@dataclass(frozen=True)
class FamilyResponses:
    """N_r of every family member on the band (first `n_band` points) and up to Nyquist."""

    names: tuple[str, ...]
    f: np.ndarray
    nr: np.ndarray  # (members, points)
    n_band: int
    sample_time: float
    damping: float
    zero_phase: bool


@functools.lru_cache(maxsize=8)
def family_responses(config: Config, band: float) -> FamilyResponses:
    fam = plant_family(config, REFERENCE_AXIS)
    nyq = 0.5 * config.actuation.sample_rate * (1 - 1e-9)
    f_band = np.linspace(0.0, band, 23)
    f = np.concatenate([f_band, np.geomspace(band, nyq, 240)[1:]])
    return FamilyResponses(
        tuple(m.name for m in fam),
        f,
        np.array([m.reference_response(REFERENCE_AXIS, f) for m in fam]),
        f_band.size,
        config.actuation.sample_time,
        config.ilc.q_damping,
        config.ilc.filtering == "zero-phase",
    )


def pd_factors(grid: FamilyResponses, x: np.ndarray, lead: int):
    """(λ, Q·L·N_r) for candidates x = (k_ip, k_id, log₁₀ f_q) of shape (3, S), on the grid:
    arrays (S, members, points). The formulas of `design.ilc` (Tustin-prewarped second-order Q,
    difference δ, lead z^ℓ), vectorised over candidates."""
    kp, kd, fq = x[0][:, None], x[1][:, None], 10.0 ** x[2][:, None]
    t = grid.sample_time
    w = 2.0 * np.pi * grid.f[None, :]
    wq = 2.0 * np.pi * fq
    k = wq / np.tan(wq * t / 2.0)  # prewarped 2/T
    zi = np.exp(-1j * w * t)
    den = wq**2 + 2.0 * grid.damping * wq * k + k**2
    den = den + 2.0 * (wq**2 - k**2) * zi + (k**2 - 2.0 * grid.damping * wq * k + wq**2) * zi**2
    q = wq**2 * (1.0 + zi) ** 2 / den
    if grid.zero_phase:
        q = np.abs(q) ** 2 + 0j
        deriv = 1j * np.sin(w * t) / t
    else:
        deriv = (1.0 - zi) / t
    qlnr = (q * (kp + kd * deriv) * np.exp(1j * w * lead * t))[:, None, :] * grid.nr[None]
    q = q[:, None, :]
    return q - qlnr, qlnr, q


def converged_ratio(q: np.ndarray, ql_nr: np.ndarray) -> np.ndarray:
    """|e_∞/e_0| = |1 − Q| / |1 − Q + Q·L·N_r| per frequency [-]: the error the converged law
    leaves of the error without learning (`convergence.ilc_error_ratio` with K → ∞)."""
    one_q = 1.0 - q
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(one_q) / np.abs(one_q + ql_nr)


def noise_gain(lam: np.ndarray, ql_nr: np.ndarray) -> np.ndarray:
    """Per-frequency noise gain of a learning law: √(1 + |Q·L·N_r|² / (1 − |λ|²)) [-].

    A non-repetitive error n_k (independent from trial to trial, in the measured error) drives
    the update u_{k+1} = λ·u_k + Q·L·n_k; in stationarity the ILC input holds |QL|²/(1 − |λ|²)
    times its variance, and the tracking error e_k = n_k − N_r·u_k (u_k independent of n_k) 1 +
    |N_r|² times that. The ratio of the error's standard deviation with learning to without it;
    1: the learning adds nothing. Infinite where |λ| ≥ 1.
    """
    m2 = np.abs(lam) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.sqrt(1.0 + np.abs(ql_nr) ** 2 / (1.0 - m2))
    return np.where(m2 < 1.0, out, np.inf)


@dataclass(frozen=True)
class PdMetrics:
    """Figures of merit of the configured PD law (the keys of `METRIC_KEYS` and more).

    The nominal loop is the family's first member; "worst" is over the members of
    `plant_family` and, for the lifted and carried figures, the trial lengths too.

    Attributes
    ----------
    band_hz : float
        Upper edge of the learning band [Hz]; the band figures are taken over [0, band_hz].
    learning_factor_band : float
        max |λ| over the band, nominal loop [-].
    learning_factor_band_family : float
        max |λ| over the band, worst family member [-].
    trials_to_10x : float
        Least K with |e_K/e_0| ≤ 0.1 over the band (Eq. 25 per frequency), nominal loop
        [trials]; inf if never.
    sampled_norm_family : float
        Sampled ∞-norm of λ, worst member [-].
    sampled_norm_member : str
        The member at which `sampled_norm_family` is attained.
    sampled_norm_peak_hz : float
        Frequency of that member's peak |λ| [Hz].
    lifted_norm_family : float
        Lifted σ̄, worst member and trial length [-]; NaN when not computed.
    lifted_norm_member : str
        Where `lifted_norm_family` is attained (member, trial, N); empty when not computed.
    noise_gain : float
        Largest `noise_gain` (ratio of the error's standard deviation with learning to
        without it), over frequency to Nyquist and the family, its peak refined
        (`hinf.peak_gain`) [-].
    noise_gain_member : str
        The member at which `noise_gain` is attained.
    noise_gain_peak_hz : float
        The frequency at which `noise_gain` is attained [Hz].
    converged_error_band : float
        |e_∞/e_0| (the converged ratio ρ∞), worst over the band and the family, its grid
        maxima refined (`hinf.peak_gain`) [-].
    members : dict[str, float]
        Sampled ∞-norm of λ of every family member, by name [-].
    carried_radius_family : float
        Spectral radius of the back-to-back trial map (the loop's state carried across the
        trial boundary, `design.carried`), worst member and trial length [-]; NaN when not
        computed.
    carried_radius_member : str
        Where `carried_radius_family` is attained (member, trial, N); empty when not computed.
    """

    band_hz: float
    learning_factor_band: float
    learning_factor_band_family: float
    trials_to_10x: float
    sampled_norm_family: float
    sampled_norm_member: str
    sampled_norm_peak_hz: float
    lifted_norm_family: float
    lifted_norm_member: str
    noise_gain: float
    noise_gain_member: str
    noise_gain_peak_hz: float
    converged_error_band: float
    members: dict[str, float] = field(default_factory=dict)
    carried_radius_family: float = math.nan
    carried_radius_member: str = ""

    def to_dict(self) -> dict:
        return json_safe(dataclasses.asdict(self))


def _trials_to(ratio: np.ndarray, lam: np.ndarray, target: float = 0.1, most: int = 10_000) -> float:
    """Least K with max |ρ∞ + λ^K (1 − ρ∞)| ≤ target (Eq. 25 per frequency), inf if none ≤ most."""
    lo = 1.0 - ratio
    for k in range(most + 1):
        if float(np.max(np.abs(ratio + lam**k * lo))) <= target:
            return float(k)
        if k > 50 and np.all(np.abs(lam) ** k < 1e-12):
            break
    return math.inf


def pd_metrics(
    config: Config, band_hz: float | None = None, *, lifted: bool = True, carried: bool = False
) -> PdMetrics:
    """Figures of merit of `config`'s PD law (k_ip, k_id, lead, Q) over the plant family.

    Parameters
    ----------
    config : Config
        The design; its [ilc] PD parameters are evaluated whatever ``ilc.law`` says.
    band_hz : float, optional
        Upper edge of the band [Hz]; default `learning_band_hz(config)`.
    lifted : bool
        Compute the lifted σ̄ of every member for every trial length (`lifted_norm`; ~3 s).
    carried : bool
        Compute the spectral radius of the back-to-back map of every member for every trial
        length (`design.carried.eq18_carried_map`; ~0.05 s each for a law that learns fast,
        ~1 s for the slow default law's clustered low-frequency eigenvalues on 2000 samples).

    Returns
    -------
    PdMetrics
        Sampled ∞-norms on 3000 log-spaced points to Nyquist, the peak refined by a bounded
        scalar search (`analysis.analyse_ilc`'s method); band figures on 111 points.
    """
    band = learning_band_hz(config, band_hz)
    ts = config.actuation.sample_time
    f_band = np.linspace(0.0, band, 111)
    f_full = np.geomspace(1e-3, 0.5 / ts * (1 - 1e-9), 3000)
    fam = plant_family(config, REFERENCE_AXIS)
    ilc = config.ilc
    x = np.array([[ilc.k_p], [ilc.k_d], [math.log10(ilc.q_cutoff_hz)]])
    norms: dict[str, tuple[float, float]] = {}
    lam_band, rho_band, noise, noise_at = [], [], 0.0, ("", math.nan)
    rho_peak = 0.0
    for m in fam:
        nm = convergence_norm(
            m.config, REFERENCE_AXIS, f_full, sampled=True, observer=m.observer, theta_scale=m.theta_scale
        )[0]
        norms[m.name] = (nm.norm, nm.peak_hz)

        def factors(f, m=m):
            g = FamilyResponses(
                (m.name,),
                f,
                m.reference_response(REFERENCE_AXIS, f)[None],
                f.size,
                ts,
                ilc.q_damping,
                ilc.filtering == "zero-phase",
            )
            return pd_factors(g, x, ilc.lead)

        lam, qlnr, q = factors(f_band)
        lam_band.append(lam[0, 0])
        rho_band.append((1.0 - q[0, 0]) / (1.0 - q[0, 0] + qlnr[0, 0]))

        # the converged error's peak over the band (f > 0; |1 − Q| = 0 at f = 0), grid maxima refined
        def rho_at(w, factors=factors):
            _, ql, qq = factors(np.atleast_1d(w) / (2.0 * np.pi))
            return converged_ratio(qq, ql)[0, 0]

        rho_peak = max(
            rho_peak,
            float(np.abs(rho_band[-1]).max()),
            peak_gain(rho_at, 2.0 * np.pi * f_band[1:], values=np.abs(rho_band[-1][1:])).value,
        )
        band_gain = noise_gain(lam, qlnr)[0, 0]
        # the noise gain's peak to Nyquist, every local maximum of the grid refined (`hinf.peak_gain`);
        # searched on the excess over 1 (≥ 0), where the rounding-level ripple of a flat 1 stays small
        lam, qlnr, _ = factors(f_full)
        excess = peak_gain(
            lambda w, factors=factors: noise_gain(*factors(np.atleast_1d(w) / (2.0 * np.pi))[:2])[0, 0] - 1.0,
            2.0 * np.pi * f_full,
            values=noise_gain(lam, qlnr)[0, 0] - 1.0,
        )
        peak = dataclasses.replace(excess, value=1.0 + excess.value)
        for value, at in (
            (peak.value, peak.hz),
            (float(band_gain.max()), float(f_band[int(np.argmax(band_gain))])),
        ):
            if value > noise:
                noise, noise_at = float(value), (m.name, at)
    worst = max(norms, key=lambda k: norms[k][0])
    lifted_worst, lifted_member = math.nan, ""
    if lifted:
        lifted_worst = -math.inf
        for m in fam:
            for trial, n in trial_lengths(config).items():
                s = lifted_norm(m.config, REFERENCE_AXIS, n, observer=m.observer, theta_scale=m.theta_scale)
                if s > lifted_worst:
                    lifted_worst, lifted_member = s, f"{m.name}, {trial} N = {n}"
    carried_worst, carried_member = math.nan, ""
    if carried:
        carried_worst = -math.inf
        with threadpool_limits(limits=1, user_api="blas"):  # many small products
            for m in fam:
                for trial, n in trial_lengths(config).items():
                    loop = carried_loop(
                        m.config, REFERENCE_AXIS, n, observer=m.observer, theta_scale=m.theta_scale
                    )
                    s = eq18_carried_map(m.config, loop).spectral_radius
                    if s > carried_worst:
                        carried_worst, carried_member = s, f"{m.name}, {trial} N = {n}"
    lam_b = np.array(lam_band)
    return PdMetrics(
        band_hz=band,
        learning_factor_band=float(np.abs(lam_b[0]).max()),
        learning_factor_band_family=float(np.abs(lam_b).max()),
        trials_to_10x=_trials_to(rho_band[0], lam_b[0]),
        sampled_norm_family=norms[worst][0],
        sampled_norm_member=worst,
        sampled_norm_peak_hz=norms[worst][1],
        lifted_norm_family=float(lifted_worst),
        lifted_norm_member=lifted_member,
        noise_gain=noise,
        noise_gain_member=noise_at[0],
        noise_gain_peak_hz=noise_at[1],
        converged_error_band=float(rho_peak),
        members={k: val[0] for k, val in norms.items()},
        carried_radius_family=float(carried_worst),
        carried_radius_member=carried_member,
    )


def metric_dict(m: PdMetrics) -> dict[str, float]:
    return {k: getattr(m, k) for k in METRIC_KEYS}
