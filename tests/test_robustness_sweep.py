"""Parameter sweeps: axes and their validation, the rows against the design gate evaluated directly,
identical tables from the in-process run, the local pool and a Dask LocalCluster, resume, the CLI.

The reference for every row is `design.run_checks` (and `sim.simulate`) called directly on the
point's configuration: a sweep must add nothing to, and lose nothing of, the gate it repeats.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import run_checks
from mlrt_design.errors import ConfigError, MlrtInputError
from mlrt_design.robustness import check_row, load_axes, parse_set, relative_margin, resume_sweep, run_sweep
from mlrt_design.robustness.axes import MAX_POINTS, grid, point_config, validate_grid
from mlrt_design.study import LocalExecutor, SerialExecutor, StudyStore

# σ inside the observer's stable range, and k_p = 1.5, for which ‖Q(1 − N_r·G_ILC)‖∞ exceeds 1
# (the learning gain is 30× the publication's 0.05): one feasible and one infeasible column
AXES = {"observer.sigma": [600.0, 1400.0], "ilc.k_p": [0.05, 1.5]}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 2 × 2 sweep run in this process, one point per chunk."""
    out = tmp_path_factory.mktemp("sweep") / "ref"
    return run_sweep(Config(), AXES, out=out, executor=SerialExecutor(), chunk_size=1)


# --- axes ------------------------------------------------------------------------------------


def test_ranges_are_numpy_linspace_and_geomspace_with_exact_ends():
    key, values = parse_set("observer.sigma=200:2000:10")
    assert key == "observer.sigma"
    np.testing.assert_array_equal(values, np.linspace(200.0, 2000.0, 10))
    _, values = parse_set("observer.sigma = 100:3000:5:log")
    np.testing.assert_allclose(values, np.geomspace(100.0, 3000.0, 5), rtol=1e-15)
    assert values[0] == 100.0 and values[-1] == 3000.0


def test_lists_are_read_as_toml_values_else_strings():
    assert parse_set("ilc.k_p=0.05,0.2,1") == ("ilc.k_p", [0.05, 0.2, 1])
    assert parse_set("ilc.filtering=zero-phase,causal") == ("ilc.filtering", ["zero-phase", "causal"])
    assert parse_set("simulation.seed=3") == ("simulation.seed", [3])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("observer.sigmaa=1,2", "unknown key `sigmaa` in [observer]; allowed: sigma"),
        ("observr.sigma=1,2", "unknown key `observr`; allowed: magnets"),
        ("observer=1,2", "`observer` must be a key inside the section"),
        ("observer.sigma", "`--set` must be KEY=start:stop:num"),
        ("observer.sigma=", "`--set observer.sigma` must be given values"),
        ("observer.sigma=1:2", "start:stop:num or start:stop:num:log"),
        ("observer.sigma=1:2:0", "`observer.sigma num` must be an integer >= 1"),
        ("observer.sigma=a:2:3", "`observer.sigma start` must be a finite number"),
        ("observer.sigma=0:10:3:log", "of one sign and not 0 for a log range"),
        ("simulation.seed=0:10:4", "`simulation.seed` must be whole numbers"),
    ],
)
def test_bad_set_specs_name_the_key(spec, message):
    with pytest.raises(ConfigError) as info:
        parse_set(spec)
    assert message in str(info.value)


def test_an_axes_file_in_nested_or_quoted_form(tmp_path):
    path = tmp_path / "axes.toml"
    path.write_text(
        '[axes]\n"ilc.k_p" = [0.05, 0.2]\n[axes.observer]\nsigma = {start = 200.0, stop = 1800.0, num = 3}\n'
    )
    assert load_axes(path) == {"ilc.k_p": [0.05, 0.2], "observer.sigma": [200.0, 1000.0, 1800.0]}
    path.write_text("[axes]\n")
    with pytest.raises(ConfigError, match="one non-empty table"):
        load_axes(path)
    path.write_text('[axes]\n"observer.sigma" = {start = 1.0, num = 3}\n')
    with pytest.raises(ConfigError, match="`observer.sigma` must be a list or a table"):
        load_axes(path)


