"""`mlrt-design report`: exit codes 0 / 1 / 2, one line on bad input, the report written on failure.

Runs that get past the input checks use a reduced `collect`: no experiment runs, in this
process, the coupling analysis on a 2-point grid per coordinate (the full report is
test_report_regenerate's).
"""

import html
import importlib
import json
import re
import subprocess
import sys

import pytest

from mlrt_design.cli import main

writer = importlib.import_module("mlrt_design.report.writer")
collect_module = importlib.import_module("mlrt_design.report.collect")
_COLLECT = collect_module.collect


def _reduced_collect(config, options, **kwargs):
    return _COLLECT(config, options.replace(scenarios=(), parallel=False), **kwargs)


@pytest.fixture
def reduced_suite(monkeypatch):
    """`mlrt-design report` without experiment runs and with a coarse coupling grid."""
    from mlrt_design.dynamics import coupling_analysis

    monkeypatch.setattr(writer, "collect", _reduced_collect)
    monkeypatch.setattr(
        collect_module, "_timed_coupling", lambda config: (coupling_analysis(config, grid_points=2), 0.0)
    )


def _text(page: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def test_default_config_passes_and_replaces_only_its_own_files(tmp_path, capsys, reduced_suite):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "stale.png").write_bytes(b"old figure")
    (tmp_path / "figures" / "mine.png").write_bytes(b"the user's figure")
    (tmp_path / "notes.txt").write_text("the user's")
    # a previous report's manifest: its own stale figure, and a name outside the folder
    (tmp_path / "results.json").write_text(json.dumps({"files": ["figures/stale.png", "../escape.txt"]}))
    (tmp_path.parent / "escape.txt").write_text("outside")

    assert main(["report", "--no-tuned", "--no-calibrated", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "design checks passed" in out
    assert (tmp_path / "stability_report.html").is_file()
    assert not (tmp_path / "figures" / "stale.png").exists()
    assert (tmp_path / "figures" / "mine.png").read_bytes() == b"the user's figure"
    assert (tmp_path / "notes.txt").read_text() == "the user's"
    assert (tmp_path.parent / "escape.txt").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".report-tmp-")]


def test_failing_check_exits_1_with_the_failure_on_top_of_the_report(tmp_path, capsys, reduced_suite):
    # k_ip = 1.5 breaks the ILC condition (a configuration that fails the design gate)
    config = tmp_path / "bad.toml"
    config.write_text("[ilc]\nk_p = 1.5\n")
    out = tmp_path / "out"
    assert main(["report", "--no-tuned", "--no-calibrated", "--config", str(config), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "FAILED" in err and ".ilc." in err
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert results["ok"] is False
    failed = [c["name"] for c in results["checks"] if not c["passed"]]
    assert failed and all(name in err for name in failed)
    page = (out / "stability_report.html").read_text(encoding="utf-8")
    top = _text(page[: page.index('id="configuration"')])
    assert "DESIGN CHECKS FAIL" in top
    for name in failed:
        assert name in top


@pytest.mark.parametrize(
    ("content", "needle"),
    [("[pid]\ncrossover_hz = -1\n", "pid.crossover_hz"), ("[nope]\nx = 1\n", "nope"), ("a = [", "TOML")],
)
def test_bad_config_exits_2_with_one_line(tmp_path, capsys, content, needle, monkeypatch):
    monkeypatch.setattr(writer, "collect", _must_not_run)
    config = tmp_path / "c.toml"
    config.write_text(content)
    assert main(["report", "--config", str(config), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not (tmp_path / "out").exists()


def test_out_that_is_a_file_fails_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(writer, "collect", _must_not_run)
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["report", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`--out` must be a directory" in err[0]


def test_console_entry_point_prints_no_traceback(tmp_path):
    config = tmp_path / "missing.toml"
    proc = subprocess.run(
        [sys.executable, "-m", "mlrt_design.cli", "report", "--config", str(config), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def _must_not_run(*args, **kwargs):
    raise AssertionError("the report must not start its work on bad input")
