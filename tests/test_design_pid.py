"""PID tuner and discretisation against independent computations (python-control, closed forms)."""

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import PidGains, axis_pid, discrete_pid, measurement_lag, sampled_plant, tune_pid
from mlrt_design.design.margins import loop_margins
from mlrt_design.dynamics import axis_plant
from mlrt_design.errors import MlrtInputError


def _dense_peaks(gains: PidGains, theta: float):
    """Ms, Mt of the continuous loop by a brute-force 200 000-point sweep (independent of the tuner's grid)."""
    w = np.geomspace(1e-2, 1e6, 200_000)
    s = 1j * w
    c = gains.kp + gains.ki / s + gains.kd * s / (gains.tf * s + 1)
    lw = c / (theta * s**2)
    return np.max(1 / np.abs(1 + lw)), np.max(np.abs(lw / (1 + lw)))


@pytest.mark.parametrize(("theta", "fc", "pm"), [(2.5, 21.0, 68.5), (0.015, 21.0, 68.5), (1.0, 8.0, 55.0)])
def test_targets_met_exactly(theta, fc, pm):
    plant = ct.tf([1.0], [theta, 0.0, 0.0])
    g = tune_pid(plant, fc, pm)
    gm, pm_ct, _, _, wc, _ = ct.stability_margins(g.transfer_function() * plant)
    # python-control's polynomial margins on the continuous loop: an independent solver;
    # the targets are met by a linear solve, so only rounding separates them
    assert pm_ct == pytest.approx(pm, abs=1e-6)
    assert wc / (2 * np.pi) == pytest.approx(fc, rel=1e-9)
    assert g.tf == pytest.approx(1 / (10 * 2 * np.pi * fc), rel=1e-12)  # rule: filter one decade above


def test_integral_gain_is_the_largest_under_the_peak_bounds():
    theta = 2.5
    plant = ct.tf([1.0], [theta, 0.0, 0.0])
    g = tune_pid(plant, 21.0, 68.5)
    ms, mt = _dense_peaks(g, theta)
    # the bound is active: the tuner's 4000-point grid and refined bisection leave < 1e-4
    assert max(ms, mt) == pytest.approx(1.4, abs=1e-4)
    assert ms <= 1.4 + 1e-4 and mt <= 1.4 + 1e-4
    # a 1 % larger ki with the same crossover/PM constraints violates the bound
    g_more = tune_pid(plant, 21.0, 68.5, max_complementary_sensitivity=1.45)
    assert g_more.ki > 1.01 * g.ki
    assert max(_dense_peaks(g_more, theta)) > 1.4


def _zoomed_peaks(gains: PidGains, theta: float):
    """Ms, Mt of the continuous loop: the 200 000-point sweep, then a 20 001-point zoom of ±2 steps
    around each maximum (spacing ~1e-7 in ln ω: its own error is below 1e-12 relative)."""

    def loop(w):
        s = 1j * w
        c = gains.kp + gains.ki / s + gains.kd * s / (gains.tf * s + 1)
        return c / (theta * s**2)

    w = np.geomspace(1e-2, 1e6, 200_000)
    out = []
    for mag in (lambda lw: 1 / np.abs(1 + lw), lambda lw: np.abs(lw / (1 + lw))):
        y = mag(loop(w))
        i = int(np.argmax(y))
        wz = np.geomspace(w[max(i - 2, 0)], w[min(i + 2, w.size - 1)], 20_001)
        out.append(float(max(y.max(), mag(loop(wz)).max())))
    return out


def test_peak_bounds_hold_to_the_refined_tolerance():
    """The tuner's Ms, Mt are refined peaks (`hinf.peak_gain`), not grid maxima: the active bound
    (Mt on this loop) holds against the independent zoomed sweep to 1e-8 (the grid maximum alone
    let the true Mt exceed 1.4 by ~1e-6) and is active to 1e-6."""
    theta = 2.5
    g = tune_pid(ct.tf([1.0], [theta, 0.0, 0.0]), 21.0, 68.5)
    ms, mt = _zoomed_peaks(g, theta)
    assert ms <= 1.4 * (1 + 1e-8) and mt <= 1.4 * (1 + 1e-8)
    assert max(ms, mt) == pytest.approx(1.4, rel=1e-6)


def test_gains_scale_with_theta(default_config):
    gz, gg = axis_pid(default_config, "z"), axis_pid(default_config, "gamma")
    k = default_config.mass.inertia_z / default_config.mass.mass
    for name in ("kp", "ki", "kd"):
        assert getattr(gg, name) == pytest.approx(getattr(gz, name) * k, rel=1e-9)
    assert gg.tf == gz.tf


