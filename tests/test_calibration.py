"""`calibration.calibrate`: recovery of known parameters, input checks, holdout, the calibrated TOML.

The recovery test is the key one: "measured" cells are simulated on a table with known noise and
vibration and a different `simulation.seed` than the calibration's (another realisation of the
sensor noise, the vibration and the drawn force-map errors, i.e. the truth plus noise the model
cannot reproduce sample by sample), and the fit must find the known values inside its own 95 %
intervals.
"""

import re

import pytest

from mlrt_design.calibration import calibrate
from mlrt_design.calibration.parameters import apply_parameters
from mlrt_design.calibration.problem import cell_value, simulate_cells
from mlrt_design.config import Config, load_config
from mlrt_design.errors import MlrtInputError
from mlrt_design.measured.indices import MeasuredIndex, MeasuredIndices

#: the known table of the recovery test. Checked first (tests/test_calibration.py development run):
#: at the default seed, noise_position 0.5 µm -> 3 µm raises M1 track1-none e_rms 0.29 -> 1.7 µm
#: and M2 track1-step e_max_all 5.5 -> 11 µm; vibration_force 0 -> 0.05 N raises M1 track1-none
#: e_rms 0.29 -> 3.0 µm but leaves M2 (the observer rejects an input-side force) at 5.4 µm. The two
#: parameters therefore move the cells in different directions and are separately identifiable.
TRUTH = {"noise_position": 3e-6, "vibration_force": 0.05}
#: another realisation than Config()'s seed 20220611
OTHER_SEED = 12345
RECOVERY_CELLS = (
    ("M1", "track1-none", "e_rms"),
    ("M1", "track1-none", "e_max"),
    ("M1", "track1-complex", "e_rms"),
    ("M1", "track1-step", "e_max_all"),
    ("M2", "track1-step", "e_max_all"),
)


def simulated_measurements(config: Config, cells, *, source: str, scale: float = 1.0) -> MeasuredIndices:
    """Cells simulated on `config` (times `scale`) as MeasuredIndices with a 1 % uncertainty."""
    runs = tuple(dict.fromkeys((c, s) for c, s, _ in cells))
    indices = simulate_cells(config, runs)
    rows = []
    for controller, scenario, index in cells:
        value = cell_value(
            indices[(controller, scenario)], MeasuredIndex(controller, scenario, index, 1.0, "m")
        )
        assert value is not None and value > 0, (controller, scenario, index)
        value *= scale
        rows.append(MeasuredIndex(controller, scenario, index, value, "m", uncertainty=0.01 * value))
    return MeasuredIndices(tuple(rows), source)


def test_recovery_of_known_noise_and_vibration():
    truth_config = apply_parameters(Config().replace(simulation={"seed": OTHER_SEED}), TRUTH)
    measured = simulated_measurements(truth_config, RECOVERY_CELLS, source="synthetic truth")
    # screen=8, not 4: of the configured point and the first 4 scrambled Sobol points (seed
    # 20220611) the cheapest start has vibration_force at u = 0.04 of its log range (~1.5e-4 N),
    # on the plateau where the force moves no cell; the local search from there ends at the lower
    # bound with noise_position ≈ 6 µm making up for it (cost 6.4 against 0.19 at the optimum),
    # which `_starts`' docstring names as the reason for the screen. The 8-point screen holds a
    # start in the basin of the truth (u ≈ (0.73, 0.69), cost 19).
    result = calibrate(Config(), measured, parameters=tuple(TRUTH), starts=1, screen=8)
    assert result.unreached == ()
    for name, true_value in TRUTH.items():
        e = result.estimate(name)
        # the 95 % interval of the fit itself (Gauss–Newton, Student's t) must cover the truth;
        # no extra tolerance is added
        assert e.low <= true_value <= e.high, (name, e.value, e.low, e.high)
        assert e.pinned and e.reached and e.at_bound == "", e
        assert e.low < e.value < e.high
    # every cell reproduced within 1.5× (RECONCILED_FACTOR): the noise of another seed scatters a
    # cell by ~5-10 % (problem.MODEL_SPREAD), far inside the factor
    for row in result.cells():
        assert row["used"] == "fitted"
        assert 1 / 1.5 <= row["ratio_calibrated"] <= 1.5, row
        assert row["reconciled"]
    # and the default table (0.5 µm noise, no vibration) does not reproduce them: the data carry
    # information (M1 track1-none e_rms is ~10× too small on the default table)
    default_ratio = next(r["ratio_default"] for r in result.cells() if r["scenario"] == "track1-none")
    assert default_ratio < 0.2
    # the calibrated configuration holds the estimates and nothing else of the table changed
    cal = result.calibrated_config
    assert cal.simulation.noise.position == pytest.approx(result.estimate("noise_position").value, rel=1e-12)
    assert cal.simulation.vibration.force == pytest.approx(
        result.estimate("vibration_force").value, rel=1e-12
    )
    assert cal.simulation.seed == Config().simulation.seed
    assert cal.observer == Config().observer and cal.pid == Config().pid


