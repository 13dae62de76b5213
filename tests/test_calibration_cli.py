"""`mlrt-design calibrate`: exit 2 with one readable line on bad input, exit 0 and the files on success.

Run in-process through `mlrt_design.cli.main` (as tests/test_cli_paths.py and test_cli_tune.py do),
plus one subprocess run to see that no traceback reaches the user.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import mlrt_design.calibration as calibration
from mlrt_design.cli import main
from mlrt_design.config import Config, load_config

HEADER = "controller,scenario,index,value,trial,uncertainty\n"
#: two M1 track1-none cells of the size a 2 µm sensor noise gives (tests/test_calibration.py:
#: 3 µm gives e_rms 1.7 µm, e_max 5.7 µm on the default seed); only one cheap run to simulate
GOOD = HEADER + "M1,track1-none,e_rms,1.2e-06,,1.2e-08\nM1,track1-none,e_max,4.0e-06,,4.0e-08\n"
CHEAP = ["--parameters", "noise_position", "--starts", "1", "--screen", "0", "--workers", "1", "--quiet"]


def _must_not_run(*args, **kwargs):
    raise AssertionError("the calibration ran on bad input")


@pytest.fixture
def measured(tmp_path):
    path = tmp_path / "measured.csv"
    path.write_text(GOOD, encoding="utf-8")
    return path


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.mark.parametrize(
    "text, words",
    [
        ("controller,scenario,index\nM1,track1-none,e_rms\n", ["`value`"]),
        (HEADER + "M1,track1-nowhere,e_rms,1e-6,,\n", ["row 1", "`scenario`", "track1-nowhere"]),
        (HEADER + "M1,track1-none,e_rms,3.0,,\n", ["`value`"]),  # 3 m: a unit slip
    ],
)
def test_malformed_measured_csv_exits_2_naming_file_and_column(tmp_path, capsys, monkeypatch, text, words):
    import mlrt_design.calibration.fit as fit

    monkeypatch.setattr(fit, "CalibrationProblem", _must_not_run)
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "c.toml"
    assert main(["calibrate", "--measured", str(path), "--out", str(out), *CHEAP]) == 2
    line = one_error_line(capsys)
    assert str(path) in line, line
    for w in words:
        assert w in line, (w, line)
    assert not out.exists()


def test_missing_measured_file_exits_2(tmp_path, capsys):
    assert (
        main(["calibrate", "--measured", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "c.toml")]) == 2
    )
    assert "nope.csv" in one_error_line(capsys)


def test_unknown_parameter_exits_2(measured, tmp_path, capsys, monkeypatch):
    import mlrt_design.calibration.fit as fit

    monkeypatch.setattr(fit, "CalibrationProblem", _must_not_run)
    out = tmp_path / "c.toml"
    args = ["calibrate", "--measured", str(measured), "--out", str(out), "--workers", "1", "--quiet"]
    assert main([*args, "--parameters", "bogus"]) == 2
    line = one_error_line(capsys)
    assert "`parameters`" in line and "bogus" in line, line
    assert main([*args, "--holdout", "M7"]) == 2
    assert "`holdout`" in one_error_line(capsys)
    assert main([*args, "--starts", "0"]) == 2
    assert "`starts`" in one_error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("name", ["", "dir.toml"])
def test_out_directory_exits_2_and_writes_nothing(measured, tmp_path, capsys, monkeypatch, name):
    monkeypatch.setattr(calibration, "calibrate", _must_not_run)
    folder = tmp_path / "target"
    if name:
        folder = folder / name
    folder.mkdir(parents=True)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["calibrate", "--measured", str(measured), "--out", str(folder), *CHEAP]) == 2
    assert "`--out`" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert list(folder.iterdir()) == []


def test_cheap_run_writes_toml_and_figure(measured, tmp_path, capsys):
    out, figure = tmp_path / "calibrated.toml", tmp_path / "fit.png"
    argv = ["calibrate", "--measured", str(measured), "--out", str(out), "--figure", str(figure), *CHEAP]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "identified parameters" in captured.out and "simulation.noise.position" in captured.out
    assert "wrote" in captured.err and str(out) in captured.err
    cfg = load_config(out)
    # the fit moved the noise off its 0.5 µm default towards the ~2 µm the cells ask for (a
    # 1.2 µm e_rms needs several times the default noise: 0.5 µm gives 0.29 µm)
    assert cfg.simulation.noise.position > 2 * Config().simulation.noise.position
    assert cfg.pid == Config().pid and cfg.observer == Config().observer
    assert "CALIBRATED" in out.read_text(encoding="utf-8")
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_json_output_is_valid(measured, tmp_path, capsys):
    import json

    out = tmp_path / "c.toml"
    assert main(["calibrate", "--measured", str(measured), "--out", str(out), "--json", *CHEAP]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in data["parameters"]] == ["noise_position"]
    assert len(data["cells"]) == 2 and all(c["used"] == "fitted" for c in data["cells"])
    assert out.exists()


def test_subprocess_bad_parameter_has_no_traceback(measured, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "mlrt_design.cli",
            "calibrate",
            "--measured",
            str(measured),
            "--out",
            str(tmp_path / "c.toml"),
            "--parameters",
            "bogus",
            "--workers",
            "1",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "`parameters`" in lines[0] and "Traceback" not in run.stderr, run.stderr
    assert not (tmp_path / "c.toml").exists()


@pytest.fixture(scope="module")
def sensor_log(tmp_path_factory):
    """A 'measured' trial log: M1 on track1-none simulated with 3 µm sensor noise and another seed,
    logged from the sensor signal as a table would log it."""
    from mlrt_design.measured import log_from_result
    from mlrt_design.sim import simulate

    config = Config().replace(simulation={"seed": 7, "noise": {"position": 3e-6}})
    path = tmp_path_factory.mktemp("log") / "m1_track1_none.csv"
    log_from_result(simulate(config, "M1", "track1-none"), "sensor").write(path)
    return path


def test_log_alone_is_a_data_set_and_its_noise_is_recovered(sensor_log, tmp_path, capsys):
    out = tmp_path / "c.toml"
    argv = ["calibrate", "--measured", "none", "--log", str(sensor_log), "--parameters", "noise_position"]
    assert (
        main([*argv, "--starts", "1", "--screen", "4", "--workers", "1", "--quiet", "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    # the log's indices: the last trial's e_rms and e_max, every trial's e_rms, e_max_all
    assert "e_rms (trial 12)" in text and "e_max_all" in text
    calibrated = load_config(out).simulation.noise.position
    # generated with 3 µm on another seed: one realisation of 24 s of noise; the interval the fit
    # states is about ±6 %, so 15 % is a loose but failing-capable bound
    assert calibrated == pytest.approx(3e-6, rel=0.15)


def test_log_without_controller_and_a_cell_given_twice_exit_2(sensor_log, measured, tmp_path, capsys):
    text = sensor_log.read_text(encoding="utf-8").splitlines()
    header = text[0].split(",")
    keep = [i for i, name in enumerate(header) if name != "controller"]
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(",".join(row.split(",")[i] for i in keep) for row in text) + "\n")
    assert (
        main(["calibrate", "--measured", "none", "--log", str(bare), "--out", str(tmp_path / "a.toml")]) == 2
    )
    assert "`--log`" in one_error_line(capsys)
    # the measured file and the log both give M1 track1-none e_rms (last trial)
    argv = [
        "calibrate",
        "--measured",
        str(measured),
        "--log",
        str(sensor_log),
        "--out",
        str(tmp_path / "b.toml"),
    ]
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert "given twice" in line and "track1-none" in line
    assert not (tmp_path / "a.toml").exists() and not (tmp_path / "b.toml").exists()
