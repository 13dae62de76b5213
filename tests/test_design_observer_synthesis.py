"""Observer design (σ, velocity filter) and the estimate's effective bandwidth, against
independent computations: closed forms, python-control's sampling and frequency response, the
margins module's own loop analysis, and perturbations of the optimum."""

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import analyse_dob, loop_margins, loop_parts, observer_from_parameters
from mlrt_design.design.estimate_bandwidth import effective_bandwidth_hz
from mlrt_design.design.loops import loop_gain
from mlrt_design.design.observer_synthesis import (
    DESIGN_AXIS,
    _evaluator,
    _largest_sigma,
    observer_metrics,
    observer_tradeoff,
    synthesize_observer,
)
from mlrt_design.dynamics import AXES


@pytest.fixture(scope="module")
def synthesis():
    return synthesize_observer(Config())


def _two_lag_bandwidth_hz(sigma, fv_hz):
    """−3 dB point of σ/(s + σ)·ω_v/(s + ω_v) in closed form: with x = ω², (1 + x/σ²)(1 + x/ω_v²) = 2."""
    wv = 2 * np.pi * fv_hz
    a, b = 1 / (sigma**2 * wv**2), 1 / sigma**2 + 1 / wv**2
    x = (-b + np.sqrt(b * b + 4 * a)) / (2 * a)
    return np.sqrt(x) / (2 * np.pi)


def test_effective_bandwidth_continuous_closed_form():
    # the independent check quoted "about 114 Hz" for σ = 1000 rad/s with the 200 Hz filter
    cfg = Config()
    got = effective_bandwidth_hz(cfg, "z", sampled=False)
    assert got == pytest.approx(_two_lag_bandwidth_hz(1000.0, 200.0), rel=1e-9)
    assert got == pytest.approx(113.8, abs=0.05)
    assert got < cfg.observer.sigma / (2 * np.pi) - 40  # far below the 159.2 Hz of σ/2π
    # an ideal velocity (filter → ∞) leaves σ/(s + σ): σ/2π
    wide = effective_bandwidth_hz(cfg, "z", velocity_filter_hz=1e9, sampled=False)
    assert wide == pytest.approx(1000 / (2 * np.pi), rel=1e-6)


def test_effective_bandwidth_sampled_against_python_control():
    """The sampled D → D̂ built independently with ct.c2d (no median lag) has |H| = 1/√2 there."""
    cfg = Config().replace(simulation={"noise": {"median_window": 1}})
    fb = effective_bandwidth_hz(cfg, "z")
    ts, theta = cfg.actuation.sample_time, 2.5
    plant = ct.c2d(ct.ss(ct.tf([1.0], [1.0, 0.0, 0.0])), ts, "zoh")  # D (acceleration) → y
    o = observer_from_parameters(theta, 1000.0, 0.0, 200.0, ts)
    est = ct.ss(o.A, o.B[:, :1], o.C / theta, o.D[:, :1] / theta, ts)  # y → D̂ with u = 0
    h = ct.series(plant, est)
    mag = np.abs(ct.frequency_response(h, [2 * np.pi * fb]).complex).ravel()[0]
    dc = np.abs(ct.frequency_response(h, [1.0]).complex).ravel()[0]  # 1 rad/s: |H| = 1 − O(1e-6)
    assert dc == pytest.approx(1.0, rel=1e-4)  # unbiased for a constant disturbance
    assert mag == pytest.approx(1 / np.sqrt(2), rel=1e-6)
    # the exact discretisation's σ_d < σ and the hold make it lower than the continuous 113.8 Hz
    assert 100.0 < fb < effective_bandwidth_hz(cfg, "z", sampled=False)


def test_effective_bandwidth_in_the_analysis():
    dob = analyse_dob(Config(), "z")
    assert dob.effective_bandwidth_hz == pytest.approx(effective_bandwidth_hz(Config(), "z"), rel=1e-12)
    assert dob.to_dict()["effective_bandwidth_continuous_hz"] == pytest.approx(113.77, abs=0.01)
    assert dob.bandwidth_hz == pytest.approx(159.15, abs=0.01)


def test_tuned_observer_meets_its_constraints_by_independent_analysis(synthesis):
    cfg = synthesis.config
    assert synthesis.feasible
    obs = cfg.observer
    assert synthesis.after["ms_family"] <= obs.max_sensitivity + 1e-9
    assert synthesis.after["noise_gain"] <= obs.max_noise_gain_ratio + 1e-9
    # the margins module (its own frequency grid and stability test) on every family corner
    for scale in (1 - cfg.ilc.plant_range, 1.0, 1 + cfg.ilc.plant_range):
        for delay in (0, 1):
            parts = loop_parts(cfg, "z", sampled=True, observer=True, theta_scale=scale, delay_samples=delay)
            m = loop_margins(loop_gain(parts))
            assert m.stable
            # grids differ (400 points against the margins module's): 1 % on a peak this flat
            assert m.sensitivity_peak <= obs.max_sensitivity * 1.01
    # the observer analysis of the tuned config agrees with the synthesis's nominal figures
    dob = analyse_dob(cfg, "z")
    assert dob.configured.sampled_one_delay.sensitivity_peak == pytest.approx(
        synthesis.after["ms_extra_delay"], rel=0.01
    )
    assert dob.configured.rejection_ratio[1] == pytest.approx(synthesis.after["rejection_2hz"], rel=1e-6)


