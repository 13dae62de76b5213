"""The publication's repeated trajectories (Sect. 4): their frequencies and trial periods.

One source of truth for the length of an ILC trial. The simulation's scenarios
(`mlrt_design.sim.scenarios`) build their references and periods from these constants, and the
design check (`mlrt_design.design.ilc.trial_lengths`) analyses the lifted ILC map for every
trial length listed here, so the trials that are simulated are the trials that are checked.
They are not configuration settings: the experiments are the publication's, and the ILC
stores exactly one period of the repeated reference.

- Track1 / Track2: z_d = 3 + 0.5·sin(πt) mm, γ_d = 0.1·sin(πt) rad: ω = π rad/s, period 2 s.
- Circle: x_d = 0.6·cos(5πt) mm, y_d = 0.6·sin(5πt) mm: ω = 5π rad/s, period 0.4 s.
"""

from __future__ import annotations

import math

__all__ = [
    "TRACK_OMEGA",
    "CIRCLE_OMEGA",
    "TRIAL_PERIODS",
    "HARMONIC_FRACTION",
    "LEARNING_BAND_HZ",
    "trial_samples",
    "trial_lengths",
]

TRACK_OMEGA = math.pi
"""angular frequency of the Track1 and Track2 references [rad/s] (period 2 s)"""
CIRCLE_OMEGA = 5.0 * math.pi
"""angular frequency of the circle reference [rad/s] (period 0.4 s)"""

#: one ILC trial (one reference period) of each repeated trajectory [s]: "track" (Track1 and
#: Track2, 2 s) and "circle" (0.4 s)
TRIAL_PERIODS: dict[str, float] = {
    "track": 2.0 * math.pi / TRACK_OMEGA,
    "circle": 2.0 * math.pi / CIRCLE_OMEGA,
}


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
    """N of every repeated trajectory at `sample_rate` [Hz]: {"track": 2000, "circle": 400} at 1 kHz."""
    return {name: trial_samples(period, sample_rate) for name, period in TRIAL_PERIODS.items()}