# -- bad input: rejected before any simulation ------------------------------------------------
Z_CELLS = (("M1", "track1-none", "e_rms"),)


def _tiny() -> MeasuredIndices:
    # no simulation needed: all these fail in the argument checks
    return MeasuredIndices((MeasuredIndex("M1", "track1-none", "e_rms", 3e-6, "m"),), "tiny")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"parameters": ("bogus",)}, "parameters"),
        ({"parameters": ()}, "parameters"),
        ({"parameters": ("vibration_torque",)}, "parameters"),  # no z cell reaches a γ torque
        ({"holdout": ("M9",)}, "holdout"),
        ({"holdout": ("track1-none",)}, "holdout"),  # leaves nothing to fit
        ({"holdout": ("M1",)}, "holdout"),
        ({"starts": 0}, "starts"),
        ({"starts": 65}, "starts"),
        ({"starts": True}, "starts"),
        ({"screen": -1}, "screen"),
    ],
)
def test_bad_input_names_the_argument(monkeypatch, kwargs, name):
    import mlrt_design.calibration.problem as problem

    def never(*a, **k):
        raise AssertionError("simulated on bad input")

    monkeypatch.setattr(problem, "simulate_cells", never)
    with pytest.raises(MlrtInputError, match=rf"`{name}`"):
        calibrate(Config(), _tiny(), **kwargs)


# -- a cheap calibration shared by the holdout, TOML and unreached tests ----------------------
HOLDOUT_CELLS = (
    ("M1", "track1-none", "e_rms"),
    ("M1", "track1-none", "e_max"),
    ("M2", "track1-none", "e_rms"),
    ("M2", "track1-none", "e_max"),
)


@pytest.fixture(scope="module")
def cheap():
    """noise_position (and vibration_torque, which no z cell reaches) fitted to M1 only, M2 held out."""
    measured = simulated_measurements(
        apply_parameters(Config(), {"noise_position": 2e-6}), HOLDOUT_CELLS, source="cheap synthetic"
    )
    result = calibrate(
        Config(),
        measured,
        parameters=("noise_position", "vibration_torque"),
        holdout=("M2",),
        starts=1,
        screen=0,
    )
    return measured, result


def test_holdout_cells_are_predicted_not_fitted(cheap):
    measured, result = cheap
    rows = result.cells()
    assert len(rows) == len(measured)
    for row in rows:
        assert row["used"] == ("held out" if row["controller"] == "M2" else "fitted"), row
        # the held-out cell still gets a calibrated (simulated) value
        assert row["calibrated"] is not None and row["calibrated"] > 0
    assert result.holdout == ("M2",)
    assert all(k[0] == "M1" for k in result.fitted_keys) and len(result.fitted_keys) == 2
    # the fit sees only M1 cells: 2 residuals - 1 parameter
    assert result.dof == 1
    # the data came from the same seed at 2 µm: the fit lands close (M1 track1-none e_rms is
    # nearly proportional to the noise at this size), and the held-out M2 prediction follows
    e = result.estimate("noise_position")
    assert e.low <= 2e-6 <= e.high
    for row in rows:
        assert 1 / 1.5 <= row["ratio_calibrated"] <= 1.5, row


