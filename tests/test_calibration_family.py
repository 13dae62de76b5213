"""The calibration's larger family: the trial-synchronous force, the x–y force-map error, the
per-axis D̂ filters and the data set's learning-gain scale; cells of any controller in the fit; the information criteria.

The recovery tests follow tests/test_calibration.py: "measured" cells are simulated on a table
with known values of the new terms and another `simulation.seed` (another realisation of the
noise and of the drawn force-map errors, which the fit cannot reproduce sample by sample), and the
fit must find the known values inside its own 95 % intervals. Runs are short (few trials) so the
file stays cheap.
"""

import math

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.config.dataset import dataset_config
from mlrt_design.errors import ConfigError
from mlrt_design.sim.plan import build_plan
from mlrt_design.sim.scenarios import TRACK_OMEGA, get_scenario, periodic_force

ZERO = {"force_1": 0.0, "force_2": 0.0, "torque_1": 0.0, "torque_2": 0.0}


def _periodic(**amplitudes) -> Config:
    return Config().replace(simulation={"n_trials": 2, "periodic": {**ZERO, **amplitudes}})


# -- the trial-synchronous force --------------------------------------------------------------
def test_periodic_force_is_the_chebyshev_series_of_the_position():
    # T_1(sin ωt) = sin ωt and T_2(sin ωt) = −cos 2ωt (cos 2x = 1 − 2 sin² x): the closed form of
    # the same series written with the harmonics' own phases
    config = _periodic(force_1=0.3, force_2=-0.2, torque_1=0.01, torque_2=0.02)
    t = np.linspace(0.0, 4.0, 4001)
    w = TRACK_OMEGA
    z = periodic_force(get_scenario("track1-none"), t, config)
    g = periodic_force(get_scenario("track2-step"), t, config)
    np.testing.assert_allclose(z, 0.3 * np.sin(w * t) + 0.2 * np.cos(2 * w * t), atol=1e-14)
    np.testing.assert_allclose(g, 0.01 * np.sin(w * t) - 0.02 * np.cos(2 * w * t), atol=1e-14)
    # one trial is one period: the force repeats trial by trial (the part learning can remove)
    n = int(round(2.0 / (t[1] - t[0])))
    np.testing.assert_allclose(z[:n], z[n : 2 * n], atol=1e-12)
    assert not periodic_force(get_scenario("circle"), t, config).any()


def test_periodic_force_reaches_the_held_input_and_nothing_else():
    plain = build_plan(Config().replace(simulation={"n_trials": 2}), "M1", "track1-step")
    config = _periodic(force_1=0.3, force_2=0.1)
    plan = build_plan(config, "M1", "track1-step")
    np.testing.assert_array_equal(plan.held - plain.held, periodic_force(plan.scenario, plan.time, config))
    np.testing.assert_array_equal(plan.noise, plain.noise)
    np.testing.assert_array_equal(plan.foam, plain.foam)
    # a runtime signal: the loop's signals and its step function (hence the compiled C, cached
    # by its source) are the same for every amplitude
    other = build_plan(_periodic(force_1=-1.0), "M1", "track1-step")
    assert other.step.signals == plain.step.signals
    assert other.step.function.serialize() == plain.step.function.serialize()


def test_default_periodic_force_leaves_the_run_bit_identical():
    explicit = Config().replace(simulation={"n_trials": 2, "periodic": ZERO})
    a = build_plan(Config().replace(simulation={"n_trials": 2}), "M1", "track2-step")
    b = build_plan(explicit, "M1", "track2-step")
    assert a.held.tobytes() == b.held.tobytes()


# -- the x–y force-map error ---------------------------------------------------------------
LATERAL_ZERO = {"radial": 0.0, "anisotropic": 0.0, "shear": 0.0, "rotational": 0.0}


def _lateral(**parts) -> Config:
    return Config().replace(simulation={"circle_trials": 2, "lateral": {**LATERAL_ZERO, **parts}})


def test_lateral_force_map_is_split_into_its_parts():
    from mlrt_design.config.simulation import LateralForceMap

    # K = [[r + a, s − t], [s + t, r − a]]: radial, anisotropic, shear, rotational
    k = LateralForceMap(radial=100.0, anisotropic=20.0, shear=-7.0, rotational=3.0).matrix
    assert k == (120.0, -10.0, -4.0, 80.0)
    kxx, kxy, kyx, kyy = k
    assert (kxx + kyy) / 2 == 100.0 and (kxx - kyy) / 2 == 20.0
    assert (kxy + kyx) / 2 == -7.0 and (kyx - kxy) / 2 == 3.0


