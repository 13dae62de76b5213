"""`mlrt-design frf` and `check --frf`: the identification experiment, the estimator and its bounds,
the checks on a measured response.

References: the design model's sampled plant for the simulated table's true θ
(`loops.loop_parts(..., theta_scale)`) where the simulated plant is that model
(``force_map=False``: θ·q̈ = u with the true θ); the same experiment without sensor noise where
the plant is the full simulated table (force map: its dynamics have no closed form here);
closed forms for the estimator on synthetic data.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.signal as ss

from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.convergence import reference_response
from mlrt_design.design.frf import MeasuredFrf, estimate_frf, read_frf
from mlrt_design.design.frf_checks import frf_checks, loop_responses
from mlrt_design.design.loops import loop_gain, loop_parts
from mlrt_design.errors import MlrtInputError
from mlrt_design.sim.identification import identify_frf, multisine


def _ratio_errors(measured: MeasuredFrf, true: np.ndarray, mask: np.ndarray):
    r = measured.response[mask] / true[mask]
    return np.max(np.abs(np.abs(r) - 1.0)), np.max(np.abs(np.degrees(np.angle(r))))


def test_multisine_excites_only_its_lines_at_the_rms():
    lines = np.array([1, 3, 7, 20, 150])
    x = multisine(2000, lines, 2e-5)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(2e-5, rel=1e-12)
    spec = np.abs(np.fft.rfft(x))
    others = np.setdiff1d(np.arange(spec.size), lines)
    assert np.max(spec[others]) < 1e-12 * np.max(spec[lines])
    assert np.ptp(spec[lines]) < 1e-9 * spec[lines].max()  # equal amplitudes


def test_estimator_is_exact_without_noise_and_its_bounds_cover_with_noise():
    """y = G·u for a known discrete G (periodic steady state): Ĝ equals G at the lines to rounding;
    with output and input noise, the 95 % disk holds G on 95 % of the (line, seed) draws
    (binomial: 2000 draws, ±2 % is ~4σ)."""
    n, periods, h = 256, 8, 1e-3
    b, a = ss.cheby1(2, 1.0, 0.2)
    lines = np.arange(1, 60, 3)
    u1 = multisine(n, lines, 1.0)
    u = np.tile(u1, periods + 4)
    y = ss.lfilter(b, a, u)
    keep = slice(4 * n, None)
    g_true = ss.freqz(b, a, worN=2 * np.pi * lines / n)[1]
    est = estimate_frf(u[keep].reshape(periods, n), y[keep].reshape(periods, n), h, lines, axis="z")
    assert np.max(np.abs(est.response / g_true - 1)) < 1e-10
    assert np.allclose(est.coherence, 1.0)
    inside = []
    for seed in range(100):
        rng = np.random.default_rng(seed)
        un = u[keep] + 0.05 * rng.standard_normal(periods * n)
        yn = y[keep] + 0.05 * rng.standard_normal(periods * n)
        e = estimate_frf(un.reshape(periods, n), yn.reshape(periods, n), h, lines, axis="z")
        inside.extend(np.abs(e.response - g_true) <= e.radius())
    assert np.mean(inside) == pytest.approx(0.95, abs=0.02)


@pytest.fixture(scope="module")
def light_table():
    """The simulated table 20 % lighter than the design's mass (θ × 0.8), as the design model."""
    cfg = Config().replace(simulation={"mismatch": {"mass": -0.2}})
    return cfg, identify_frf(cfg, "z", force_map=False)


def test_identified_plant_within_1_percent_and_1_degree_of_the_true_sampled_plant(light_table):
    """The identification's accuracy target on z: 1 % and 1° of the true sampled loop where the coherence is above
    0.9 (default experiment: 32 periods of 2 s, 50 µm RMS, 40 lines per decade, 0.5–200 Hz)."""
    cfg, frf = light_table
    true = ss_response(
        loop_parts(Config(), "z", sampled=True, theta_scale=0.8).plant, 2 * np.pi * frf.frequencies_hz
    )
    ok = frf.coherence > 0.9
    assert ok.sum() >= 60  # most of the 72 lines (the first few, below ~2.5 Hz, are buried in noise)
    mag, phase = _ratio_errors(frf, true, ok)
    assert mag < 0.01
    assert phase < 1.0


def test_mass_mismatch_recovered_within_the_stated_bounds(light_table):
    """Against the nominal model the measurement is P_nominal / 0.8: every point up to 50 Hz holds
    P_nominal/0.8 inside its 95 % disk, simultaneous over the points (Bonferroni). Above ~70 Hz the
    simulated median of noisy samples attenuates by up to 0.6 % against the model's pure lag (a
    bias, not noise: the bounds do not cover it there, and the 1 % target above does)."""
    _, frf = light_table
    f = frf.frequencies_hz
    nominal = ss_response(loop_parts(Config(), "z", sampled=True).plant, 2 * np.pi * f)
    use = (frf.coherence > 0.9) & (f <= 50.0)
    m = int(use.sum())
    radius = frf.radius(1.0 - 0.05 / m)[use]
    assert np.all(np.abs(frf.response[use] - nominal[use] / 0.8) <= radius)
    # and a 10 % error in the mass would not be inside them
    assert not np.all(np.abs(frf.response[use] - nominal[use] / 0.9) <= radius)