def test_unreached_parameter_is_reported_and_left_as_configured(cheap):
    _, result = cheap
    assert result.unreached == ("vibration_torque",)
    assert [e.name for e in result.estimates] == ["noise_position"]
    assert result.calibrated_config.simulation.vibration.torque == Config().simulation.vibration.torque
    assert result.to_dict()["not_reached"] == ["vibration_torque"]


def _flatten(data, prefix=""):
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def test_toml_round_trip_changes_only_simulation_and_dataset(cheap, tmp_path):
    _, result = cheap
    text = result.to_toml("defaults.toml")
    path = tmp_path / "calibrated.toml"
    path.write_text(text, encoding="utf-8")
    loaded = load_config(path)
    assert loaded == result.calibrated_config
    assert loaded.simulation.noise.position == pytest.approx(
        result.estimate("noise_position").value, rel=1e-12
    )
    default, flat = _flatten(Config().to_dict()), _flatten(loaded.to_dict())
    assert set(default) == set(flat)
    changed = {k for k in default if default[k] != flat[k]}
    assert "simulation.noise.position" in changed
    assert all(k.startswith(("simulation.", "dataset.")) for k in changed), changed
    # the calibrated key is headed by a comment block whose first line says CALIBRATED
    lines = text.splitlines()
    in_noise = False
    for i, line in enumerate(lines):
        if line.strip().startswith("["):
            in_noise = line.strip() == "[simulation.noise]"
        if in_noise and re.match(r"position\s*=", line):
            j = i
            while lines[j - 1].startswith("#"):
                j -= 1
            block = lines[j:i]
            # the key's docstring comes first, the CALIBRATED note (wrapped) last, right above the key
            starts = [k for k, c in enumerate(block) if c.startswith("# CALIBRATED")]
            assert len(starts) == 1, block
            note = " ".join(c[2:] for c in block[starts[0] :])
            assert "95 % interval" in note and "cheap synthetic" in note, note
            break
    else:
        raise AssertionError("no simulation.noise.position key in the TOML")
    # only the calibrated key carries a note (the unreached torque, for one, does not)
    assert text.count("# CALIBRATED") == 1
    assert "defaults.toml" in text.split("\n[", 1)[0]  # the header names the input configuration
    # JSON is strict (no NaN) and holds the same estimate
    import json

    data = json.loads(result.to_json())
    assert data["parameters"][0]["name"] == "noise_position"
    assert data["parameters"][0]["value"] == pytest.approx(result.estimate("noise_position").value)


def test_compare_takes_the_mapping_simulate_cells_returns_none_is_a_diverged_run():
    from mlrt_design.measured import compare, publication_measurements

    data = publication_measurements()
    table = compare(data, {("M1", "track1-none"): None})
    status = {(r.controller, r.scenario): r.status for r in table.residuals}
    assert status[("M1", "track1-none")] == "diverged"
    assert status[("M1", "circle")] == "not simulated"
    assert all(r.simulated is None for r in table.residuals)


def test_a_local_pool_gives_the_in_process_calibration():
    """The screen and the starts as studies on two local processes (one open pool for both, as
    `mlrt-design report` runs them) reach the in-process result bit for bit: every random element
    is seeded from the configuration, and a worker runs the same simulations."""
    from mlrt_design.study import LocalExecutor

    measured = MeasuredIndices(
        (MeasuredIndex("M1", "track1-none", "e_rms", 2e-6, "m", uncertainty=2e-8),), "one"
    )
    kwargs = {"parameters": ("noise_position",), "starts": 2, "screen": 2}
    serial = calibrate(Config(), measured, **kwargs)
    pooled = calibrate(Config(), measured, executor=LocalExecutor(2), **kwargs)
    assert pooled.estimate("noise_position").value == serial.estimate("noise_position").value
    assert [s.cost for s in pooled.starts] == [s.cost for s in serial.starts]
    assert pooled.to_dict()["cells"] == serial.to_dict()["cells"]
