"""Tracking indices of the publication (Sect. 4): e_RMS, e_M, contour error, per-trial curves.

Errors are sampled at the controller's sample instants (uniform step h). On a window of
whole periods of a periodic signal the sample mean is the exact time average of every
harmonic below the Nyquist frequency, so e_RMS = sqrt(mean(e²)) over the window's samples
is the publication's integral sqrt(1/T ∫ e² dt).
"""

from __future__ import annotations

import numpy as np

__all__ = ["rms", "max_abs", "contour_error", "trial_rms", "window"]


def rms(error: np.ndarray) -> float:
    """sqrt(mean(error²)) [unit of error]; error (n,) samples at a uniform step."""
    error = np.asarray(error, dtype=float)
    return float(np.sqrt(np.mean(error**2)))


def max_abs(error: np.ndarray) -> float:
    """max |error| [unit of error]."""
    return float(np.max(np.abs(np.asarray(error, dtype=float))))


def contour_error(x: np.ndarray, y: np.ndarray, radius: float) -> np.ndarray:
    """Shortest distance [m] from each point (x, y) [m] to the circle of `radius` [m] about the origin."""
    return np.abs(np.hypot(np.asarray(x, dtype=float), np.asarray(y, dtype=float)) - radius)


def trial_rms(error: np.ndarray, samples_per_trial: int) -> list[float]:
    """e_RMS of every complete trial of `samples_per_trial` samples (the convergence curve)."""
    error = np.asarray(error, dtype=float)
    n = error.size // samples_per_trial
    return [rms(error[k * samples_per_trial : (k + 1) * samples_per_trial]) for k in range(n)]


def window(time: np.ndarray, start: float, end: float, sample_time: float) -> np.ndarray:
    """Boolean mask of the samples with start ≤ t < end [s] (half a sample of slack for rounding)."""
    time = np.asarray(time, dtype=float)
    return (time >= start - 0.5 * sample_time) & (time < end - 0.5 * sample_time)
