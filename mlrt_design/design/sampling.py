"""The plant as the sampled controller sees it: held by ZOH, delayed, and measured with a lag.

Sampled plant (input p held over each sample T by the zero-order hold):
    x[k+1] = A_d·x[k] + B_d·p[k],  A_d = e^(A·T),  B_d = ∫₀ᵀ e^(A·s) ds·B.
Measurement lag τ = n·T + f·T (0 ≤ f < 1): the controller sees y[k] = q(t_k − τ). For the held
input, q(t_k − f·T) = C·e^(−A·fT)·(x[k] − Γ(fT)·p[k−1]), Γ(h) = ∫₀ʰ e^(A·s) ds·B (exact; one extra
state p[k−1]), then n samples of shift register. The running median in front of the
controller has such a lag (`measurement_lag`), and a fifth of a sample of it moves the
observer loop's 500 Hz pole across the unit circle (design.dob), so every sampled loop of the
design includes it.
"""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.linalg

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError

__all__ = ["measurement_lag", "sampled_plant", "lagged_output", "siso_plant"]


def measurement_lag(config: Config) -> float:
    """τ, the lag of the running median in front of the controller, for a locally monotone signal.

    The median of the last W raw samples (the newest at t_k, sensors at oversampling × the
    control rate; ``config.simulation.noise``) is the middle one, taken (W − 1)/2 raw samples
    earlier: τ = (W − 1)/(2·oversampling·f_s); 0 with the filter off (W = 1). Where a window
    holds a turning point the median is not that sample (the filter is nonlinear); τ is its
    linear equivalent elsewhere.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).

    Returns
    -------
    lag : float
        τ [s] (0.2 ms at the defaults).
    """
    noise = config.simulation.noise
    return (noise.median_window - 1) / (2.0 * noise.oversampling * config.actuation.sample_rate)


def siso_plant(plant) -> ct.StateSpace:
    """`plant` as a strictly proper continuous-time SISO StateSpace; MlrtInputError otherwise."""
    if not isinstance(plant, (ct.TransferFunction, ct.StateSpace)):
        raise MlrtInputError(f"`plant` must be a python-control LTI system; got {type(plant).__name__}")
    if plant.ninputs != 1 or plant.noutputs != 1 or not plant.isctime():
        raise MlrtInputError("`plant` must be a continuous-time SISO system")
    sys = ct.ss(plant)
    if np.any(sys.D != 0):
        raise MlrtInputError("`plant` must be strictly proper")
    return sys


def lagged_output(plant, sample_time: float, lag: float) -> ct.StateSpace:
    """The continuous `plant` held by ZOH and sampled, its output taken `lag` before each sample.

    Parameters
    ----------
    plant : control.LTI
        Strictly proper continuous SISO plant.
    sample_time : float
        Sample time T [s].
    lag : float
        Measurement lag τ ≥ 0 [s] (module docstring).

    Returns
    -------
    sampled : control.StateSpace
        Discrete, dt = T; states [x, p[k−1] if τ is not a whole number of samples, the
        shift register of the whole samples].
    """
    v.positive("sample_time", sample_time)
    v.non_negative("lag", lag)
    cont = siso_plant(plant)
    base = ct.sample_system(cont, sample_time, "zoh")
    if lag == 0.0:
        return base
    ratio = lag / sample_time
    n = int(np.floor(ratio + 1e-9))
    f = ratio - n if ratio - n >= 1e-9 else 0.0
    ad, bd, cd = base.A, base.B, base.C
    nx, nu = ad.shape[0], 1
    if f > 0.0:
        m = np.zeros((nx + nu, nx + nu))
        m[:nx, :nx], m[:nx, nx:] = cont.A, cont.B
        phi = scipy.linalg.expm(m * f * sample_time)  # [[e^(A fT), Γ(fT)], [0, I]]
        back = np.linalg.inv(phi[:nx, :nx])  # e^(−A fT)
        a = np.block([[ad, np.zeros((nx, nu))], [np.zeros((nu, nx + nu))]])
        b = np.vstack([bd, np.eye(nu)])
        c = np.hstack([cd @ back, -(cd @ back @ phi[:nx, nx:])])
    else:
        a, b, c = ad, bd, cd
    if n:
        k = a.shape[0]
        a = np.block([[a, np.zeros((k, n))], [np.zeros((n, k)), np.eye(n, k=-1)]])
        a[k, :k] = c[0]
        b = np.vstack([b, np.zeros((n, nu))])
        c = np.hstack([np.zeros((1, k)), np.eye(n)[-1:]])
    return ct.ss(a, b, c, np.zeros((c.shape[0], nu)), sample_time)


def sampled_plant(plant, sample_time: float, delay_samples: int = 0, lag: float = 0.0) -> ct.StateSpace:
    """The plant held by ZOH and sampled, with input delay and measurement lag.

    Parameters
    ----------
    plant : control.LTI
        Strictly proper continuous SISO plant.
    sample_time : float
        Sample time T [s].
    delay_samples : int, optional
        Input (computation) delay [samples].
    lag : float, optional
        Measurement lag [s] (`lagged_output`).

    Returns
    -------
    sampled : control.StateSpace
        Discrete, dt = T.
    """
    v.positive("sample_time", sample_time)
    v.positive_int("delay_samples", delay_samples, minimum=0)
    pd = lagged_output(plant, sample_time, float(lag))
    if delay_samples:
        delay = ct.tf([1.0], [1.0] + [0.0] * delay_samples, sample_time)
        pd = ct.ss(ct.series(ct.ss(delay), pd))
    return pd