@pytest.mark.parametrize(
    ("method", "delay"), [("tustin", 0), ("zoh", 1), ("forward-euler", 1), ("backward-euler", 0)]
)
def test_sampled_tuning_meets_targets_on_sampled_loop(method, delay):
    """tune_for = "sampled": the sampled loop (ZOH plant, delay, discretised PID) has 68.5° at 21 Hz."""
    cfg = Config().replace(
        pid={"tune_for": "sampled", "discretization": method}, actuation={"computation_delay_samples": delay}
    )
    g = axis_pid(cfg, "z")
    ts = cfg.actuation.sample_time
    # the loop assembled here with python-control's series, not the design's loop code
    lag = measurement_lag(cfg)  # the median filter's 0.2 ms, which the sampled tuning includes
    loop = ct.series(discrete_pid(g, ts, method), sampled_plant(axis_plant(cfg, "z"), ts, delay, lag))
    m = loop_margins(loop)
    assert m.phase_margin_deg == pytest.approx(68.5, abs=1e-4)  # FRD interpolation ~1e-6 relative
    assert m.crossover_hz == pytest.approx(21.0, rel=1e-5)
    assert len(m.crossovers_hz) == 1 and m.stable
    # brute force: |L| = 1 at 21 Hz and the phase there is PM − 180°
    z = np.exp(1j * 2 * np.pi * 21.0 * ts)
    lz = complex(loop(z))
    assert abs(lz) == pytest.approx(1.0, rel=1e-9)
    assert np.degrees(np.angle(lz)) == pytest.approx(68.5 - 180.0, abs=1e-6)
    # and it is not the continuous design: that one misses the targets when sampled
    g_c = axis_pid(cfg.replace(pid={"tune_for": "continuous"}), "z")
    m_c = loop_margins(
        ct.series(discrete_pid(g_c, ts, method), sampled_plant(axis_plant(cfg, "z"), ts, delay, lag))
    )
    # (forward Euler comes closest: its half-sample lead cancels the hold's lag, PM 68.497° at 20.69 Hz)
    assert abs(m_c.phase_margin_deg - 68.5) > 0.5 or abs(m_c.crossover_hz / 21.0 - 1) > 0.01


def test_zoh_controller_inflates_derivative_gain():
    """The finding behind the Tustin default: ZOH of kd·s/(tf·s + 1) has low-frequency gain
    kd·jω·T/(tf(1 − e^(−T/tf))), 1.80× for tf = 0.76 ms, T = 1 ms (closed form of the step-invariant
    transform); Tustin keeps kd·jω. The sampled crossover moves from 21 Hz to ≈ 37.5 Hz."""
    cfg = Config()
    g = axis_pid(cfg, "z")
    ts = cfg.actuation.sample_time
    d_only = PidGains(0.0, 0.0, g.kd, g.tf)
    w = 2 * np.pi * 0.5  # low frequency: the filter's own lag is negligible
    z = np.exp(1j * w * ts)
    ratio = ts / (g.tf * (1 - np.exp(-ts / g.tf)))
    assert ratio == pytest.approx(1.80, abs=0.005)
    assert abs(complex(discrete_pid(d_only, ts, "zoh")(z))) / (g.kd * w) == pytest.approx(ratio, rel=1e-3)
    assert abs(complex(discrete_pid(d_only, ts, "tustin")(z))) / (g.kd * w) == pytest.approx(1.0, rel=1e-3)
    plant_d = sampled_plant(axis_plant(cfg, "z"), ts, 0)
    fc = {m: loop_margins(ct.series(discrete_pid(g, ts, m), plant_d)).crossover_hz for m in ("zoh", "tustin")}
    assert fc["zoh"] == pytest.approx(37.5, abs=0.1)
    assert fc["tustin"] == pytest.approx(21.0, abs=0.05)


def _basis(g: PidGains, z: complex, ts: float, method: str) -> complex:
    """C(z) from the closed-form discretisation of each term (independent of scipy's cont2discrete)."""
    a = np.exp(-ts / g.tf)
    if method == "zoh":  # step-invariant transform of ki/s and kd s/(tf s + 1)
        return g.kp + g.ki * ts / (z - 1) + g.kd / g.tf * (z - 1) / (z - a)
    s = {
        "tustin": 2 / ts * (z - 1) / (z + 1),
        "forward-euler": (z - 1) / ts,
        "backward-euler": (z - 1) / (z * ts),
    }[method]
    return g.kp + g.ki / s + g.kd * s / (g.tf * s + 1)


@pytest.mark.parametrize("method", ["zoh", "tustin", "forward-euler", "backward-euler"])
def test_discretisation_closed_forms(method):
    g = PidGains(kp=1.2e4, ki=3.4e5, kd=330.0, tf=7.6e-4)
    ts = 1e-3
    cd = discrete_pid(g, ts, method)
    assert cd.dt == ts and cd.ninputs == 1 and cd.noutputs == 1
    for f in (0.5, 21.0, 150.0, 480.0):
        z = np.exp(1j * 2 * np.pi * f * ts)
        assert complex(cd(z)) == pytest.approx(_basis(g, z, ts, method), rel=1e-9)
    if method == "zoh":  # and it is python-control's ZOH of the transfer function
        ref = ct.sample_system(g.transfer_function(), ts, "zoh")
        z = np.exp(1j * 2 * np.pi * 40.0 * ts)
        assert complex(cd(z)) == pytest.approx(complex(ref(z)), rel=1e-8)


