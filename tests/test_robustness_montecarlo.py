"""Monte-Carlo tolerance analysis: the nominal controller on built tables, Γ by superposition,
identical rows on any executor, the command line's outputs and exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.design import run_checks
from mlrt_design.design.loops import loop_gain, loop_parts
from mlrt_design.design.margins import frequency_grid, phase_margin_fast
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import Imperfections, wrench_matrix_function
from mlrt_design.magnetics.conditioning import evaluate_gamma
from mlrt_design.magnetics.geometry import ideal_polarization_local
from mlrt_design.robustness import run_montecarlo
from mlrt_design.robustness.conditions import axis_conditions
from mlrt_design.robustness.montecarlo import MonteCarloPlan, montecarlo_task, nominal_model
from mlrt_design.robustness.table import draw_table
from mlrt_design.study import LocalExecutor, Sample, SerialExecutor, StudyStore


@pytest.fixture(scope="module")
def model():
    return nominal_model(Config())


# --- the design conditions of one table --------------------------------------------------


def test_nominal_table_reproduces_the_design_check(default_config):
    """θ_true = θ, no latency: the same loops as `run_checks` (nominal gains and observer).

    Tolerances: the sampled phase margin is located on a 400-point grid here and by
    python-control's spline there (agree to 0.05°); the ILC ∞-norm on 600 points here and on
    3000 refined there (this one can only be lower, by at most 1e-4 at the flat peak); the
    lifted norm by ARPACK at tol 1e-6 here and 1e-8 there."""
    report = {c.name: c.value for c in run_checks(default_config).checks}
    for axis in ("z", "alpha"):
        c = axis_conditions(default_config, axis, theta_scale=1.0, extra_lag=0.0)
        assert c["pid_pm"] == pytest.approx(report[f"{axis}.pid.sampled.phase_margin"], abs=0.05)
        assert c["pid_pole"] == pytest.approx(report[f"{axis}.pid.sampled_stable"], rel=1e-9)
        assert c["dob_pole"] == pytest.approx(report[f"{axis}.dob.sampled_stable"], rel=1e-9)
        ref = report[f"{axis}.ilc.sampled_with_dob.convergence_norm"]
        assert ref - 1e-4 <= c["ilc_norm_dob"] <= ref + 1e-9
        assert c["ilc_lifted"] == pytest.approx(report[f"{axis}.ilc.lifted_norm"], abs=1e-5)


def test_the_controller_stays_the_nominal_one_when_theta_changes(default_config):
    """With θ·s the sampled plant is the nominal one over s, so with the gains unchanged the
    loop gain is L/s: its phase margin must be that of L/s, not the tuned 63° again (which a
    controller re-tuned for the true θ would give)."""
    s = 1.6
    c = axis_conditions(default_config, "z", theta_scale=s, extra_lag=0.0, lifted=False)
    nominal = loop_gain(loop_parts(default_config, "z", sampled=True))
    pm, _ = phase_margin_fast(nominal * (1.0 / s), frequency_grid(nominal.dt, n=400))
    pm1 = axis_conditions(default_config, "z", theta_scale=1.0, extra_lag=0.0, lifted=False)["pid_pm"]
    assert c["pid_pm"] == pytest.approx(pm, abs=1e-6)
    assert abs(c["pid_pm"] - pm1) > 1.0


def test_latency_is_a_lag_in_the_sampled_loop(default_config):
    """Extra latency τ lowers the phase margin by ω_c·τ to first order (a pure delay)."""
    base = axis_conditions(default_config, "z", theta_scale=1.0, extra_lag=0.0, lifted=False)
    tau = 1e-4
    late = axis_conditions(default_config, "z", theta_scale=1.0, extra_lag=tau, lifted=False)
    report = run_checks(default_config)
    wc = 2 * np.pi * report.axes["z"].pid.sampled.crossover_hz
    # the crossover itself moves a little with the lag: 10 % of the drop
    assert base["pid_pm"] - late["pid_pm"] == pytest.approx(np.degrees(wc * tau), rel=0.1)


# --- Γ of a built table by superposition --------------------------------------------------


def test_basis_gamma_of_the_ideal_ring_is_the_model(model):
    """No errors: the superposition gives Γ_model (to the field fits' 2e-4 pruning tolerance)."""
    g = model.basis.gamma(None, ideal_polarization_local(model.config))
    assert np.max(np.abs(g - model.gamma_model)) <= 2e-4 * np.max(np.abs(model.gamma_model))


def test_basis_gamma_is_linear_in_the_turns(model):
    """Every coil 1 % more turns: every column of Γ exactly 1 % larger (Γ is linear in the turns)."""
    config = model.config
    imp = Imperfections.none(config)
    more = Imperfections(imp.remanence_factor, imp.polarization_tilt, (0.01 * config.coils.turns,) * 24)
    local = ideal_polarization_local(config)
    assert np.allclose(
        model.basis.gamma(more, local), 1.01 * model.basis.gamma(imp, local), rtol=1e-12, atol=0
    )


def test_basis_gamma_follows_an_air_gap_offset(model):
    """The Taylor step in z against the model Γ at the raised poses: the remainder (k·Δ)³/6 with
    k ≈ 0.2 mm⁻¹ and Δ = 0.3 mm is ~4e-5, plus the 2e-4 fit difference of the ideal ring."""
    dz = 3e-4
    g = model.basis.gamma(None, ideal_polarization_local(model.config), (0.0, 0.0, dz))
    ref = evaluate_gamma(wrench_matrix_function(model.config), model.poses + np.r_[0, 0, dz, 0, 0, 0])
    assert np.max(np.abs(g - ref)) <= 3e-4 * np.max(np.abs(ref))


def test_basis_gamma_agrees_with_the_field_model_of_an_imperfect_table(model):
    """An imperfect ring, turn errors and displaced coils: the superposition against the quadrature
    Γ of that table's own fitted field model (`wrench_matrix_function`). That model drops terms
    below PERTURBATION_TOLERANCE = 3e-4 of max|B| per term and fits the rest locally at low
    degree, so they agree to ~1e-3 of max|Γ|, while the errors themselves move Γ by ~1.5 %."""
    config = model.config
    rng = np.random.default_rng(7)
    imp = Imperfections.sample(
        config, rng, remanence=0.01, polarization_angle=np.radians(1.0), turns=0.5, position=5e-5
    )
    g = model.basis.gamma(imp, ideal_polarization_local(config), (0.0, 0.0, 1e-4))
    fn = wrench_matrix_function.__wrapped__(config, imp)
    ref = evaluate_gamma(fn, model.poses + np.r_[0, 0, 1e-4, 0, 0, 0])
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(g - ref)) <= 1e-3 * scale
    assert np.max(np.abs(ref - model.gamma_model)) > 5e-3 * scale  # the errors are resolved