def test_lateral_force_map_is_a_runtime_signal_that_pushes_the_circle_outwards():
    """Positive k_r pushes the mover away from the centre: the circle's mean radius grows (the loop
    at 2.5 Hz is stiff, in phase with the force), negative k_r pulls it in. The default is the
    run without the term, bit for bit, and every K runs the same compiled loop."""
    plain = build_plan(Config().replace(simulation={"circle_trials": 2}), "M1", "circle")
    out, inward = (
        build_plan(_lateral(radial=2000.0), "M1", "circle"),
        build_plan(_lateral(radial=-2000.0), "M1", "circle"),
    )
    assert out.step.function.serialize() == plain.step.function.serialize()
    assert out.trial_function is plain.trial_function
    np.testing.assert_array_equal(out.switches["lateral_stiffness"][:, 0], [2000.0, 0.0, 0.0, 2000.0])

    from mlrt_design.sim import run_plan

    def mean_radius_error(plan):
        r = run_plan(plan)
        n = r.samples_per_trial
        return float(np.mean(np.hypot(r.position[0][-n:], r.position[1][-n:]))) - 0.6e-3, r

    base_dr, base = mean_radius_error(plain)
    explicit = run_plan(build_plan(_lateral(), "M1", "circle"))
    assert explicit.e_rms == base.e_rms and np.array_equal(explicit.position, base.position)
    out_dr, _ = mean_radius_error(out)
    in_dr, _ = mean_radius_error(inward)
    # 2000 N/m at 0.6 mm is 1.2 N; the lateral loop's stiffness at 2.5 Hz, m·(2π·21 Hz)² ≈ 4e4 N/m
    # for 2.5 kg, moves the radius by ~30 µm
    assert out_dr - base_dr > 15e-6 and base_dr - in_dr > 15e-6


@pytest.mark.parametrize(
    "section, key, value",
    [
        ("simulation", "periodic", {"force_1": 6.0}),
        ("simulation", "periodic", {"torque_2": -0.6}),
        ("simulation", "periodic", {"force_2": math.nan}),
        ("simulation", "lateral", {"radial": 6000.0}),
        ("simulation", "lateral", {"rotational": math.inf}),
        ("dataset", "observer_lowpass_hz_z", 600.0),
        ("dataset", "observer_lowpass_hz_gamma", -1.0),
        ("dataset", "learning_gain_scale", 0.0),
        ("dataset", "learning_gain_scale", 1000.0),
    ],
)
def test_new_keys_are_validated(section, key, value):
    name = key if not isinstance(value, dict) else f"{key}.{next(iter(value))}"
    with pytest.raises(ConfigError, match=rf"`{section}\.{name}`"):
        Config().replace(**{section: {key: value}})


# -- the data set's controller: per-axis D̂ filter, learning-gain scale ---------------------------
def test_dataset_config_applies_the_axis_filter_and_the_gain_scale():
    config = Config().replace(
        dataset={"observer_lowpass_hz": 80.0, "observer_lowpass_hz_gamma": 150.0, "learning_gain_scale": 4.0}
    )
    z, g, xy = (dataset_config(config, a) for a in ("z", "gamma", "xy"))
    assert (z.observer.lowpass_hz, g.observer.lowpass_hz, xy.observer.lowpass_hz) == (80.0, 150.0, 80.0)
    for c in (z, g, xy):
        assert c.ilc.k_p == pytest.approx(4.0 * Config().ilc.k_p, rel=1e-15)
        assert c.ilc.k_d == pytest.approx(4.0 * Config().ilc.k_d, rel=1e-15)
        assert c.pid == config.pid
        # folded in: applying the assumptions again changes nothing (the scale is not squared)
        assert dataset_config(c, "gamma") == c
    # the configured design is untouched, and the default data set is the configured controller
    assert config.observer == Config().observer and config.ilc == Config().ilc
    assert dataset_config(Config(), "z") is not None
    assert dataset_config(Config()) == Config()


def test_dataset_config_refuses_what_it_cannot_apply():
    per_axis = Config().replace(dataset={"observer_lowpass_hz_z": 50.0})
    with pytest.raises(ConfigError, match="`axis`"):
        dataset_config(per_axis)
    other_law = Config().replace(ilc={"law": "norm-optimal"}, dataset={"learning_gain_scale": 2.0})
    with pytest.raises(ConfigError, match="`dataset.learning_gain_scale`"):
        dataset_config(other_law, "z")


# -- recovery of known terms, and the criterion against a model without them ------------------
from mlrt_design.calibration import calibrate  # noqa: E402
from mlrt_design.calibration.parameters import apply_parameters  # noqa: E402
from mlrt_design.calibration.problem import cell_value, simulate_cells  # noqa: E402
from mlrt_design.measured.indices import MeasuredIndex, MeasuredIndices  # noqa: E402

