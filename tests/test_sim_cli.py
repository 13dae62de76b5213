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


@pytest.mark.xfail(strict=False, reason="run-size guard lands with the sim runner")
def test_run_that_cannot_fit_is_refused_before_allocating(tmp_path):
    """Within every bound, 1000 trials × 64 RK4 steps × 100 raw sensor samples per control sample
    is 2000 s of table time with 2·10⁸ raw samples per sensor channel (~10 GB of noise alone):
    the run must estimate its size and refuse with exit 2 naming `simulation.n_trials`, within
    seconds. In a child process with a 4 GiB address-space limit and a 20 s timeout, so the test
    cannot take the machine's memory or hours of its time while the guard is missing."""
    import resource
    import subprocess
    import sys

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))

    cfg = write_config(
        tmp_path, "[simulation]\nn_trials = 1000\nrk4_substeps = 64\n[simulation.noise]\noversampling = 100\n"
    )
    argv = [
        sys.executable,
        "-m",
        "mlrt_design.cli",
        "simulate",
        "--controller",
        "M4",
        "--scenario",
        "track1-none",
    ]
    try:
        done = subprocess.run(
            [*argv, "--config", cfg], capture_output=True, text=True, timeout=20, preexec_fn=limit
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the run started instead of being refused")
    assert done.returncode == 2 and done.stdout == ""
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and "`simulation.n_trials` must be" in err[0]