def test_coil_offsets_are_drawn_last_and_keep_the_other_draws(default_config):
    a = Imperfections.sample(default_config, np.random.default_rng(3), remanence=0.01, turns=0.5)
    b = Imperfections.sample(
        default_config, np.random.default_rng(3), remanence=0.01, turns=0.5, position=1e-4
    )
    assert a.coil_offset is None and len(b.coil_offset) == 24
    assert a.remanence_factor == b.remanence_factor and a.turns == b.turns


def test_a_sample_row_is_a_function_of_its_index(model):
    plan = MonteCarloPlan(model, lifted=False)
    one, again, other = (montecarlo_task(plan, Sample(i, 5)) for i in (3, 3, 4))
    assert one == again and one != other
    assert one["passed"] == all(v for k, v in one.items() if k.startswith("pass."))
    assert set(draw_table(model.config, Sample(3, 5).rng).values()) <= set(one)


# --- studies: identical rows on any executor ---------------------------------------------


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("mc") / "serial"
    result = run_montecarlo(Config(), 6, out=out, chunk_size=2, lifted=False, executor=SerialExecutor())
    return result


def test_two_local_workers_give_the_serial_table(tmp_path, serial):
    result = run_montecarlo(
        Config(), 6, out=tmp_path / "pool", chunk_size=2, lifted=False, executor=LocalExecutor(2)
    )
    assert result.table().equals(serial.table())


