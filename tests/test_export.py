"""The exported controller: generated C of the loop's own controller Function, in the loop and alone.

References: the toolkit's own simulation of the same plan (`sim.runner.run_plan`) and its own
learning law (`sim.learning.Eq18Learning`, the DFT-domain operator). Double precision must agree
to 1e-9 relative (the same operations in a different order: rounding only, ~1e-15, a margin of
10⁶); the indices to 6 significant digits. Single precision is bounded by the sensor noise 1σ
(config.simulation.noise): float rounding must stay far below what the sensors resolve.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess

import numpy as np
import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.export import ExportUnsupported, export_controller
from mlrt_design.export.controller import controller_from_step
from mlrt_design.export.csource import build_shared, state_bytes, write_sources
from mlrt_design.export.inloop import run_plan_exported
from mlrt_design.export.learning import learning_update_function
from mlrt_design.export.library import ControllerLibrary
from mlrt_design.sim.learning import Eq18Learning
from mlrt_design.sim.plan import build_plan
from mlrt_design.sim.runner import run_plan

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler")

#: one run per controller: both single-axis tracks, the coupled circle, every disturbance kind
RUNS = [("M1", "track2-step"), ("M2", "track1-polyfoam"), ("M3", "track1-complex"), ("M4", "circle")]


@pytest.fixture(scope="module")
def short_config() -> Config:
    """Two trials (the learning law runs once between them)."""
    c = Config()
    return dataclasses.replace(c, simulation=dataclasses.replace(c.simulation, n_trials=2, circle_trials=2))


@pytest.fixture(scope="module")
def circle_runs(short_config, tmp_path_factory):
    """M4 on the circle: (plan, the simulation's result, the exported C in its loop), shared by the
    in-the-loop test and the FMU's replay of the recorded sensor data."""
    plan = build_plan(short_config, "M4", "circle")
    folder = tmp_path_factory.mktemp("circle")
    return plan, run_plan(plan), run_plan_exported(plan, short_config, "double", folder)


@pytest.fixture(scope="module")
def cli_export(tmp_path_factory):
    """`mlrt-design export --fmu` of the default configuration, built once with its Makefile."""
    out = tmp_path_factory.mktemp("cli") / "ctrl"
    assert main(["export", "--out", str(out), "--fmu", "--json"]) == 0
    proc = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def _rel(got, ref) -> float:
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    return float(np.max(np.abs(got - ref)) / max(float(np.max(np.abs(ref))), 1e-300))


@pytest.mark.parametrize(
    ("filtering", "lead"), [("zero-phase", 0), ("zero-phase", 3), ("causal", 0), ("causal", 2)]
)
def test_learning_update_matches_the_simulation_law(default_config, filtering, lead):
    c = default_config
    c = dataclasses.replace(c, ilc=dataclasses.replace(c.ilc, filtering=filtering, lead=lead))
    rng = np.random.default_rng(15)
    u, e = 1e-5 * rng.standard_normal(2000), 1e-6 * rng.standard_normal(2000)
    ref = Eq18Learning.from_config(c, 2000).update(u[None], e[None])[0]
    got = learning_update_function(c, 2000)(u, e).full().ravel()
    assert _rel(got, ref) < 1e-12


def test_a_previous_export_is_replaced_atomically(cli_export, tmp_path):
    import shutil as sh

    out = tmp_path / "ctrl"
    sh.copytree(cli_export, out)
    (out / "stale.txt").write_text("from the previous export")
    assert main(["export", "--out", str(out), "--precision", "single"]) == 0
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "export.json").read_text())["precision"] == "single"
    assert "#define casadi_real float" in (out / "mlrt_generated.h").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left