#: another realisation than Config()'s seed 20220611 (noise, vibration, drawn force-map errors)
OTHER_SEED = 12345


def synthetic(config: Config, cells) -> MeasuredIndices:
    """Cells (controller, scenario, index[, trial]) simulated on `config`, 1 % stated uncertainty."""
    cells = [(*c, None) if len(c) == 3 else c for c in cells]
    runs = simulate_cells(config, tuple(dict.fromkeys((c, s) for c, s, _, _ in cells)))
    rows = []
    for controller, scenario, index, trial in cells:
        unit = get_scenario(scenario).unit
        value = cell_value(
            runs[(controller, scenario)], MeasuredIndex(controller, scenario, index, 1.0, unit, trial)
        )
        assert value is not None and value > 0, (controller, scenario, index, trial)
        rows.append(MeasuredIndex(controller, scenario, index, value, unit, trial, uncertainty=0.01 * value))
    return MeasuredIndices(tuple(rows), "synthetic truth")


def _recovered(result, truth):
    for name, true_value in truth.items():
        e = result.estimate(name)
        # the fit's own 95 % interval (Gauss–Newton, Student's t) covers the truth; no tolerance added
        assert e.low <= true_value <= e.high, (name, true_value, e.value, e.low, e.high)
        assert e.reached and e.pinned, e


def _rejected(with_term, without_term):
    # same cells: the criteria compare; a difference above 2 in AIC is a clear preference
    assert with_term.criteria["cells"] == without_term.criteria["cells"]
    assert without_term.criteria["aic"] - with_term.criteria["aic"] > 2.0, (
        with_term.criteria,
        without_term.criteria,
    )
    assert without_term.criteria["bic"] > with_term.criteria["bic"]


#: periodic test: 2 µm of sensor noise and a 0.3 N force quadratic in z − z_c (T_2, at 1 Hz). M1
#: sees both; M2's observer rejects the input-side force but not the noise (the sensor is
#: measurement side), so the two are told apart; noise alone cannot give M1's error without M2's.
PERIODIC_TRUTH = {"noise_position": 2e-6, "periodic_force_2": 0.3}
PERIODIC_CELLS = (
    ("M1", "track1-none", "e_rms"),
    ("M1", "track1-none", "e_max"),
    ("M1", "track1-complex", "e_rms"),
    ("M2", "track1-none", "e_rms"),
    ("M2", "track1-none", "e_max"),
)


def test_trial_synchronous_force_is_recovered_and_noise_alone_is_rejected():
    base = Config().replace(simulation={"n_trials": 2})
    truth = apply_parameters(base.replace(simulation={"seed": OTHER_SEED}), PERIODIC_TRUTH)
    measured = synthetic(truth, PERIODIC_CELLS)
    with_term = calibrate(base, measured, parameters=tuple(PERIODIC_TRUTH), starts=1, screen=4)
    _recovered(with_term, PERIODIC_TRUTH)
    without_term = calibrate(base, measured, parameters=("noise_position",), starts=1, screen=2)
    _rejected(with_term, without_term)
    # the term's own screen in the fit says the same
    test = next(t for t in with_term.terms if t["name"] == "periodic_force_2")
    assert test["earns_its_place"] and test["delta_aic"] > 2.0


#: x–y force-map test: 2 µm of sensor noise and an anisotropic force-map error on the circle (a
#: radial force of 1.5 N at twice the trial frequency). M1 sees both; M2's observers reject the
#: input-side force and not the noise, so the force is told from the noise; the M1 Track1 cells
#: pin the noise (on the circle it is a small part of the contour error). The radial part is not
#: fitted here: on one circle's e_RMS and e_M its column is nearly parallel to the anisotropic
#: one's (both raise e_M about as much as e_RMS); fitted together to a truth with k_r = 1000 N/m,
#: k_r's interval covered the truth but more than half its range (not pinned).
LATERAL_TRUTH = {"noise_position": 2e-6, "lateral_anisotropic": 2500.0}
LATERAL_CELLS = (
    ("M1", "track1-none", "e_rms"),
    ("M1", "track1-none", "e_max"),
    ("M1", "circle", "e_rms"),
    ("M1", "circle", "e_max"),
    ("M2", "circle", "e_rms"),
    ("M2", "circle", "e_max"),
)