def test_the_grid_is_the_product_last_key_fastest_and_every_point_is_validated():
    points = grid(AXES)
    assert points == [
        {"observer.sigma": 600.0, "ilc.k_p": 0.05},
        {"observer.sigma": 600.0, "ilc.k_p": 1.5},
        {"observer.sigma": 1400.0, "ilc.k_p": 0.05},
        {"observer.sigma": 1400.0, "ilc.k_p": 1.5},
    ]
    assert point_config(Config(), points[1]).ilc.k_p == 1.5
    # NumPy arrays of values are lists of their elements, as Python scalars
    assert grid({k: np.array(v) for k, v in AXES.items()}) == points
    assert type(validate_grid(Config(), {"ilc.k_p": np.linspace(0.1, 0.2, 2)})[0]["ilc.k_p"]) is float
    # the configuration's own validation, with the point that carries the bad value
    with pytest.raises(ConfigError) as info:
        validate_grid(Config(), {"ilc.k_p": [0.05], "observer.sigma": [500.0, -5.0]})
    text = str(info.value)
    assert (
        text.startswith("`observer.sigma` must be")
        and "sweep point 1: ilc.k_p=0.05, observer.sigma=-5.0" in text
    )
    with pytest.raises(ConfigError, match="`ilc.filtering` must be one of"):
        validate_grid(Config(), {"ilc.filtering": ["zero-phase", "acausal"]})
    with pytest.raises(ConfigError, match="without repeated values"):
        grid({"ilc.k_p": [0.1, 0.1]})
    with pytest.raises(ConfigError, match=f"at most {MAX_POINTS} points"):
        grid({"observer.sigma": list(range(1, 1001)), "ilc.k_p": list(range(1, 1001))})


# --- rows ------------------------------------------------------------------------------------


def test_relative_margin_closed_forms():
    assert relative_margin(0.95, 1.0, "<") == pytest.approx(0.05)
    assert relative_margin(1.2, 1.0, "<") == pytest.approx(-0.2)
    assert relative_margin(63.0, 45.0, ">=") == pytest.approx(0.4)
    assert relative_margin(6, 6, ">=") == 0.0
    # tuned phase margin 68.0 in [67.5, 69.5]: 0.5° from the nearer end over a half width of 1°
    assert relative_margin(68.0, [67.5, 69.5], "in") == pytest.approx(0.5)
    assert relative_margin(70.0, [67.5, 69.5], "in") == pytest.approx(-0.5)
    assert math.isnan(relative_margin(None, 1.0, "<"))


def test_check_row_holds_every_check_of_the_gate(default_config):
    report = run_checks(default_config)
    row = check_row(report)
    for c in report.checks:
        assert row[f"pass.{c.name}"] is c.passed
        assert row[f"m.{c.name}"] == float(c.value)
        assert (row[f"margin.{c.name}"] >= 0) == c.passed
    margins = {c.name: row[f"margin.{c.name}"] for c in report.checks if c.name != "wrench_map.rank"}
    assert row["binding"] == min(margins, key=margins.get)
    assert row["m.min_margin"] == min(margins.values())


def test_every_row_is_the_gate_evaluated_directly(reference):
    frame = reference.to_pandas()
    assert list(frame.index) == [0, 1, 2, 3]
    for index, point in enumerate(grid(AXES)):
        report = run_checks(point_config(Config(), point))
        row = frame.loc[index]
        assert row["set.observer.sigma"] == point["observer.sigma"] and row["set.ilc.k_p"] == point["ilc.k_p"]
        for c in report.checks:
            assert row[f"pass.{c.name}"] == c.passed, c.name
            assert row[f"m.{c.name}"] == float(c.value), c.name
        assert row["passed"] == report.ok
    # k_p = 1.5 breaks the ILC condition of Theorem 1 on every axis; k_p = 0.05 meets every check
    assert list(frame["passed"]) == [True, False, True, False]
    assert not frame.loc[1, "pass.z.ilc.convergence_norm"] and frame.loc[1, "m.z.ilc.convergence_norm"] > 1.0


