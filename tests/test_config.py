"""Configuration: the assumed defaults (docs/assumptions.rst), TOML round trip, clear errors naming the key."""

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
    # the mass's comment: its unit, then its allowed range and why
    mass_doc = (
        "# mover mass m [kg], 1 g to 10 t (a lighter mover cannot carry a magnet ring, no levitated table"
    )
    assert mass_doc in lines and "winding_signs = [1, -1, 1]" in lines
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert load_config(path) == Config()


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"\xff\xfe[mass]\n", "must be a UTF-8 text file"),  # a UTF-16 byte-order mark
        ("[mass]\nmass = 2,5\n".encode("latin-1") + b"\xe9\n", "must be a UTF-8 text file"),
        (b"x = " + b"[" * 5000 + b"]" * 5000, "nested too deeply"),  # tomllib recurses per level
        (b"[mass]\nmass = 1" + b"0" * 5000 + b"\n", "must be valid TOML"),  # > 4300 digits
    ],
)
def test_cli_unreadable_bytes_exit_2_naming_the_file(tmp_path, capsys, content, expected):
    path = tmp_path / "odd.toml"
    path.write_bytes(content)
    assert main(["config", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0] and str(path) in err[0]


def test_cli_directory_as_config_exits_2(tmp_path, capsys):
    assert main(["config", "--config", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must be a readable TOML file" in err[0] and str(tmp_path) in err[0]


@pytest.mark.parametrize(
    ("data", "key"),
    [
        # the key the user wrote, not a derived quantity (kp = m·ω_c²/…, once named `gains.kp`)
        ({"mass": {"mass": 1e308}}, "mass.mass"),
        ({"mass": {"mass": 1e-300}}, "mass.mass"),
        ({"mass": {"inertia_z": 1e308}}, "mass.inertia_z"),
        ({"simulation": {"n_trials": 100_000_000}}, "simulation.n_trials"),
        ({"simulation": {"circle_trials": 1}}, "simulation.circle_trials"),
        ({"actuation": {"computation_delay_samples": 200}}, "actuation.computation_delay_samples"),
        ({"actuation": {"sample_rate": 1e9}}, "actuation.sample_rate"),
        ({"pid": {"filter_ratio": 1e308}}, "pid.filter_ratio"),
        ({"observer": {"sigma": 1e308}}, "observer.sigma"),
        ({"ilc": {"k_p": 1e308}}, "ilc.k_p"),
        ({"ilc": {"q_cutoff_hz": 1e-300}}, "ilc.q_cutoff_hz"),
        ({"working_range": {"grid_points": 1000}}, "working_range.grid_points"),
        ({"mass": {"mass": 10**400}}, "mass.mass"),  # an integer beyond float range
        # a window of 1e300 s overflowed its sample count in the run (OverflowError)
        ({"simulation": {"divergence": {"saturation_time": 1e300}}}, "simulation.divergence.saturation_time"),
    ],
)
def test_implausible_magnitudes_name_the_key(data, key):
    with pytest.raises(ConfigError, match=re.escape(f"`{key}` must be")):
        Config.from_dict(data)


def test_bounds_admit_wide_design_studies():
    """The bounds refuse only mistakes: a 10 g or a 1 t mover, a 20 kHz loop with 3 samples of
    delay, 100 trials, a stiff learning gain all load."""
    for data in (
        {"mass": {"mass": 0.01}},
        {"mass": {"mass": 1000.0}},
        {"actuation": {"sample_rate": 20_000.0, "computation_delay_samples": 3}},
        {"simulation": {"n_trials": 100, "circle_trials": 2}},
        {"ilc": {"k_p": 1.9, "k_d": -0.01}},
    ):
        Config.from_dict(data)


def test_oversized_values_are_cut_in_the_message():
    with pytest.raises(ConfigError) as exc:
        Config.from_dict({"coils": {"winding_signs": list(range(10_000))}})
    message = str(exc.value)
    assert message.startswith("`coils.winding_signs` must be an array of 3 values; got [0, 1, 2")
    assert "10000 items" in message and len(message) < 200
    with pytest.raises(ConfigError) as exc:
        Config.from_dict({"mass": {"x" * 5000 + "\n": 1}})
    assert "\n" not in str(exc.value) and len(str(exc.value)) < 300


def test_cli_endless_or_huge_file_is_not_read_whole(tmp_path, capsys):
    """`--config /dev/zero` (or a large file by mistake) stops at MAX_CONFIG_BYTES, exit 2."""
    from mlrt_design.config import MAX_CONFIG_BYTES

    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_CONFIG_BYTES + 1))
    for path in (str(big), "/dev/zero"):
        assert main(["config", "--config", path]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "MiB" in err[0] and path in err[0]