@pytest.mark.parametrize("law", ["constrained"])
def test_unsupported_laws_are_refused_naming_the_law(default_config, law, tmp_path):
    c = dataclasses.replace(default_config, ilc=dataclasses.replace(default_config.ilc, law=law))
    with pytest.raises(ExportUnsupported, match=f"{law}.*QP.*supported: pd, norm-optimal"):
        export_controller(c, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[ilc]\nlaw = "{law}"\n')
    assert main(["export", "--config", str(cfg), "--out", str(tmp_path / "out")]) == 2


@pytest.mark.parametrize(("controller", "scenario"), RUNS)
def test_exported_controller_in_the_loop_matches_the_simulation(
    short_config, controller, scenario, tmp_path, request
):
    if scenario == "circle":
        plan, ref, double = request.getfixturevalue("circle_runs")
    else:
        plan = build_plan(short_config, controller, scenario)
        ref = run_plan(plan)
        double = run_plan_exported(plan, short_config, "double", tmp_path / "double")
    s = double.series
    for name in ("position", "measured", "u_applied"):
        assert _rel(plan.shown(s[name]), getattr(ref, name)) < 1e-9, name
    assert float(np.mean(s["limit_factor"][0] < 1.0 - 1e-12)) == ref.limit_fraction
    if "max_current" in ref.info:
        assert abs(np.max(np.abs(s["currents"])) - ref.info["max_current"]) < 1e-9 * ref.info["max_current"]
    for got, want in ((double.e_rms, ref.e_rms), (double.e_max, ref.e_max)):
        assert f"{got:.6g}" == f"{want:.6g}"

    single = run_plan_exported(plan, short_config, "single", tmp_path / "single")
    noise = short_config.simulation.noise
    sigma = noise.angle if scenario.startswith("track2") else noise.position
    error_dev = float(np.max(np.abs(plan.shown(single.series["position"]) - ref.position)))
    current_dev = float(np.max(np.abs(single.series["currents"] - s["currents"])))
    scale = 1e6
    print(
        f"\n{controller} {scenario} single vs double: currents {current_dev:.3g} A, "
        f"position {error_dev * scale:.3g} {'µrad' if sigma == noise.angle else 'µm'}, "
        f"e_rms {single.e_rms:.6g} vs {ref.e_rms:.6g}"
    )
    assert error_dev < sigma
    assert current_dev < 0.01 * short_config.actuation.current_limit


def test_two_instances_are_independent_and_the_c_learning_law_is_eq18(short_config, tmp_path):
    plan = build_plan(short_config, "M3", "track1-none")
    ctrl = controller_from_step(short_config, plan.step.controller, plan.axes, plan.samples_per_trial)
    write_sources(ctrl, tmp_path, "double", {})
    lib = ControllerLibrary(build_shared(tmp_path), ctrl, "double")
    assert lib.state_size == state_bytes(ctrl, "double")
    assert f"MLRT_STATE_BYTES {lib.state_size}" in (tmp_path / "mlrt_controller.h").read_text()
    rng = np.random.default_rng(3)
    y0 = plan.reference[:, 0]
    n = ctrl.n_trial
    raws = y0[0] + 1e-6 * rng.standard_normal((2, n, ctrl.n_raw))
    alone = lib.instance("M3", y0, [0.0])
    first = [alone.step(k, raws[0, k], y0).currents[:] for k in range(50)]
    a, b = lib.instance("M3", y0, [0.0]), lib.instance("M3", y0, [0.0])
    errors = np.zeros(n)
    for k in range(n):  # interleaved, different readings
        out_a = a.step(k, raws[0, k], y0)
        if k < 50:
            assert out_a.currents[:] == first[k]
        errors[k] = y0[0] - out_a.measured[0]
        b.step(k, raws[1, k], y0)
    a.trial_boundary()
    want = Eq18Learning.from_config(short_config, n).update(np.zeros((1, n)), errors[None])[0]
    assert _rel(a.ilc(0), want) < 1e-12
    assert np.all(b.ilc(0) == 0.0)  # b's trial not closed yet
    assert not np.allclose(a.get_state(), b.get_state())


def test_cli_refuses_bad_output_folders_and_precisions(tmp_path):
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "keep.txt").write_text("x")
    assert main(["export", "--out", str(tmp_path / "other")]) == 2
    assert (tmp_path / "other" / "keep.txt").read_text() == "x"
    (tmp_path / "file").write_text("x")
    assert main(["export", "--out", str(tmp_path / "file")]) == 2
    assert main(["export", "--out", str(tmp_path / "new"), "--precision", "half"]) == 2
    assert main(["export", "--out", str(tmp_path / "new"), "--trial-samples", "2"]) == 2
    assert not (tmp_path / "new").exists()