def test_xy_force_map_error_is_recovered_and_noise_alone_is_rejected():
    base = Config().replace(simulation={"n_trials": 2, "circle_trials": 2})
    truth = apply_parameters(base.replace(simulation={"seed": OTHER_SEED}), LATERAL_TRUTH)
    measured = synthetic(truth, LATERAL_CELLS)
    with_term = calibrate(base, measured, parameters=tuple(LATERAL_TRUTH), starts=1, screen=4)
    _recovered(with_term, LATERAL_TRUTH)
    without_term = calibrate(base, measured, parameters=("noise_position",), starts=1, screen=2)
    _rejected(with_term, without_term)


#: per-axis observer test: the data set's z observer filtered at 20 Hz, its γ observer at 60 Hz
#: (where the step response depends on the filter: from 160 to 320 Hz the peak moves by only
#: ~10 %, so a faster truth would not be pinned). M2's step response on each axis sees only that
#: axis's filter; one shared filter cannot give both axes'. Short runs: one trial, the step moved
#: to 0.8–1.4 s within it (its peak and the trial's e_RMS are two cells of one run). Every filter
#: value runs the same compiled loop (the observer's matrices are a run's input).
OBSERVER_TRUTH = {"observer_lowpass_z": 20.0, "observer_lowpass_gamma": 60.0}
OBSERVER_CELLS = (
    ("M2", "track1-step", "e_max_all"),
    ("M2", "track1-step", "e_rms"),
    ("M2", "track2-step", "e_max_all"),
    ("M2", "track2-step", "e_rms"),
)
STEP_EARLY = {**Config().to_dict()["simulation"]["step"], "start": 0.8, "end": 1.4}


def test_per_axis_observer_is_recovered_and_a_shared_one_is_rejected():
    base = Config().replace(simulation={"n_trials": 1, "step": STEP_EARLY})
    truth = apply_parameters(base.replace(simulation={"seed": OTHER_SEED}), OBSERVER_TRUTH)
    measured = synthetic(truth, OBSERVER_CELLS)
    with_term = calibrate(base, measured, parameters=tuple(OBSERVER_TRUTH), starts=1, screen=2)
    _recovered(with_term, OBSERVER_TRUTH)
    # each filter is pinned by its own axis's cells only
    reach = {i["name"]: i["reached_by"] for i in with_term.identifiability}
    assert reach["observer_lowpass_z"] == ["M2 track1-step"]
    assert reach["observer_lowpass_gamma"] == ["M2 track2-step"]
    cal = with_term.calibrated_config
    assert cal.observer == Config().observer  # the configured design is untouched
    without_term = calibrate(base, measured, parameters=("observer_lowpass",), starts=1, screen=2)
    _rejected(with_term, without_term)


#: learning-gain test: the data set's M3 learned 6× faster than the configured G_ILC (k_ip = 0.05:
#: 5 % per trial) from a known repeatable error (a 0.3 N force proportional to z − z_c, set in
#: both tables, not fitted), with 1 µm of sensor noise. The per-trial e_RMS of M3 falls at the
#: learning rate; M1 (no learning) pins the noise.
LEARNING_TRUTH = {"noise_position": 1e-6, "learning_gain_scale": 6.0}
LEARNING_CELLS = (
    ("M1", "track1-none", "e_rms"),
    ("M1", "track1-none", "e_max"),
    ("M3", "track1-none", "e_rms", 2),
    ("M3", "track1-none", "e_rms", 3),
    ("M3", "track1-none", "e_rms"),
)


def test_learning_gain_scale_is_recovered_and_the_configured_law_is_rejected():
    base = Config().replace(simulation={"n_trials": 4, "periodic": {**ZERO, "force_1": 0.3}})
    truth = apply_parameters(base.replace(simulation={"seed": OTHER_SEED}), LEARNING_TRUTH)
    measured = synthetic(truth, LEARNING_CELLS)
    with_term = calibrate(base, measured, parameters=tuple(LEARNING_TRUTH), starts=1, screen=2)
    _recovered(with_term, LEARNING_TRUTH)
    # an assumption about the data set's controller: the configured learning law is unchanged
    assert with_term.calibrated_config.ilc == Config().ilc
    assert (
        with_term.calibrated_config.dataset.learning_gain_scale
        == with_term.estimate("learning_gain_scale").value
    )
    without_term = calibrate(base, measured, parameters=("noise_position",), starts=1, screen=2)
    _rejected(with_term, without_term)


