"""The vibration force (`simulation.vibration`) and the sensor latency (`simulation.measurement`).

Seed streams (`plan.scenario_rngs`), the band-limited force (`scenarios.band_limited_noise`,
`vibration_force`), the latency in the raw sensor samples (`_kernels.sensor_buffer_next`,
`hermite_rate`) and their effect on whole runs and on the sensor log (`measured.log_from_result`).
"""

import math

import numpy as np
import pytest
from scipy import signal

from mlrt_design.config import Config
from mlrt_design.measured.logs import log_from_result
from mlrt_design.sim._kernels import hermite, hermite_rate, sensor_buffer_next
from mlrt_design.sim.plan import build_plan, scenario_rngs
from mlrt_design.sim.runner import run_plan
from mlrt_design.sim.scenarios import (
    SCENARIO_NAMES,
    TRACK1_AMPLITUDE,
    TRACK_OMEGA,
    band_limited_noise,
    get_scenario,
    reference_rate,
    vibration_force,
)


def run(config: Config, controller: str = "M1", scenario: str = "track1-none"):
    return run_plan(build_plan(config, controller, scenario))


def with_sim(**section) -> Config:
    return Config().replace(simulation=section)


# -- (a) seed streams --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["track1-none", "track1-polyfoam", "track2-step", "circle"])
def test_scenario_rngs_keep_the_old_noise_and_foam_streams(name):
    config = Config()
    scen = get_scenario(name)
    noise, foam, vib = scenario_rngs(config, scen)
    # the streams before the vibration was added: the first two children of the same SeedSequence
    # (plan.scenario_rngs: [seed, 2, scenario index]); SeedSequence.spawn numbers its children, so
    # spawning 3 instead of 2 leaves children 0 and 1 as they were
    ss = np.random.SeedSequence([config.simulation.seed, 2, SCENARIO_NAMES.index(name)])
    old_noise, old_foam = (np.random.default_rng(s) for s in ss.spawn(2))
    np.testing.assert_array_equal(noise.standard_normal(64), old_noise.standard_normal(64))
    np.testing.assert_array_equal(foam.standard_normal(64), old_foam.standard_normal(64))
    # the third stream is a new one, not a copy of either
    fresh = np.random.default_rng(ss.spawn(1)[0]).standard_normal(64)  # child 2 of the fresh ss
    np.testing.assert_array_equal(vib.standard_normal(64), fresh)
    again = scenario_rngs(config, scen)
    assert not np.array_equal(again[2].standard_normal(64), again[0].standard_normal(64))


# -- (b) the vibration force in runs ---------------------------------------------------------------
def test_zero_vibration_is_the_default_run_and_draws_nothing():
    default = run(Config())
    # force 0 with another bandwidth is another config, but the vibration generator is not drawn
    # from (scenarios.vibration_force) and nothing is added: bit-identical run
    zero = run(with_sim(vibration={"force": 0.0, "torque": 0.0, "bandwidth_hz": 50.0}))
    np.testing.assert_array_equal(zero.position, default.position)
    np.testing.assert_array_equal(zero.measured, default.measured)
    assert zero.e_rms == default.e_rms and zero.e_max == default.e_max


def test_vibration_force_raises_the_track1_error_and_keeps_the_noise_stream():
    config = with_sim(vibration={"force": 0.1})
    plan, plan0 = build_plan(config, "M1", "track1-none"), build_plan(Config(), "M1", "track1-none")
    # the sensor noise realisation is untouched (a stream of its own)
    np.testing.assert_array_equal(plan.noise, plan0.noise)
    # the per-sample disturbance is the vibration: RMS 0.1 N exactly (band_limited_noise scales it)
    added = plan.held - plan0.held
    assert math.sqrt(np.mean(added**2)) == pytest.approx(0.1, rel=1e-12)
    shaken, default = run_plan(plan), run(Config())
    # 0.05 N raised e_rms 0.29 -> 3.0 µm in tests/test_calibration.py's check; 0.1 N must at least
    # triple it (a factor well clear of the ~5 % seed scatter of problem.MODEL_SPREAD)
    assert shaken.e_rms > 3 * default.e_rms, (shaken.e_rms, default.e_rms)


def test_vibration_torque_does_not_touch_a_track1_run():
    default = run(Config())
    turned = run(with_sim(vibration={"torque": 0.2}))
    np.testing.assert_array_equal(turned.position, default.position)
    assert turned.e_rms == default.e_rms
    # ... while it does act on a Track2 (γ) run
    scen = get_scenario("track2-none")
    force = vibration_force(scen, 1000, with_sim(vibration={"torque": 0.2}), np.random.default_rng(1))
    assert math.sqrt(np.mean(force**2)) == pytest.approx(0.2, rel=1e-12)
    assert not vibration_force(get_scenario("circle"), 1000, with_sim(vibration={"force": 1.0}), None).any()


# -- (c) band-limited noise -----------------------------------------------------------------------
def test_band_limited_noise_rms_and_low_pass_spectrum():
    fs, bandwidth, rms = 1000.0, 20.0, 0.37
    x = band_limited_noise(200_000, rms, bandwidth, fs, np.random.default_rng(7))
    assert x.shape == (200_000,)
    # exact by construction: scaled to the RMS over the samples it returns (rounding only)
    assert math.sqrt(np.mean(x**2)) == pytest.approx(rms, rel=1e-12)
    f, psd = signal.welch(x, fs=fs, nperseg=4096)
    below = psd[(f > 0) & (f <= bandwidth)].mean()
    above = psd[f >= 5 * bandwidth].mean()
    # 2nd-order Butterworth: |H|² = 1/(1 + (f/f_c)⁴) is 1/626 at 5 f_c and falls as f⁻⁴ beyond
    # (faster still near Nyquist after the bilinear transform): the mean PSD above 5 f_c is
    # ~1e-4 of the one below f_c; 1e-2 leaves a factor ~100 for Welch's leakage and estimation
    assert above < 1e-2 * below, above / below
    # seeded: the same generator state gives the same sequence
    np.testing.assert_array_equal(
        x, band_limited_noise(200_000, rms, bandwidth, fs, np.random.default_rng(7))
    )