def test_a_dask_cluster_gives_the_serial_table(tmp_path, serial, cluster):
    from mlrt_design.study import DaskExecutor

    result = run_montecarlo(
        Config(),
        6,
        out=tmp_path / "dask",
        chunk_size=2,
        lifted=False,
        executor=DaskExecutor(cluster.scheduler_address),
    )
    assert result.table().equals(serial.table())


def test_summary_holds_yield_quantiles_worst_and_limits(serial):
    s = json.loads((serial.out / "summary.json").read_text())
    assert (
        s["samples"] == 6 and 0.0 <= s["yield"]["low"] <= s["yield"]["fraction"] <= s["yield"]["high"] <= 1.0
    )
    q = s["metrics"]["m.levitation_current"]["quantiles"]
    column = serial.table(["m.levitation_current"]).column("m.levitation_current").to_numpy()
    assert q["0"] == pytest.approx(column.min()) and q["1"] == pytest.approx(column.max())
    # the worst current is the largest; its index reproduces it
    worst = s["worst"]["m.levitation_current"][0]
    assert worst["value"] == pytest.approx(column.max())
    assert s["limits"]["levitation_current"]["limit"] == Config().actuation.current_limit


def test_resume_finishes_a_study_without_recomputing(tmp_path, serial):
    import shutil

    out = tmp_path / "resumed"
    shutil.copytree(serial.out, out)
    store = StudyStore(out)
    kept = store.chunk_path(0).stat().st_mtime_ns
    store.chunk_path(1).unlink()
    assert main(["montecarlo", "--resume", str(out), "--workers", "1", "--quiet", "--min-yield", "0"]) == 0
    assert store.chunk_path(0).stat().st_mtime_ns == kept
    assert StudyStore(out).read_table().equals(serial.table())


# --- the command line --------------------------------------------------------------------


