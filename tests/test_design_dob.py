"""Disturbance-observer analysis against independent computations (python-control, time response)."""

import dataclasses

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import (
    analyse_dob,
    closed_loop,
    estimate_bandwidth_hz,
    loop_gain,
    loop_margins,
    loop_parts,
    max_sigma,
    observer_from_parameters,
)
from mlrt_design.design.loops import measurement_lag


@pytest.fixture(scope="module")
def dob_z():
    return analyse_dob(Config(), "z")


def _loop_with_sigma(cfg, sigma, delay, lowpass_hz=0.0, lag=None):
    lag = measurement_lag(cfg) if lag is None else lag  # the loop max_sigma analyses
    base = loop_parts(cfg, "z", sampled=True, observer=True, delay_samples=delay, lag=lag)
    o = observer_from_parameters(2.5, sigma, lowpass_hz, cfg.observer.velocity_filter_hz, base.dt)
    return loop_gain(dataclasses.replace(base, observer=o))


def _ms_dense(loop):
    """Ms by a 100 000-point sweep of the polynomial form (independent of the state-space code)."""
    w = np.geomspace(2 * np.pi * 1e-2, np.pi / loop.dt * (1 - 1e-9), 100_000)
    tf = ct.tf(loop)
    z = np.exp(1j * w * loop.dt)
    resp = np.polyval(tf.num[0][0], z) / np.polyval(tf.den[0][0], z)
    return np.max(1 / np.abs(1 + resp))


@pytest.mark.parametrize("delay", [0, 1])
def test_largest_sigma_for_the_sensitivity_bound(delay):
    """At the reported σ* the sampled loop keeps Ms ≤ 2; 3 % above it, it does not (dense sweep)."""
    cfg = Config()
    s_max = max_sigma(cfg, "z", delay_samples=delay, max_sensitivity=2.0)
    assert 10 < s_max < 1e4
    # bisection to 0.5 % in log σ on a 600-point grid: Ms at σ* within 1 % of the bound
    assert _ms_dense(_loop_with_sigma(cfg, s_max, delay)) <= 2.0 * 1.01
    assert _ms_dense(_loop_with_sigma(cfg, 1.03 * s_max, delay)) > 2.0
    assert loop_margins(_loop_with_sigma(cfg, s_max, delay)).stable


def test_phase_margin_criterion_without_lag_never_binds():
    """Without the median's lag the sampled loop's PM stays above 45° for every σ up to the deadbeat
    limit (σ_d → 1/T), so that PM-based limit is unbounded — the gain margin (Ms) is what σ trades."""
    cfg = Config()
    assert max_sigma(cfg, "z", delay_samples=0, min_phase_margin_deg=45.0, lag=0.0) == np.inf
    pms = [loop_margins(_loop_with_sigma(cfg, s, 0, lag=0.0)).phase_margin_deg for s in (1e2, 1e3, 1e5)]
    assert min(pms) > 45.0
    ms = [loop_margins(_loop_with_sigma(cfg, s, 0, lag=0.0)).sensitivity_peak for s in (1e2, 1e3, 1e5)]
    assert ms[0] < ms[1] < ms[2]


def test_phase_margin_limit_with_the_median_lag():
    """With the median's 0.2 ms lag and no computation delay, the loop stays stable for every σ
    (PM ≥ 0 never binds) but a crossover near the Nyquist frequency appears whose margin drops
    below 45°: at the reported σ* the PM is ≥ 45° (to the 0.5 % bisection), 3 % above it not."""
    cfg = Config()
    assert max_sigma(cfg, "z", delay_samples=0, min_phase_margin_deg=0.0) == np.inf
    s45 = max_sigma(cfg, "z", delay_samples=0, min_phase_margin_deg=45.0)
    assert 1e3 < s45 < 1e4
    assert loop_margins(_loop_with_sigma(cfg, s45, 0)).phase_margin_deg >= 45.0 - 0.5
    above = loop_margins(_loop_with_sigma(cfg, 1.03 * s45, 0))
    assert above.stable and above.phase_margin_deg < 45.0


def test_observer_step_rejection_matches_bandwidth(dob_z):
    """Time domain: a constant disturbance force on the plant is estimated, u_d → d (no bias), and
    the residual position error decays; the frequency-domain rejection ratio at 0.5 Hz predicts it."""
    cfg = Config()
    parts = loop_parts(cfg, "z", sampled=True, observer=True, lag=measurement_lag(cfg))
    cl = closed_loop(parts)
    t = np.arange(0, 0.2, parts.dt)
    d = np.ones_like(t)  # 1 N step at t = 0
    res = ct.forced_response(cl, T=t, U=np.vstack([0 * t, d, 0 * t]))
    ud = res.outputs[2]
    assert ud[-1] == pytest.approx(1.0, rel=1e-3)
    # σ = 1000 rad/s: the estimate settles within a few observer time constants (+ the PID's)
    assert abs(ud[int(0.01 / parts.dt)] - 1.0) < 0.2
    assert estimate_bandwidth_hz(1000.0, 0.0) == pytest.approx(1000 / (2 * np.pi))
    # the DOB improves low-frequency rejection by the ratio reported (frequency response check)
    w = 2 * np.pi * 0.5
    z = np.exp(1j * w * parts.dt)
    ratio = abs(complex(cl[0, 1](z))) / abs(
        complex(closed_loop(dataclasses.replace(parts, observer=None))[0, 1](z))
    )
    assert dob_z.configured.rejection_ratio[0] == pytest.approx(ratio, rel=1e-9)
    assert ratio < 0.05


def test_lowpass_bandwidth_and_effect(dob_z):
    """The low-pass on D̂ lowers the −3 dB bandwidth (closed form) and the noise-to-input peak."""
    study = dob_z.lowpass_study
    assert study.lowpass_hz == 100.0
    # −3 dB of σ/(s+σ)·ω_l/(s+ω_l): solve |.|² = 1/2 in ω² (a quadratic)
    s, wl = 1000.0, 2 * np.pi * 100.0
    a, b, c = 1.0, s**2 + wl**2, -(s**2) * wl**2
    w3 = np.sqrt((-b + np.sqrt(b**2 - 4 * a * c)) / 2)
    assert study.bandwidth_hz == pytest.approx(w3 / (2 * np.pi), rel=1e-9)
    assert study.noise_to_input_peak < dob_z.configured.noise_to_input_peak
    assert study.sampled.stable and dob_z.configured.sampled.stable


def test_sampled_stability_with_and_without_delay(dob_z):
    """Stability flags agree with the closed-loop eigenvalues of the python-control feedback."""
    cfg = Config()
    for delay, m in ((0, dob_z.configured.sampled), (1, dob_z.configured.sampled_one_delay)):
        loop = _loop_with_sigma(cfg, cfg.observer.sigma, delay)
        poles = ct.feedback(loop, 1).poles()
        assert m.stable == bool(np.all(np.abs(poles) < 1))
        assert m.pole_bound == pytest.approx(np.max(np.abs(poles)), rel=1e-9)