# -- (d) latency in the raw samples ---------------------------------------------------------------
@pytest.mark.parametrize("oversampling, window", [(10, 5), (1, 3), (4, 9)])
def test_latency_shifts_constant_velocity_samples_by_tau_v(oversampling, window):
    h, q0, v, tau = 1e-3, 3.0e-3, 1.57e-3, 0.5e-3
    q1 = q0 + v * h
    buffer = [q0 - v * h * (window - k) / oversampling for k in range(window)]
    n_new = min(window, oversampling)
    noise = [0.0] * n_new
    plain = sensor_buffer_next(buffer, q0, v, q1, v, h, oversampling, noise)
    late = sensor_buffer_next(buffer, q0, v, q1, v, h, oversampling, noise, tau)
    assert len(plain) == len(late) == window
    # the old samples are kept as they were; the new ones: Hermite is exact for a straight line,
    # so the sample at t_k + j h/m is q0 + v j h/m, with latency exactly τ·v earlier (rounding
    # of numbers ~3e-3: 1e-15 m is ~5 ulp)
    np.testing.assert_array_equal(late[: window - n_new], plain[: window - n_new])
    j = np.arange(oversampling - n_new + 1, oversampling + 1)
    np.testing.assert_allclose(plain[window - n_new :], q0 + v * j * h / oversampling, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.subtract(late, plain)[window - n_new :], -tau * v, rtol=0, atol=1e-15)


def test_hermite_is_exact_for_cubics_and_hermite_rate_is_its_derivative():
    h = 1e-3
    a, b, c, d = 2.0e3, -5.0, 1.3e-2, 3e-3  # q(t) = a t³ + b t² + c t + d

    def q(t):
        return a * t**3 + b * t**2 + c * t + d

    def qd(t):
        return 3 * a * t**2 + 2 * b * t + c

    q0, v0, q1, v1 = q(0.0), qd(0.0), q(h), qd(h)
    for tau in np.linspace(0.0, 1.0, 11):
        # cubic Hermite reproduces every polynomial of degree ≤ 3 (relative rounding ~1e-15)
        assert hermite(q0, v0, q1, v1, h, tau) == pytest.approx(q(tau * h), rel=1e-12, abs=1e-18)
        assert hermite_rate(q0, v0, q1, v1, h, tau) == pytest.approx(qd(tau * h), rel=1e-9, abs=1e-15)
    # on arbitrary end data: central difference of hermite in time (step δ = 1e-4 h). The Hermite
    # is a cubic, so the difference errs by (δ)²·q'''/6 relative ~1e-8 at most; 1e-6 is loose enough
    rng = np.random.default_rng(3)
    for _ in range(5):
        q0, v0, q1, v1 = rng.normal(size=4) * (1e-3, 1e-1, 1e-3, 1e-1)
        for tau in (0.1, 0.5, 0.9):
            dt = 1e-4
            fd = (hermite(q0, v0, q1, v1, h, tau + dt) - hermite(q0, v0, q1, v1, h, tau - dt)) / (2 * dt * h)
            assert hermite_rate(q0, v0, q1, v1, h, tau) == pytest.approx(fd, rel=1e-6, abs=1e-9)
        # and at the sample ends it returns the given velocities
        assert hermite_rate(q0, v0, q1, v1, h, 0.0) == pytest.approx(v0, rel=1e-12)
        assert hermite_rate(q0, v0, q1, v1, h, 1.0) == pytest.approx(v1, rel=1e-12)


# -- (e) latency in a run and in the sensor log ----------------------------------------------------
def test_latency_changes_the_run_and_the_sensor_log_lags_by_tau():
    tau = 0.5e-3
    default = run(Config())
    late = run(with_sim(measurement={"latency": tau}))
    assert not np.array_equal(late.position, default.position)
    assert late.e_rms != default.e_rms
    sensor, position = log_from_result(late, "sensor"), log_from_result(late, "position")
    assert not np.array_equal(sensor.position["z"], position.position["z"])
    np.testing.assert_array_equal(position.position["z"], np.ravel(late.position))
    np.testing.assert_array_equal(sensor.position["z"], np.ravel(late.measured))
    # what the sensors report is x(t - τ - median delay): regressed on the reference rate, the
    # sensor-minus-true error has slope -(delay). The median filter's 0.2 ms is common to both
    # runs; the latency adds exactly τ. Tolerance 2 % of τ: the slope's standard error from the
    # ~0.3 µm filtered noise over 23 500 samples of a 1.6 mm/s rate is ~2e-6 s (0.4 % of τ)
    scen = get_scenario("track1-none")
    slopes = []
    for r in (default, late):
        # ż_d = A ω cos(ω t) (scenarios.reference_rate), vectorised; checked against it at one time
        rate = TRACK1_AMPLITUDE * TRACK_OMEGA * np.cos(TRACK_OMEGA * r.time)
        assert rate[777] == pytest.approx(reference_rate(scen, r.time[777], Config())[2], rel=1e-12)
        gap = np.ravel(r.measured) - np.ravel(r.position)
        keep = slice(500, None)  # after the first 0.5 s
        slopes.append(np.polyfit(rate[keep], gap[keep], 1)[0])
    assert slopes[1] - slopes[0] == pytest.approx(-tau, rel=0.02), slopes
