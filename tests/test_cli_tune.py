"""`mlrt-design tune`: exit codes, the tuned TOML (complete, commented, atomic), table and JSON.

The learning half is replaced by a stand-in with the agreed `synthesize_learning` interface so
these tests check the command's mechanics; the observer half is the real synthesis.
"""

import dataclasses
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mlrt_design._atomic import write_bytes_atomically
from mlrt_design.cli import main
from mlrt_design.config import Config, load_config
from mlrt_design.design import tuning

KEYS = ("learning_factor_band", "trials_to_10x", "sampled_norm_family", "lifted_norm_family", "noise_gain")


@dataclasses.dataclass(frozen=True)
class FakeLearning:
    config: Config
    feasible: bool
    binding: str
    before: dict
    after: dict
    method: str = "stand-in"

    def to_dict(self):
        return {
            "feasible": self.feasible,
            "binding": self.binding,
            "before": self.before,
            "after": self.after,
        }


def fake_synthesis(feasible=True):
    def synthesize_learning(config, *, band_hz=None, progress=None):
        if progress is not None:
            progress(1, 1, "learning")
        tuned = config.replace(ilc={"k_p": 0.5}) if feasible else config
        before = dict(zip(KEYS, (0.95, 45, 0.96, 0.97, 1.0), strict=True))
        after = dict(zip(KEYS, (0.15, 2, 0.9, 0.92, 1.8), strict=True))
        return FakeLearning(
            tuned, feasible, "sampled ∞-norm ≤ 0.9" if feasible else "no gain converges", before, after
        )

    return synthesize_learning


@pytest.fixture
def stub(monkeypatch):
    real = tuning.tune

    def patched(feasible=True):
        def tune(config, **kw):
            kw.setdefault("learning_synthesis", fake_synthesis(feasible))
            return real(config, **kw)

        monkeypatch.setattr(tuning, "tune", tune)

    return patched


def test_tune_writes_a_complete_commented_toml(stub, tmp_path, capsys):
    stub(True)
    out = tmp_path / "tuned.toml"
    assert main(["tune", "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    cfg = load_config(out)
    # tuned values in, everything else the default; the whole configuration is there
    assert cfg.observer.sigma != 1000.0 and cfg.observer.velocity_filter_hz != 200.0
    assert cfg.ilc.k_p == 0.5
    assert set(tomllib.loads(text)) == set(Config().to_dict())
    assert cfg.replace(observer=dataclasses.asdict(Config().observer), ilc={"k_p": 0.05}) == Config()
    # commented: the header says what was tuned, each key carries its docstring
    assert "# Tuned by `mlrt-design tune` from the embedded defaults" in text
    assert "#   observer.sigma: 1000.0 ->" in text
    assert "# observer gain σ = L [rad/s]" in text
    captured = capsys.readouterr()
    assert "axis z" in captured.out and "axis gamma" in captured.out
    assert "observer gain σ [rad/s]" in captured.out
    assert "binding: observer: Ms ≤ 2" in captured.out
    assert "[#" in captured.err and "wrote" in captured.err  # the progress bar and the file


def test_tune_json(stub, tmp_path, capsys):
    stub(True)
    assert main(["tune", "--json", "--out", str(tmp_path / "t.toml")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["feasible"] is True
    assert len(data["table"]) == 6 * len(tuning.TABLE_ROWS)
    row = next(r for r in data["table"] if r["axis"] == "x" and r["key"] == "sigma")
    assert row["before"] == 1000.0 and row["after"] == pytest.approx(data["observer"]["after"]["sigma"])
    assert {c["key"] for c in data["changed"]} >= {"observer.sigma", "observer.velocity_filter_hz", "ilc.k_p"}


def test_infeasible_exits_1_names_the_constraint_and_writes_nothing(stub, tmp_path, capsys):
    stub(False)
    out = tmp_path / "tuned.toml"
    out.write_text("# keep me\n", encoding="utf-8")
    assert main(["tune", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "no design meets the constraints" in err and "no gain converges" in err
    assert out.read_text(encoding="utf-8") == "# keep me\n"


def test_infeasible_observer_bound(stub, tmp_path, capsys):
    stub(True)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[observer]\nmax_sensitivity = 1.05\n", encoding="utf-8")
    assert main(["tune", "--config", str(cfg), "--out", str(tmp_path / "t.toml")]) == 1
    assert "observer: Ms ≤ 1.05" in capsys.readouterr().err
    assert not (tmp_path / "t.toml").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--out", "{tmp}"], "`--out` must name a .toml file"),
        (["--out", "{tmp}/missing/t.toml"], "`--out` must be in an existing folder"),
        (["--config", "{tmp}/nope.toml"], "`--config` must be a readable TOML file"),
        (["--band-hz", "-1", "--out", "{tmp}/t.toml"], "`--band-hz` must be"),
    ],
)
def test_bad_input_exits_2_before_any_synthesis(monkeypatch, tmp_path, capsys, args, message):
    def never(*a, **k):
        raise AssertionError("the synthesis ran on bad input")

    monkeypatch.setattr(tuning, "tune", never)
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["tune", *args]) == 2
    assert message in capsys.readouterr().err


def test_write_is_atomic(monkeypatch, tmp_path):
    out = tmp_path / "t.toml"
    out.write_text("old\n", encoding="utf-8")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        write_bytes_atomically(out, b"new\n")
    assert out.read_text(encoding="utf-8") == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]  # no temporary left


def test_cli_subprocess_help_and_bad_out(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    run = subprocess.run(
        [sys.executable, "-m", "mlrt_design.cli", "tune", "--help"], capture_output=True, text=True, env=env
    )
    assert run.returncode == 0 and "--out FILE" in run.stdout
    run = subprocess.run(
        [sys.executable, "-m", "mlrt_design.cli", "tune", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode == 2 and "`--out` must name a .toml file" in run.stderr
    assert "Traceback" not in run.stderr


def test_tune_end_to_end_the_tuned_design_passes_check(tmp_path, capsys):
    """The real syntheses: the tuned file passes every design check, PD law gate included."""
    from mlrt_design.design import run_checks

    out = tmp_path / "tuned.toml"
    assert main(["tune", "--out", str(out)]) == 0
    cfg = load_config(out)
    report = run_checks(cfg)
    assert report.ok, [c.name for c in report.failed]
    assert cfg.observer.sigma < 1000.0  # Ms ≤ 2 over the family forbids the publication's σ
    assert cfg.ilc.k_p > 0.05  # learns faster than Eq. 18's k_ip = 0.05
    assert "learning:" in capsys.readouterr().out
