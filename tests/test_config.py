"""Configuration: defaults of BRIEF §6, TOML round trip, clear errors naming the key."""

import math
import re

import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config, load_config
from mlrt_design.errors import ConfigError


def test_defaults_are_the_brief_values():
    cfg = Config()
    assert cfg.magnets.n_segments == 56
    assert cfg.magnets.pole_pairs == 14
    assert cfg.coils.span == pytest.approx(math.radians(14))
    assert cfg.mass.mass == 2.5
    assert cfg.actuation.current_limit == 4.0
    assert cfg.actuation.sample_rate == 1000.0
    assert cfg.pid.phase_margin_deg == 68.5
    assert cfg.observer.sigma == 1000.0


def test_toml_round_trip(tmp_path):
    cfg = Config()
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert load_config(path) == cfg
    assert load_config(path).digest() == cfg.digest()


def test_partial_file_keeps_defaults(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[ilc]\nk_p = 0.1\n")
    cfg = load_config(path)
    assert cfg.ilc.k_p == 0.1
    assert cfg.ilc.k_d == Config().ilc.k_d
    assert cfg.digest() != Config().digest()


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"magnets": {"height": 0.0}}, "magnets.height"),
        ({"magnets": {"height": -1.0}}, "magnets.height"),
        ({"mass": {"mass": float("nan")}}, "mass.mass"),
        ({"coils": {"turns": 1.5}}, "coils.turns"),
        ({"coils": {"turns": "100"}}, "coils.turns"),
        ({"magnets": {"colour": 1}}, "magnets.colour"),
        ({"nonsense": {}}, "nonsense"),
        ({"pid": {"discretization": "bilinear"}}, "pid.discretization"),
        ({"magnets": {"pole_pairs": 16, "n_segments": 64}}, "magnets.pole_pairs"),
        ({"actuation": {"computation_delay_samples": -1}}, "actuation.computation_delay_samples"),
        ({"coils": {"winding_signs": [1, 2, 1]}}, "coils.winding_signs[1]"),
    ],
)
def test_bad_values_name_the_key(data, key):
    with pytest.raises(ConfigError, match=re.escape(f"`{key}`")):
        Config.from_dict(data)


def test_rank_deficient_pole_count_says_why():
    with pytest.raises(ConfigError, match="linearly dependent"):
        Config.from_dict({"magnets": {"pole_pairs": 12, "n_segments": 48}})


def test_replace_validates():
    assert Config().replace(ilc={"k_p": 1.5}).ilc.k_p == 1.5
    with pytest.raises(ConfigError, match="ilc.q_damping"):
        Config().replace(ilc={"q_damping": -1.0})


def test_cli_config_prints_toml(capsys):
    assert main(["config"]) == 0
    assert load_config  # noqa: B018  (import used)
    out = capsys.readouterr().out
    assert "[magnets]" in out and "pole_pairs = 14" in out


def test_cli_bad_config_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[mass]\nmass = -2.5\n")
    assert main(["config", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`mass.mass` must be > 0" in err[0]


def test_cli_unreadable_and_malformed_files(tmp_path, capsys):
    assert main(["config", "--config", str(tmp_path / "missing.toml")]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[mass\n")
    assert main(["config", "--config", str(bad)]) == 2
    assert "valid TOML" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("data", "key", "nyquist"),
    [
        ({"pid": {"crossover_hz": 600.0}}, "pid.crossover_hz", 500),
        ({"observer": {"velocity_filter_hz": 600.0}}, "observer.velocity_filter_hz", 500),
        ({"observer": {"lowpass_hz": 500.0}}, "observer.lowpass_hz", 500),  # at Nyquist: not below it
        ({"observer": {"lowpass_study_hz": 800.0}}, "observer.lowpass_study_hz", 500),
        ({"ilc": {"q_cutoff_hz": 501.0}}, "ilc.q_cutoff_hz", 500),
        # the limit follows the sample rate: 300 Hz is fine at 1 kHz, not at 500 Hz
        (
            {"actuation": {"sample_rate": 500.0}, "observer": {"velocity_filter_hz": 300.0}},
            "observer.velocity_filter_hz",
            250,
        ),
    ],
)
def test_frequencies_above_nyquist_name_the_key(data, key, nyquist):
    expected = f"`{key}` must be below the Nyquist frequency actuation.sample_rate/2 = {nyquist} Hz"
    with pytest.raises(ConfigError, match=re.escape(expected)):
        Config.from_dict(data)


def test_frequencies_below_nyquist_are_accepted():
    cfg = Config.from_dict(
        {"observer": {"velocity_filter_hz": 499.0, "lowpass_hz": 0.0}, "pid": {"crossover_hz": 100.0}}
    )
    assert cfg.observer.velocity_filter_hz == 499.0


def test_cli_check_exits_2_on_crossover_above_nyquist(tmp_path, capsys):
    path = tmp_path / "fast.toml"
    path.write_text("[pid]\ncrossover_hz = 600\n")
    assert main(["check", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "`pid.crossover_hz` must be below the Nyquist frequency actuation.sample_rate/2 = 500 Hz" in err[0]


def test_two_segments_per_wavelength_rejected_with_reason():
    # 28 segments, p = 14: sin(pθ_k) = sin(πk) = 0, an alternating axial ring, not a Halbach one
    with pytest.raises(
        ConfigError, match=re.escape("`magnets.n_segments` must be at least 3 segments per")
    ) as exc:
        Config.from_dict({"magnets": {"n_segments": 28}})
    assert ">= 3·magnets.pole_pairs = 42" in str(exc.value) and "sin(πk) = 0" in str(exc.value)
    assert Config.from_dict({"magnets": {"n_segments": 42}}).magnets.n_segments == 42  # 3 per wavelength


def test_angle_range_message_is_readable():
    with pytest.raises(ConfigError) as exc:
        Config.from_dict({"coils": {"span": 0.3}})
    assert str(exc.value) == "`coils.span` must be in (0, π/12 = 15°) [rad]; got 0.3 (17.19°)"


def test_trial_period_is_not_a_setting():
    """The ILC trial is the experiment's period (config.experiments), not a setting that the
    simulation would ignore; an old file that sets it gets a message saying so."""
    assert not hasattr(Config().ilc, "trial_period")
    with pytest.raises(ConfigError, match=re.escape("`ilc.trial_period` is not a setting")):
        Config.from_dict({"ilc": {"trial_period": 1.5}})


def test_dumped_toml_documents_every_key_and_loads_back(tmp_path):
    """`mlrt-design config` output: each key has its definition's docstring (with its unit)
    as a comment above it, short arrays sit on one line, and the file loads back to the same
    configuration (comments are ignored by TOML)."""
    import re

    text = Config().to_toml()
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if re.match(r"^[A-Za-z0-9_]+ = ", line)]
    assert len(keys) > 60
    undocumented = [lines[i] for i in keys if not lines[i - 1].startswith("# ")]
    assert undocumented == []
    assert "# mover mass m [kg]" in lines and "winding_signs = [1, -1, 1]" in lines
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert load_config(path) == Config()
