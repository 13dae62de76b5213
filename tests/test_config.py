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
