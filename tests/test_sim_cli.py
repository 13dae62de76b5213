"""`mlrt-design simulate` and `paper`: output keys, exit codes, divergence, bad input."""

import json
import math

import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config, load_config
from mlrt_design.sim import run_paper, simulate

KEYS = {"controller", "scenario", "e_rms", "e_max", "unit", "trial_e_rms", "e_max_all"}


def write_config(tmp_path, text: str):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["--controller", "M5", "--scenario", "track1-none"], "controller"),
        (["--controller", "M1", "--scenario", "track9"], "scenario"),
    ],
)
def test_bad_names_exit_2_with_one_line(capsys, argv, name):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"`{name}` must be one of" in err


def test_simulate_json_has_the_keys_in_si(tmp_path, capsys):
    cfg = write_config(tmp_path, "[simulation]\nn_trials = 3\n")
    plot = tmp_path / "run.png"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "M4",
                "--scenario",
                "track2-complex",
                "--config",
                cfg,
                "--json",
                "--plot",
                str(plot),
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert KEYS <= set(data)
    assert data["controller"] == "M4" and data["scenario"] == "track2-complex" and data["unit"] == "rad"
    assert len(data["trial_e_rms"]) == 3 and not data["diverged"]
    assert 0 < data["e_rms"] <= data["e_max"] <= data["e_max_all"] < 0.01  # rad, a tracking error
    assert plot.stat().st_size > 10_000


def test_too_large_sigma_diverges_with_exit_1(tmp_path, capsys):
    # σ = 3000 rad/s with one sample of computation delay: the sampled observer loop is unstable.
    # Evidence independent of the criterion below: on the design model (no current limit) the
    # error grows without bound and leaves the 1 mm bound within half a second.
    cfg_text = (
        "[observer]\nsigma = 3000.0\n[actuation]\ncomputation_delay_samples = 1\n[simulation]\nn_trials = 2\n"
    )
    cfg = write_config(tmp_path, cfg_text)
    linear = simulate(load_config(cfg), "M2", "track1-none", force_map=False, raise_on_divergence=False)
    assert linear.diverged and 0 < linear.diverged_at < 1.0
    # on the true table the ±4 A limit turns the growth into a limit cycle: caught by the saturation
    # criterion of config.simulation.divergence
    assert (
        main(["simulate", "--controller", "M2", "--scenario", "track1-none", "--config", cfg, "--json"]) == 1
    )
    captured = capsys.readouterr()
    data = json.loads(captured.out)  # strict JSON: no NaN anywhere
    assert data["diverged"] and data["e_rms"] is None and 0 < data["diverged_at"] < 1.0
    assert "diverged at t = " in captured.err and len(captured.err.strip().splitlines()) == 1
    # the same configuration without the observer is fine
    assert main(["simulate", "--controller", "M1", "--scenario", "track1-none", "--config", cfg]) == 0


def test_paper_tables_layout_without_nan(tmp_path):
    cfg = Config().replace(simulation={"n_trials": 2, "circle_trials": 2})
    paper = run_paper(cfg, scenarios=("track1-none", "track2-step", "circle"))
    assert len(paper.runs) == 12
    header, rows = paper.table("track1")
    assert [r[0] for r in rows] == ["M1", "M2", "M3", "M4"]
    assert header == ["controller", "none e_RMS [µm]", "none e_M [µm]"]
    assert paper.table("track2")[0][1] == "step e_RMS [mrad]"
    for key in paper.table_keys():
        for row in paper.table(key)[1]:
            assert all(math.isfinite(float(x)) for x in row[1:])
    md = paper.to_markdown()
    assert "| M4 |" in md and "nan" not in md.lower()
    assert json.loads(paper.to_json())["runs"][0].keys() >= KEYS


@pytest.mark.slow
def test_paper_command_runs_all_32(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["runs"]) == 32
    assert {(r["controller"], r["scenario"]) for r in data["runs"]} == {
        (c, s) for c in ("M1", "M2", "M3", "M4") for s in {r["scenario"] for r in data["runs"]}
    }
    for name in ("tables.md", "runs.json", "track1.csv", "track2.csv", "circle.csv"):
        assert (out / name).stat().st_size > 0
    assert len(list((out / "figures").glob("*.png"))) == 11


def test_run_that_cannot_fit_is_refused_before_allocating(tmp_path, capsys, monkeypatch):
    """On a machine too small for the run's arrays (physical memory taken as 256 MiB here: the
    configuration's bounds already refuse what no machine could hold), 1000 trials of Track1 (about
    0.5 GiB of signals, noise and outputs) are refused before anything is allocated: exit 2, one line
    naming `simulation.n_trials`, nothing on stdout and no plot written."""
    from mlrt_design.sim import plan

    monkeypatch.setattr(plan, "_physical_memory", lambda: 256.0 * 2**20)
    cfg = write_config(tmp_path, "[simulation]\nn_trials = 1000\n")
    figure = tmp_path / "run.png"
    argv = ["simulate", "--controller", "M4", "--scenario", "track1-none", "--plot", str(figure)]
    assert main([*argv, "--config", cfg]) == 2
    out, err = capsys.readouterr()
    assert out == "" and not figure.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "`simulation.n_trials` must be at most" in lines[0]