def test_cli_export_builds_with_make_and_the_example_runs_a_csv(default_config, cli_export, tmp_path):
    out = cli_export
    info = json.loads((out / "export.json").read_text())
    assert info["axes"] == ["x", "y", "z", "alpha", "beta", "gamma"] and info["precision"] == "double"
    assert "mlrt_controller.fmu" in info["files"]
    # the law: PD with the configured zero-phase Q; the norm-optimal storage it would need, in bytes
    assert (
        info["learning_law"] == "pd" and info["ilc_filtering"] == default_config.ilc.filtering == "zero-phase"
    )
    header = (out / "mlrt_controller.h").read_text()
    assert "Eq. 18, zero-phase Q over the stored trial" in header
    n = info["trial_samples"]
    assert n == 2000
    assert f"{n * n * 8} bytes each for N = {n}" in header  # 32 000 000 B per operator in double
    assert f"{2 * 6 * n * n * 8} bytes for the 6 axes" in header
    assert info["norm_optimal_if_exported"]["dense_bytes_total"] == 2 * 6 * n * n * 8
    # no mutable globals: every file-scope static of the library is const data or a function
    for name in ("mlrt_generated.c", "mlrt_controller.c"):
        for line in (out / name).read_text().splitlines():
            if line.startswith("static "):
                assert line.startswith("static const") or "(" in line.split("=")[0], (name, line)
    # readings: the nominal pose with noise, 30 samples
    rng = np.random.default_rng(7)
    pose = np.zeros(6)
    pose[2] = default_config.working_range.nominal_gap
    n_raw = 10
    rows = []
    for k in range(30):
        raw = (pose[:, None] + 1e-6 * rng.standard_normal((6, n_raw))).reshape(-1)
        rows.append([k, *raw, *pose])
    header = ",".join(["k"] + [f"raw{i}" for i in range(6 * n_raw)] + [f"ref{i}" for i in range(6)])
    csv_in = tmp_path / "in.csv"
    csv_in.write_text(header + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n")
    csv_out = tmp_path / "out.csv"
    proc = subprocess.run(
        [str(out / "mlrt_example"), "4", str(csv_in), str(csv_out)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    got = np.loadtxt(csv_out, delimiter=",", skiprows=1)
    assert got.shape == (30, 10)
    # the same build through ctypes
    from mlrt_design.export.controller import exported_controller

    lib = ControllerLibrary(out / "libmlrt_controller.so", exported_controller(default_config), "double")
    inst = lib.instance("M4", np.array(rows[0][1 : 1 + 6 * n_raw]).reshape(6, n_raw)[:, -1], np.zeros(6))
    for k, r in enumerate(rows):
        o = inst.step(k, r[1 : 1 + 6 * n_raw], r[1 + 6 * n_raw :])
        np.testing.assert_array_equal(got[k, 1:9], o.currents[:])
    assert np.all(np.abs(got[:, 1:9]) <= default_config.actuation.current_limit)


def test_fmu_validates_and_reproduces_the_library_on_recorded_sensor_data(
    default_config, cli_export, circle_runs, tmp_path
):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    from mlrt_design.export.controller import exported_controller

    out = cli_export
    fmu = out / "mlrt_controller.fmu"
    assert validate_fmu(str(fmu)) == []
    # sensor data recorded from a simulated run: M4 on the circle, two trials, the C in the loop
    plan, _, run = circle_runs
    recorded = run.series
    raw, ref = recorded["raw"].T, plan.reference.T
    n = raw.shape[0]
    ctrl = exported_controller(default_config)
    axes, n_raw = ctrl.axes, ctrl.n_raw
    names = [f"raw.{a}[{j + 1}]" for a in axes for j in range(n_raw)] + [f"ref.{a}" for a in axes]
    signals = np.zeros(n, dtype=[("time", float)] + [(name, float) for name in names])
    signals["time"] = np.arange(n) * ctrl.sample_time
    for i, name in enumerate(names):
        signals[name] = raw[:, i] if i < raw.shape[1] else ref[:, i - raw.shape[1]]
    outputs = [f"currents[{i + 1}]" for i in range(ctrl.n_phases)]
    result = fmpy.simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=(n - 1) * ctrl.sample_time,
        step_size=ctrl.sample_time,
        input=signals,
        output=outputs,
        start_values={"controller": 4},
    )
    got = np.stack([result[name] for name in outputs], axis=1)
    lib = ControllerLibrary(out / "libmlrt_controller.so", ctrl, "double")  # built by make
    inst = lib.instance("M4", raw[0].reshape(len(axes), n_raw)[:, -1], np.zeros(len(axes)))
    want = np.array([inst.step(k, raw[k], ref[k]).currents[:] for k in range(n)])
    # a doStep from t_k outputs the sample-k currents at t_k + h (fmu module docstring)
    np.testing.assert_array_equal(got[1:], want[:-1])
    assert np.max(np.abs(want)) > 0.01  # the recording drives the controller


def _norm_optimal(config: Config) -> Config:
    return dataclasses.replace(config, ilc=dataclasses.replace(config.ilc, law="norm-optimal"))


@pytest.mark.parametrize("observer", [False, True])
def test_norm_optimal_update_matches_the_simulation_law(default_config, observer):
    """The generated update with W = [M_u M_e] as an input against the simulation's CG solve."""
    from mlrt_design.design.laws import get_law
    from mlrt_design.export.learning import norm_optimal_matrices

    c, n = _norm_optimal(default_config), 400
    rng = np.random.default_rng(21)
    u, e = 1e-5 * rng.standard_normal((2, n)), 1e-6 * rng.standard_normal((2, n))
    axes = ("z", "gamma")
    want = get_law("norm-optimal").trial_update(c, axes, n, observer=observer).update(u, e)
    w = norm_optimal_matrices(c, axes, n, observer=observer)
    fn = learning_update_function(c, n)
    assert fn.name_in() == ["u", "e", "w"]  # the operators are an input, not compiled-in constants
    for i in range(len(axes)):
        assert _rel(fn(u[i], e[i], w[i].T).full().ravel(), want[i]) < 1e-12


def test_norm_optimal_in_the_loop_matches_the_simulation(short_config, tmp_path):
    """M4 on the circle (six axes, 400 samples, two trials) with the norm-optimal law run by the C:
    the update spread over the second trial's samples, row k at sample k."""
    c = _norm_optimal(short_config)
    plan = build_plan(c, "M4", "circle")
    ref = run_plan(plan)
    got = run_plan_exported(plan, c, "double", tmp_path)
    s = got.series
    for name in ("position", "measured", "u_applied"):
        assert _rel(plan.shown(s[name]), getattr(ref, name)) < 1e-9, name
    for a, b in ((got.e_rms, ref.e_rms), (got.e_max, ref.e_max)):
        assert f"{a:.6g}" == f"{b:.6g}"
    # the C's update of the last trial equals the simulation's law on the C's own stored data
    from mlrt_design.design.laws import get_law

    n = plan.samples_per_trial
    lib = got.library
    assert lib.rows and (tmp_path / "mlrt_learning.bin").stat().st_size == 2 * 6 * n * 2 * n * 8
    header = (tmp_path / "mlrt_controller.h").read_text()
    import hashlib

    digest = hashlib.sha256((tmp_path / "mlrt_learning.bin").read_bytes()).hexdigest()
    assert f'MLRT_LEARNING_SHA256 "{digest}"' in header
    inst = lib.instance("M4", plan.reference[:, 0], np.zeros(6))
    rng = np.random.default_rng(5)
    raw = s["raw"][:, :n].T + 1e-7 * rng.standard_normal((n, s["raw"].shape[0]))
    errors = np.array(
        [plan.reference[:, k] - inst.step(k, raw[k], plan.reference[:, k]).measured[:] for k in range(n)]
    )
    inst.trial_boundary()
    want = (
        get_law("norm-optimal")
        .trial_update(c, plan.axes, n, observer=True)
        .update(np.zeros((6, n)), errors.T)
    )
    got_u = np.array([inst.ilc(i) for i in range(6)])
    assert _rel(got_u, want) < 1e-12
    other = lib.instance("M4", plan.reference[:, 0], np.zeros(6))  # the operators shared, the state not
    assert np.all(other.ilc(0) == 0.0)
    single = run_plan_exported(plan, c, "single", tmp_path / "single")  # float operators
    assert (tmp_path / "single" / "mlrt_learning.bin").stat().st_size == 2 * 6 * n * 2 * n * 4
    sigma = c.simulation.noise.position
    assert float(np.max(np.abs(plan.shown(single.series["position"]) - ref.position))) < sigma
    assert float(np.max(np.abs(single.series["currents"] - s["currents"]))) < 0.01 * c.actuation.current_limit


def test_norm_optimal_fmu_and_example_read_the_operators(default_config, tmp_path):
    """A short trial (20 samples, three trials): the FMU (operators in resources/) and main.c
    (operators from the file) reproduce the library, which loads them itself."""
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    from mlrt_design.export.controller import exported_controller

    c, n_trial, n = _norm_optimal(default_config), 20, 60
    out = tmp_path / "ctrl"
    info = export_controller(c, out, fmu=True, trial_samples=n_trial)
    data = info["learning_data"]
    assert data["bytes"] == (out / "mlrt_learning.bin").stat().st_size == 2 * 6 * n_trial * 2 * n_trial * 8
    assert "mlrt_learning.bin" in info["files"] and data["loops"][1] == {"controller": "M4", "observer": True}
    fmu = out / "mlrt_controller.fmu"
    assert validate_fmu(str(fmu)) == []
    proc = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    ctrl = exported_controller(c, n_trial)
    rng = np.random.default_rng(9)
    pose = np.zeros(6)
    pose[2] = c.working_range.nominal_gap
    ref = np.tile(pose, (n, 1))
    ref[:, 0] = 2e-5 * np.sin(2 * np.pi * np.arange(n) / n_trial)
    raw = np.repeat(pose, ctrl.n_raw)[None] + 1e-6 * rng.standard_normal((n, 6 * ctrl.n_raw))
    lib = ControllerLibrary(out / "libmlrt_controller.so", ctrl, "double")
    inst = lib.instance("M4", raw[0].reshape(6, ctrl.n_raw)[:, -1], np.zeros(6))  # as the FMU and main.c
    want = []
    for k in range(n):
        want.append(inst.step(k % n_trial, raw[k], ref[k]).currents[:])
        if k % n_trial == n_trial - 1:
            inst.trial_boundary()
    want = np.array(want)
    assert np.any(inst.ilc(0) != 0.0)
    names = [f"raw.{a}[{j + 1}]" for a in ctrl.axes for j in range(ctrl.n_raw)] + [
        f"ref.{a}" for a in ctrl.axes
    ]
    signals = np.zeros(n, dtype=[("time", float)] + [(name, float) for name in names])
    signals["time"] = np.arange(n) * ctrl.sample_time
    both = np.hstack([raw, ref])
    for i, name in enumerate(names):
        signals[name] = both[:, i]
    outputs = [f"currents[{i + 1}]" for i in range(ctrl.n_phases)]
    result = fmpy.simulate_fmu(
        str(fmu), start_time=0.0, stop_time=(n - 1) * ctrl.sample_time, step_size=ctrl.sample_time,
        input=signals, output=outputs, start_values={"controller": 4},
    )  # fmt: skip
    got = np.stack([result[name] for name in outputs], axis=1)
    np.testing.assert_array_equal(got[1:], want[:-1])
    header = ",".join(["k"] + [f"raw{i}" for i in range(6 * ctrl.n_raw)] + [f"ref{i}" for i in range(6)])
    rows = [[k % n_trial, *raw[k], *ref[k]] for k in range(n)]
    (tmp_path / "in.csv").write_text(
        header + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n"
    )
    proc = subprocess.run(
        [str(out / "mlrt_example"), "4", str(tmp_path / "in.csv"), str(tmp_path / "out.csv")],
        capture_output=True, text=True, cwd=out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)[:, 1:9], want)