def test_command_line_failing_tolerances_exit_1_and_name_the_driver(tmp_path, capsys):
    """Inertia errors of 20 % (1σ) push the rotations' plant gain beyond the ILC family's ±30 %
    in some tables: the yield falls below 1 (exit 1 at --min-yield 1), and the ranking of the
    failing α check puts the error of I_x first (the only input that enters α's θ, besides the
    small Γ gain error)."""
    cfg = tmp_path / "wide.toml"
    cfg.write_text("[tolerances]\ninertia = 0.2\n")
    out = tmp_path / "wide"
    code = main(
        [
            "montecarlo",
            "--config",
            str(cfg),
            "-n",
            "40",
            "--chunk-size",
            "10",
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-lifted",
            "--quiet",
            "--min-yield",
            "1",
            "--csv",
        ]
    )
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["yield"]["fraction"] < 1.0
    ranking = s["sensitivity"]["pass.alpha.gain_error"]["ranking"]
    assert ranking[0]["input"] == "tol.inertia_x" and abs(ranking[0]["rho"]) > 0.5
    assert (out / "figures" / "distributions.png").stat().st_size > 0
    assert (out / "figures" / "sensitivity.png").stat().st_size > 0
    assert (out / "rows.csv").read_text().count("\n") == 41
    assert "below --min-yield" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--min-yield", "1.5"], "--min-yield"),
        (["--experiments", "track9"], "experiments"),
        (["--controllers", "M7", "--experiments", "circle"], "controllers"),
        (["-n", "0"], "`n`"),
    ],
)
def test_command_line_bad_input_is_exit_2(tmp_path, capsys, argv, message):
    assert main(["montecarlo", "--out", str(tmp_path / "x"), "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_bad_tolerances_are_a_config_error():
    with pytest.raises(MlrtInputError, match="tolerances.remanence"):
        Config.from_dict({"tolerances": {"remanence": -0.1}})


def test_result_shows_itself(serial):
    html = serial._repr_html_()
    assert "yield" in html and "6 built tables" in html
    frame = serial.to_pandas()
    assert len(frame) == 6 and "tol.gap_offset" in frame.columns


def test_markov_parameters_by_doubling_are_the_impulse_response(default_config):
    """`design.markov_parameters` (doubling) against the definition h[k] = C·A^(k−1)·B, one
    matrix-vector product per step: the two orders of the products agree to rounding."""
    from mlrt_design.design import closed_loop, markov_parameters

    closed = closed_loop(loop_parts(default_config, "z", sampled=True, observer=True, theta_scale=1.2))
    h = np.empty(2000)
    h[0], x = closed.D[0, 0], closed.B[:, 0]
    for k in range(1, 2000):
        h[k], x = closed.C[0] @ x, closed.A @ x
    assert np.allclose(markov_parameters(closed, 2000), h, rtol=0, atol=1e-12 * np.max(np.abs(h)))


@pytest.mark.parametrize("scale", [0.7, 1.3])
def test_warm_started_lanczos_gives_the_arpack_lifted_norm(default_config, model, scale):
    """The warm-started bidiagonalisation against ARPACK (the design check's solver, tol 1e-10)
    on tables 30 % off the nominal θ, the edge of the ILC family: agree to 1e-8."""
    from mlrt_design.design.loops import closed_loop
    from mlrt_design.robustness.conditions import lifted_norm_from, markov_parameters

    h = markov_parameters(closed_loop(loop_parts(default_config, "z", sampled=True, theta_scale=scale)), 2000)
    reference, _ = lifted_norm_from(default_config, h)
    fast, _ = lifted_norm_from(default_config, h, model.lifted_start[2000])
    assert fast == pytest.approx(reference, abs=1e-8)


def test_command_line_unreachable_scheduler_is_exit_2_within_its_timeout(tmp_path, capsys):
    """With --connect-timeout 2 the answer comes within the 2 s and the client's start (the default
    10 s is test_study_engine's)."""
    import time

    start = time.perf_counter()
    code = main(
        ["montecarlo", "-n", "2", "--out", str(tmp_path / "x"), "--quiet", "--scheduler", "tcp://127.0.0.1:9"]
        + ["--connect-timeout", "2"]
    )
    assert code == 2 and time.perf_counter() - start < 7.0
    err = capsys.readouterr().err
    assert "scheduler" in err.lower() and "no answer within 2 s" in err


def test_experiments_run_on_the_sample_table(tmp_path):
    """With every tolerance 0 the built table is the design model (Γ_true = Γ_model, nominal
    mass properties, nominal noise): the sample's e_RMS must be that of the same run on a
    `SimulatedTable` made of the model itself (same seeded noise; Γ through the VM instead of C
    agrees to rounding, so 1e-9 relative)."""
    from mlrt_design.sim import build_plan, run_plan
    from mlrt_design.sim.truth import SimulatedTable

    zero = {
        k: 0.0
        for k in (
            "remanence",
            "polarization_angle",
            "turns",
            "coil_position",
            "mass",
            "inertia",
            "gap_offset",
            "sensor_noise",
            "latency_max",
        )
    }
    config = Config().replace(tolerances=zero)
    plan = MonteCarloPlan(nominal_model(config), ("track1-none",), ("M4",), lifted=False)
    row = montecarlo_task(plan, Sample(0, 1))
    m = config.mass
    gm = wrench_matrix_function(config)
    table = SimulatedTable(m.mass, (m.inertia_x, m.inertia_y, m.inertia_z), gm, gm, None)
    ref = run_plan(build_plan(config, "M4", "track1-none", table=table))
    assert row["pass.M4.track1-none.converged"]
    assert row["m.M4.track1-none.e_rms"] == pytest.approx(ref.e_rms, rel=1e-9)
    assert row["m.M4.track1-none.e_max"] == pytest.approx(ref.e_max, rel=1e-9)