def test_summary_is_written_and_counts_the_feasible_points(reference):
    on_disk = json.loads((reference.out / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(reference.summary))
    s = reference.summary
    assert s["kind"] == "sweep" and s["samples"] == 4
    assert s["yield"]["passed"] == 2 and reference.feasible == 2
    assert s["axes"] == AXES
    assert s["checks"]["pass.z.ilc.convergence_norm"] == {"passed": 2, "fraction": 0.5}
    # the learning gain, not σ, drives the failing ILC check: |ρ| = 1 on the 2 × 2 grid
    ranking = s["sensitivity"]["pass.z.ilc.convergence_norm"]["ranking"]
    assert ranking[0]["input"] == "set.ilc.k_p" and ranking[0]["rho"] == pytest.approx(-1.0)
    assert s["limits"]["m.z.ilc.convergence_norm"]["sense"] == "<"
    assert "feasible=2" in repr(reference) and "feasible (every check passes)" in reference._repr_html_()


# --- execution -------------------------------------------------------------------------------


def same_rows(a, b) -> bool:
    """The same columns and values bit for bit, NaN equal to NaN (pyarrow's `equals` is not: the
    margin of a non-finite value is NaN, e.g. the transient growth of a map with ρ ≥ 1)."""
    return a.schema.equals(b.schema) and a.to_pandas().equals(b.to_pandas())


def test_local_pool_and_dask_give_the_in_process_table(tmp_path, reference, cluster):
    from mlrt_design.study import DaskExecutor

    expected = reference.table()
    pool = run_sweep(Config(), AXES, out=tmp_path / "pool", executor=LocalExecutor(2), chunk_size=1)
    assert same_rows(pool.table(), expected)
    dask = run_sweep(
        Config(), AXES, out=tmp_path / "dask", executor=DaskExecutor(cluster.scheduler_address), chunk_size=1
    )
    assert same_rows(dask.table(), expected)
    assert dask.summary == reference.summary


def test_resume_recomputes_only_the_missing_chunks(tmp_path, reference):
    import shutil

    out = tmp_path / "cut"
    shutil.copytree(reference.out, out)
    StudyStore(out).chunk_path(2).unlink()  # as if the run had been stopped with chunk 2 in flight
    (out / "summary.json").unlink()
    done = resume_sweep(out, executor=SerialExecutor())
    assert (done.computed, done.reused) == (1, 3)
    assert same_rows(done.table(), reference.table())
    with pytest.raises(MlrtInputError, match="must be a sweep folder"):
        resume_sweep(tmp_path / "nothing")
    with pytest.raises(MlrtInputError, match="already holds this study"):
        run_sweep(Config(), AXES, out=out, chunk_size=1)


def test_experiments_add_the_runs_errors(tmp_path):
    axes = {"ilc.k_p": [0.05]}
    result = run_sweep(Config(), axes, out=tmp_path / "exp", experiments=["track1-none"], controllers=["M4"])
    row = result.to_pandas().loc[0]
    direct = __import__("mlrt_design.sim", fromlist=["simulate"]).simulate(
        Config(), "M4", "track1-none", raise_on_divergence=False
    )
    assert row["m.M4.track1-none.e_rms"] == direct.e_rms
    assert row["m.M4.track1-none.e_max"] == direct.e_max
    assert row["pass.M4.track1-none.converged"] and row["passed"]
    with pytest.raises(ConfigError, match="`--experiments` must be one of"):
        run_sweep(Config(), axes, out=tmp_path / "bad", experiments=["track3"])


# --- figures and the command line -------------------------------------------------------------


def test_figures_draw_each_family_and_the_feasible_region(reference):
    fig = reference.plot_metrics()
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert "ilc.convergence_norm" in titles and "min_margin" in titles
    fig = reference.plot_contour()
    assert fig.axes[0].get_xlabel() == "observer.sigma" and fig.axes[0].get_ylabel() == "ilc.k_p"
    with pytest.raises(ConfigError, match="`keys` must be two swept numeric keys"):
        reference.plot_contour(keys=["observer.sigma"])


def test_cli_sweep_exit_codes_and_files(tmp_path, capsys):
    from mlrt_design.cli import main

    out = tmp_path / "cli"
    args = ["sweep", "--set", "ilc.k_p=0.05,1.5", "--out", str(out), "--workers", "1"]
    assert main([*args, "--min-feasible", "0.4"]) == 0
    printed = capsys.readouterr().out
    assert "feasible (every check passes): 1 of 2 (50.0 %)" in printed
    assert "ilc.convergence_norm on x, y, z, alpha, beta, gamma: 1" in printed
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["metrics.png"]
    assert json.loads((out / "summary.json").read_text())["yield"]["passed"] == 1
    # the same sweep resumed: nothing to run; --min-feasible above the fraction is exit 1
    assert main(["sweep", "--resume", str(out), "--workers", "1", "--min-feasible", "0.6"]) == 1
    capsys.readouterr()
    for bad, message in [
        (["--set", "ilc.kp=1,2"], "unknown key `kp` in [ilc]"),
        (["--set", "observer.sigma=-1,5"], "`observer.sigma` must be"),
        ([], "`--set` must be at least one axis"),
    ]:
        assert main(["sweep", "--out", str(tmp_path / "bad"), *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err


def test_cli_sweep_on_a_scheduler_that_does_not_answer_is_exit_2_within_its_timeout(tmp_path, capsys):
    """--connect-timeout 2: exit 2 within the 2 s and the client's start; a timeout that is not
    positive is refused by name."""
    import time

    from mlrt_design.cli import main

    start = time.perf_counter()
    # port 9 (discard) on loopback: nothing listens there
    args = [
        "sweep",
        "--set",
        "ilc.k_p=0.05",
        "--out",
        str(tmp_path / "s"),
        "--scheduler",
        "tcp://127.0.0.1:9",
    ]
    code = main([*args, "--connect-timeout", "2"])
    assert code == 2 and time.perf_counter() - start < 7.0
    assert "`--scheduler` must be the address of a running Dask scheduler" in capsys.readouterr().err
    assert main([*args, "--connect-timeout", "0"]) == 2
    err = capsys.readouterr().err
    assert "`--connect-timeout` must be" in err and len(err.strip().splitlines()) == 1


def test_a_point_without_a_design_is_an_infeasible_row_not_a_failed_sweep(tmp_path, default_config):
    # 89° of phase margin at 21 Hz: no filtered PID meets it within Ms, Mt ≤ 1.4, so `run_checks`
    # refuses that configuration (an MlrtInputError naming the targets)
    with pytest.raises(MlrtInputError) as refused:
        run_checks(point_config(default_config, {"pid.phase_margin_deg": 89.0}))
    result = run_sweep(default_config, {"pid.phase_margin_deg": [68.5, 89.0]}, out=tmp_path / "pm")
    frame = result.to_pandas()
    assert list(frame["passed"]) == [True, False]
    assert frame.loc[0, "error"] == "" and frame.loc[1, "error"] == str(refused.value)
    names = [c.name for c in run_checks(default_config).checks]
    assert not frame.loc[1, [f"pass.{n}" for n in names]].any()
    assert frame.loc[1, [f"m.{n}" for n in names]].isna().all()
    assert result.summary["undesignable"] == {"points": 1, "first": {"index": 1, "error": str(refused.value)}}