def test_optimum_is_on_the_boundary_and_locally_best(synthesis):
    cfg, after = Config(), synthesis.after
    ev = _evaluator(cfg, DESIGN_AXIS)
    sigma, fv = after["sigma"], after["velocity_filter_hz"]
    # 3 % more σ breaks a constraint (the bisection stops within 1 %)
    p = ev(sigma * 1.03, fv)
    assert p.ms_family > cfg.observer.max_sensitivity or p.noise_gain > cfg.observer.max_noise_gain_ratio
    # neither a 15 % slower nor a 15 % faster velocity filter admits a better rejection at 2 Hz
    for f in (fv / 1.15, fv * 1.15):
        s = _largest_sigma(ev, f)
        assert ev(s, f).rejection >= after["rejection_2hz"] * (1 - 1e-3)


def test_publication_observer_violates_the_family_bound_and_binding_is_named(synthesis):
    before = synthesis.before
    assert before["sigma"] == 1000.0 and before["velocity_filter_hz"] == 200.0
    assert before["ms_extra_delay"] > 3.0  # the check's "Ms 3.35 with one more sample"
    assert before["ms_family"] > 2.0
    # the price of the bound: less rejection at 2 Hz than σ = 1000 rad/s gives
    assert synthesis.after["rejection_2hz"] > before["rejection_2hz"]
    assert "Ms ≤ 2" in synthesis.binding and "θ×0.70, delay+1, DOB" in synthesis.binding
    assert "noise gain" in synthesis.binding


def test_every_axis_has_the_same_normalised_design(synthesis):
    ref = synthesis.axes[DESIGN_AXIS][1]
    for axis in AXES:
        got = synthesis.axes[axis][1]
        for key in ("ms", "ms_extra_delay", "ms_family", "rejection_2hz", "noise_gain"):
            assert got[key] == pytest.approx(ref[key], rel=1e-8), (axis, key)


def test_infeasible_bounds_name_the_constraint():
    cfg = Config().replace(observer={"max_sensitivity": 1.05})
    res = synthesize_observer(cfg)
    assert not res.feasible
    assert "Ms ≤ 1.05" in res.binding
    assert res.config == cfg  # nothing tuned


def test_tradeoff_curve(synthesis):
    curve = synthesis.tradeoff
    cfg = synthesis.config
    assert curve.velocity_filter_hz == cfg.observer.velocity_filter_hz
    assert np.all(curve.feasible == ((curve.ms_family <= 2.0) & (curve.noise_gain <= 2.0)))
    stable = np.isfinite(curve.ms_family)
    # more σ, more rejection at 2 Hz (smaller ratio) and more noise gain, over the stable loops
    assert np.all(np.diff(curve.rejection_2hz[stable]) < 0)
    assert np.all(np.diff(curve.noise_gain[stable][:12]) > 0)
    # the tuned σ lies at the end of the feasible run of the curve
    assert curve.sigma[curve.feasible].max() <= cfg.observer.sigma * 1.01
    again = observer_tradeoff(cfg, sigmas=[cfg.observer.sigma])
    assert again.rejection_2hz[0] == pytest.approx(synthesis.after["rejection_2hz"], rel=1e-12)
    assert synthesis.to_dict()["tradeoff"]["sigma"][0] == pytest.approx(10.0)


def test_metrics_of_the_default_are_the_publication_figures():
    m = observer_metrics(Config())
    dob = analyse_dob(Config(), "z")
    assert m["rejection_2hz"] == pytest.approx(dob.configured.rejection_ratio[1], rel=1e-9)
    assert m["ms"] == pytest.approx(dob.configured.sampled.sensitivity_peak, rel=0.01)


def _non_repetitive_rms(result, signal: str) -> float:
    """RMS of (x_K − x_{K−1})/√2 over the last two trials: the part that changes from trial to
    trial, i.e. what sensor noise drives (track1-none has no disturbance)."""
    x = np.asarray(getattr(result, signal), dtype=float)
    n = result.samples_per_trial
    k = x.size // n
    return float(np.sqrt(np.mean((x[(k - 1) * n : k * n] - x[(k - 2) * n : (k - 1) * n]) ** 2) / 2))


def test_noise_bound_holds_in_simulation_and_the_rejected_observer_breaks_it(synthesis):
    """On the family's worst member (plant θ × 0.7, one more sample of delay) in the simulated table,
    the noise-driven command with the observer over the PID alone's. The design bounds the peak of
    that ratio over frequency; with sensor noise spread over the band the RMS ratio stays below the
    peak ratio, so the tuned observer must keep it ≤ max_noise_gain_ratio, and the publication's
    σ = 1000 rad/s (noise gain 27.1 on this member, rejected by the synthesis) must exceed it
    several times."""
    from mlrt_design.sim import simulate

    bound = synthesis.config.observer.max_noise_gain_ratio
    ratios = {}
    for name, cfg in (("tuned", synthesis.config), ("publication", Config())):
        member = cfg.replace(
            simulation={"mismatch": {"mass": -0.3}}, actuation={"computation_delay_samples": 1}
        )
        pid, dob = (simulate(member, c, "track1-none", raise_on_divergence=False) for c in ("M1", "M2"))
        assert not (pid.diverged or dob.diverged)
        ratios[name] = _non_repetitive_rms(dob, "u_applied") / _non_repetitive_rms(pid, "u_applied")
    assert ratios["tuned"] <= bound
    assert ratios["publication"] > 2 * bound


def test_a_repeated_synthesis_reports_the_same_result(synthesis):
    """The evaluator is cached per configuration, so a second synthesis finds its points computed;
    what it reports (the design and the points its search visited) must not depend on that: the
    committed report's results.json is compared with a fresh one made after other syntheses."""
    _evaluator(Config(), DESIGN_AXIS)(123.0, 77.0)  # a point no search visits, now in the cache
    again = synthesize_observer(Config())
    assert again.config == synthesis.config
    assert again.evaluations == synthesis.evaluations > 0
    assert again.to_dict() == synthesis.to_dict()