def test_learning_gain_scale_without_a_learning_cell_is_not_identified():
    # M3's cell held out: only M1 is fitted, and no M1 cell reaches the learning law (M1 does
    # not learn), so the scale is reported "not identified", left as configured, never fitted
    base = Config().replace(simulation={"n_trials": 2})
    measured = synthetic(
        apply_parameters(base, {"noise_position": 2e-6}),
        (("M1", "track1-none", "e_rms"), ("M3", "track1-none", "e_rms")),
    )
    result = calibrate(
        base,
        measured,
        parameters=("noise_position", "learning_gain_scale"),
        holdout=("M3",),
        starts=1,
        screen=0,
    )
    assert result.unreached == ("learning_gain_scale",)
    status = {i["name"]: i for i in result.identifiability}
    assert status["learning_gain_scale"]["status"] == "not identified"
    assert status["learning_gain_scale"]["reached_by"] == []
    assert "M3 or M4" in status["learning_gain_scale"]["note"]
    assert status["noise_position"]["status"] == "pinned down"
    assert result.calibrated_config.dataset.learning_gain_scale == 1.0
    header = "\n".join(line for line in result.to_toml().splitlines() if line.startswith("# "))
    assert "not identified" in header.lower() and "dataset.learning_gain_scale" in header
    from mlrt_design.cli.calibrate_cmd import format_result

    assert "learning_gain_scale: not identified" in format_result(result)
    # the held-out M3 cell is still predicted
    held = [r for r in result.cells() if r["used"] == "held out"]
    assert [r["controller"] for r in held] == ["M3"] and held[0]["calibrated"] > 0


def test_diagnosis_names_the_missing_term():
    from mlrt_design.calibration.result import diagnosis

    # a repeatable error on Track1 the fit had no periodic term for: it says which to fit
    text = diagnosis("M1", "track1-none", 0.4, 1.6, ("noise_position",))
    assert "fit periodic_force_1, periodic_force_2" in text and "repeats every trial" in text
    assert "first two harmonics are not enough" in diagnosis(
        "M1", "track2-none", 0.4, None, ("periodic_torque_1", "periodic_torque_2")
    )
    # the γ step peak of M4 with only the shared D̂ filter fitted: the per-axis one
    assert "fit observer_lowpass_gamma" in diagnosis("M4", "track2-step", 0.55, None, ("observer_lowpass",))
    # a learning controller's cell: the learning law first
    assert "fit learning_gain_scale" in diagnosis("M3", "track1-none", 2.0, None, ("noise_position",))
    # the circle: the x–y force-map error when it was not fitted, and beyond it when it was
    assert "fit lateral_radial, lateral_anisotropic" in diagnosis(
        "M1", "circle", 0.2, 1.62, ("noise_position",)
    )
    assert "a rotational part or higher harmonics" in diagnosis(
        "M1", "circle", 0.2, 1.62, ("lateral_radial", "lateral_anisotropic")
    )


def test_a_parameter_that_barely_moves_any_cell_is_not_pinned_down():
    # pinv's cut-off is relative to the largest singular value: a column 1e-7 of the others
    # (a tiny periodic torque that moves no cell) once came out with zero variance, "pinned".
    # A synthetic Jacobian, no simulation: the intervals follow from J alone.
    from mlrt_design.calibration.fit import _estimates
    from mlrt_design.calibration.problem import CalibrationProblem

    cells = tuple(
        MeasuredIndex("M1", s, i, 1e-3, "rad")
        for s in ("track2-none", "track2-complex")
        for i in ("e_rms", "e_max")
    )
    problem = CalibrationProblem(
        Config(),
        MeasuredIndices(cells * 3, "synthetic"),
        ("noise_angle", "vibration_torque", "periodic_torque_2"),
    )
    rng = np.random.default_rng(0)
    jac = rng.standard_normal((len(problem.fitted), 3)) * 30.0
    jac[:, 2] *= 1e-7
    x = np.array([np.mean(b) for b in zip(*problem.bounds, strict=True)])
    estimates, *_ = _estimates(problem, x, jac, np.zeros(len(problem.fitted)))
    assert [e.pinned for e in estimates] == [True, True, False]


def test_as_measured_runs_use_the_axis_filter():
    from mlrt_design.sim import simulate

    base = Config().replace(simulation={"n_trials": 1, "step": STEP_EARLY})
    config = base.replace(dataset={"observer_lowpass_hz_gamma": 30.0})
    measured = simulate(config, "M2", "track2-step", as_measured=True)
    direct = simulate(base.replace(observer={"lowpass_hz": 30.0}), "M2", "track2-step", as_measured=True)
    assert measured.e_max_all == direct.e_max_all and "D̂ low-pass on γ 30 Hz" in measured.dataset
    # the z experiment of the same configuration runs the configured (unfiltered) observer
    z = simulate(config, "M2", "track1-step", as_measured=True)
    assert z.e_max_all == simulate(base, "M2", "track1-step", as_measured=True).e_max_all