def test_full_simulated_table_noisy_estimate_matches_its_noise_free_response():
    """With the force map (the full simulated table) the reference is the same experiment without
    sensor noise: 1 % and 1° where the coherence is above 0.9."""
    cfg = Config()
    noisy = identify_frf(cfg, "z")
    clean = identify_frf(cfg.replace(simulation={"noise": {"position": 0.0}}), "z", periods=4)
    mag, phase = _ratio_errors(noisy, clean.response, noisy.coherence > 0.9)
    assert mag < 0.01
    assert phase < 1.0


def test_loop_responses_with_the_model_plant_equal_the_model_loops():
    """`frf_checks`' loops built from a 'measured' P that is the model's own sampled plant are the
    model's loops (`loops.loop_gain`, `convergence.reference_response`) to rounding."""
    cfg = Config()
    f = np.geomspace(1.0, 400.0, 40)
    p = ss_response(loop_parts(cfg, "z", sampled=True).plant, 2 * np.pi * f)
    r = loop_responses(cfg, MeasuredFrf("z", f, p))
    for observer, key in ((False, "L_pid"), (True, "L_dob")):
        model = ss_response(loop_gain(loop_parts(cfg, "z", sampled=True, observer=observer)), 2 * np.pi * f)
        assert np.max(np.abs(r[key] / model - 1)) < 1e-9
    for observer, key in ((False, "Nr_pid"), (True, "Nr_dob")):
        assert np.max(np.abs(r[key] / reference_response(cfg, "z", f, observer=observer) - 1)) < 1e-9


def test_check_frf_catches_a_design_that_passes_on_its_model(light_table, tmp_path, capsys):
    """A design checked over a ±10 % family passes `check`; the table 20 % lighter is outside that
    family, and `check --frf` on its measured FRF fails (exit 1) naming the coverage. The same
    design on the nominal table's FRF passes every FRF check."""
    _, frf = light_table
    toml = tmp_path / "narrow.toml"
    toml.write_text("[ilc]\nplant_range = 0.1\n")
    csv = tmp_path / "light.csv"
    frf.to_csv(csv)
    assert main(["check", "--config", str(toml)]) == 0
    capsys.readouterr()
    assert main(["check", "--config", str(toml), "--frf", str(csv)]) == 1
    err = capsys.readouterr().err
    assert "FAILED z.frf.family_covers_measurement" in err
    narrow = Config().replace(ilc={"plant_range": 0.1})
    nominal = identify_frf(Config(), "z", force_map=False)
    assert frf_checks(narrow, nominal).ok
    assert frf_checks(Config(), frf).ok  # the ±30 % family covers θ × 0.8


def test_csv_round_trip_formats_and_frd(light_table, tmp_path):
    _, frf = light_table
    path = frf.to_csv(tmp_path / "z.csv")
    back = read_frf(path)
    assert back.axis == "z" and back.sample_time == frf.sample_time
    np.testing.assert_array_equal(back.frequencies_hz, frf.frequencies_hz)
    np.testing.assert_array_equal(back.response, frf.response)
    np.testing.assert_array_equal(back.coherence, frf.coherence)
    polar = tmp_path / "polar.csv"
    rows = "\n".join(
        f"{float(f)!r},{float(abs(g))!r},{float(np.degrees(np.angle(g)))!r}"
        for f, g in zip(frf.frequencies_hz, frf.response, strict=True)
    )
    polar.write_text("frequency_hz,magnitude,phase_deg\n" + rows + "\n")
    p = read_frf(polar, axis="z")
    assert np.allclose(p.response, frf.response, rtol=1e-12)
    assert p.coherence is None
    frd = frf.to_frd()
    assert isinstance(frd, ct.FrequencyResponseData)
    np.testing.assert_allclose(frd.omega, 2 * np.pi * frf.frequencies_hz)
    np.testing.assert_allclose(frd.complex.ravel(), frf.response)
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz,gain\n1,2\n")
    with pytest.raises(MlrtInputError, match="--frf"):
        read_frf(bad)


def test_cli_frf_writes_csv_and_refuses_bad_settings(tmp_path, capsys):
    out = tmp_path / "g.csv"
    assert main(["frf", "--axis", "gamma", "--periods", "4", "--output", str(out)]) == 0
    assert "coherence ≥ 0.9" in capsys.readouterr().out
    assert read_frf(out).axis == "gamma"
    for argv, name in (
        (["frf", "--periods", "2"], "periods"),
        (["frf", "--amplitude", "1"], "amplitude"),
        (["frf", "--axis", "x"], "axis"),
        (["frf", "--controller", "M4"], "controller"),
        (["frf", "--f-max", "600"], "f_max_hz"),
        (["frf", "--output", str(tmp_path / "g.txt")], "--output"),
    ):
        assert main(argv) == 2
        assert name in capsys.readouterr().err