def test_bad_input():
    plant = ct.tf([1.0], [2.5, 0.0, 0.0])
    with pytest.raises(MlrtInputError, match="pid.discretization"):
        discrete_pid(PidGains(1.0, 1.0, 1.0, 1e-3), 1e-3, "magic")
    with pytest.raises(MlrtInputError, match="phase_margin_deg"):
        tune_pid(plant, 21.0, 95.0)
    with pytest.raises(MlrtInputError, match="plant"):
        tune_pid(ct.tf([1.0], [1.0, 0.0]) * np.ones((2, 2)), 21.0, 60.0)
    with pytest.raises(MlrtInputError, match="Nyquist"):
        tune_pid(plant, 600.0, 60.0, sample_time=1e-3)
    # 85° of lead on a double integrator with a filtered PID is not possible within Mt ≤ 1.4
    with pytest.raises(MlrtInputError, match="cannot be met"):
        tune_pid(plant, 21.0, 85.0)
    with pytest.raises(MlrtInputError, match="gains.tf"):
        PidGains(1.0, 1.0, 1.0, 0.0)


@pytest.mark.parametrize("tune_for", ["continuous", "sampled"])
def test_axis_gains_equal_direct_tuning(tune_for):
    """axis_pid scales the unit-plant design by θ: the same as tuning each axis's own plant."""
    cfg = Config().replace(pid={"tune_for": tune_for})
    sampled = tune_for == "sampled"
    for axis in ("z", "gamma"):
        direct = tune_pid(
            axis_plant(cfg, axis),
            21.0,
            68.5,
            sample_time=cfg.actuation.sample_time if sampled else None,
            discretization=cfg.pid.discretization,
            lag=measurement_lag(cfg) if sampled else 0.0,
        )
        g = axis_pid(cfg, axis)
        # the bisection on ki runs the same relative steps (its bracket scales with θ): 1e-9
        for name in ("kp", "ki", "kd", "tf"):
            assert getattr(g, name) == pytest.approx(getattr(direct, name), rel=1e-9), name


def test_sampled_tuning_refuses_targets_beyond_the_phase_a_filtered_pid_can_add():
    """Backward Euler (its derivative lags half a sample), one sample of delay and the median's
    0.2 ms: the sampled loop needs more lead at 21 Hz than kd·s/(tf·s + 1) with tf = 1/(10·ω_c)
    gives with kp > 0 — an error naming the targets, not gains with a negative kp."""
    cfg = Config().replace(
        pid={"tune_for": "sampled", "discretization": "backward-euler"},
        actuation={"computation_delay_samples": 1},
    )
    with pytest.raises(MlrtInputError, match=r"`pid` targets \(21.0 Hz, 68.5°\) cannot be met"):
        axis_pid(cfg, "z")


@pytest.mark.parametrize("lag_samples", [0.0, 0.2, 1.0, 1.7])
def test_lagged_sampled_plant_matches_a_simulation_of_the_held_input(lag_samples):
    """sampled_plant(..., lag): y[k] = q(t_k − τ) for a held input, checked against scipy's exact
    simulation of the continuous plant (lsim with the ZOH input) read at t_k − τ. A plant with
    two real poles and a zero, so neither a double integrator nor a symmetric case; tolerance
    1e-9 of the output's peak: both are exact (matrix exponentials), only rounding differs."""
    import scipy.signal

    ts = 1e-3
    plant = ct.tf([30.0, 900.0], [1.0, 80.0, 1500.0])
    lag = lag_samples * ts
    pd = sampled_plant(plant, ts, 0, lag)
    rng = np.random.default_rng(3)
    u = rng.standard_normal(40)
    _, y_d = ct.forced_response(pd, T=np.arange(40) * ts, U=u)
    fine = 200  # points per sample: lsim's ZOH ('zoh' interp) is exact at each point
    t = np.arange(40 * fine) * (ts / fine)
    u_held = np.repeat(u, fine)
    num, den = plant.num[0][0], plant.den[0][0]
    _, y_c, _ = scipy.signal.lsim((num, den), u_held, t, interp=False)
    shift = int(round(lag_samples * fine))
    k = np.arange(40)
    idx = k * fine - shift
    ok = idx >= 0
    ref = y_c[idx[ok]]
    assert np.max(np.abs(y_d[ok] - ref)) <= 1e-9 * np.max(np.abs(ref))
