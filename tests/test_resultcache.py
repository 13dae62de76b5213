"""The result cache (`mlrt_design._resultcache`): a result is computed once per key, the key
changes with every input and the code, and what the report's call sites get from the cache is
identical to what they compute (every number of their `to_dict`, to the last bit; the wall times
of the runs a call site makes besides, `VOLATILE_KEYS`, are not compared).

The suite runs with the cache off (tests/conftest.py: every other test computes its results);
here it is on, in a temporary folder. The call sites are run on reduced inputs (a 2-point
coupling grid, one experiment, a one-parameter calibration) so that each computes in seconds; the
cached object is the computed one pickled, whatever its size.
"""

import importlib
import json

import numpy as np
import pytest

from mlrt_design import _resultcache
from mlrt_design.config import Config
from mlrt_design.measured import MeasuredIndices, publication_measurements
from mlrt_design.report.results import VOLATILE_KEYS

collect_module = importlib.import_module("mlrt_design.report.collect")


@pytest.fixture
def cache_on(tmp_path, monkeypatch):
    """The cache on, its results in `tmp_path` (the compiled functions stay in the shared cache)."""
    monkeypatch.setenv(_resultcache.ENV, "on")
    monkeypatch.setattr(_resultcache, "result_dir", lambda: tmp_path)
    return tmp_path


def _counting(monkeypatch, module, name, **fixed):
    """Replace `module.name` by a wrapper that counts its calls (and passes `fixed` keywords)."""
    original = getattr(module, name)
    calls = []

    def wrapper(*args, **kwargs):
        calls.append(args)
        return original(*args, **{**kwargs, **fixed})

    monkeypatch.setattr(module, name, wrapper)
    return calls


def _stable(value):
    """`value` without the entries that change from run to run (wall times: `VOLATILE_KEYS`)."""
    if isinstance(value, dict):
        return {k: _stable(v) for k, v in value.items() if k not in VOLATILE_KEYS}
    if isinstance(value, list):
        return [_stable(v) for v in value]
    return value


def _json(obj) -> str:
    """`obj.to_dict()` as JSON text, every float to its last bit (repr), wall times left out."""
    return json.dumps(_stable(obj.to_dict()), sort_keys=True, allow_nan=True)


def test_computed_once_per_key_and_again_for_other_inputs(cache_on):
    calls = []

    def compute(value):
        calls.append(value)
        return {"value": value, "array": np.arange(3.0) * value}

    assert not _resultcache.is_cached("thing", Config(), 1.0)
    a = _resultcache.cached("thing", lambda: compute(1.0), Config(), 1.0)
    assert _resultcache.is_cached("thing", Config(), 1.0)
    b = _resultcache.cached("thing", lambda: compute(1.0), Config(), 1.0)
    assert calls == [1.0]
    assert a["value"] == b["value"] and np.array_equal(a["array"], b["array"])
    # another configuration, another input, another name: other keys
    _resultcache.cached("thing", lambda: compute(2.0), Config().replace(ilc={"k_p": 0.5}), 1.0)
    _resultcache.cached("thing", lambda: compute(3.0), Config(), 2.0)
    _resultcache.cached("other", lambda: compute(4.0), Config(), 1.0)
    assert calls == [1.0, 2.0, 3.0, 4.0]
    assert len(list(cache_on.glob("*.pickle"))) == 4


def test_the_key_follows_the_configuration_the_data_and_the_code(monkeypatch):
    data = publication_measurements()
    base = _resultcache.key("calibrate", Config(), data)
    assert _resultcache.key("calibrate", Config(), data) == base
    assert _resultcache.key("calibrate", Config().replace(simulation={"seed": 8}), data) != base
    fewer = MeasuredIndices(tuple(data)[:-1], data.source)
    assert _resultcache.key("calibrate", Config(), fewer) != base
    monkeypatch.setattr(_resultcache, "_environment_digest", lambda: "another version of the code")
    assert _resultcache.key("calibrate", Config(), data) != base


def test_off_computes_every_time_and_stores_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(_resultcache.ENV, "off")
    monkeypatch.setattr(_resultcache, "result_dir", lambda: tmp_path)
    calls = []
    for _ in range(2):
        _resultcache.cached("thing", lambda: calls.append(1) or 1.0, Config())
    assert len(calls) == 2 and not list(tmp_path.iterdir())
    assert not _resultcache.is_cached("thing", Config())


def test_an_unreadable_entry_is_computed_again(cache_on):
    _resultcache.cached("thing", lambda: 1.0, Config())
    (entry,) = cache_on.glob("*.pickle")
    entry.write_bytes(b"not a pickle")
    assert _resultcache.cached("thing", lambda: 2.0, Config()) == 2.0
    assert _resultcache.cached("thing", lambda: 3.0, Config()) == 2.0


def test_the_coupling_analysis_from_the_cache_is_the_computed_one(cache_on, monkeypatch):
    from mlrt_design import dynamics

    calls = _counting(monkeypatch, dynamics, "coupling_analysis", grid_points=2)
    assert not collect_module._coupling_cached(Config())
    computed, _ = collect_module._timed_coupling(Config())
    # cached: `collect` loads it in its own process instead of starting a second one
    assert collect_module._coupling_cached(Config())
    loaded, _ = collect_module._timed_coupling(Config())
    assert len(calls) == 1
    assert _json(loaded) == _json(computed)
    assert np.array_equal(loaded.stiffness, computed.stiffness)


def test_the_tuned_design_from_the_cache_is_the_computed_one(cache_on, monkeypatch):
    from mlrt_design.design import tuning
    from mlrt_design.report.tuned import collect_tuning

    calls = _counting(monkeypatch, tuning, "tune")
    runs = {"controllers": ("M1",), "scenarios": ("track1-none",)}
    computed = collect_tuning(Config(), **runs)
    loaded = collect_tuning(Config(), **runs)
    assert len(calls) == 1
    assert loaded.result.config == computed.result.config
    assert _json(loaded) == _json(computed)


def test_the_calibration_from_the_cache_is_the_computed_one(cache_on, monkeypatch):
    from mlrt_design import calibration
    from mlrt_design.report.measured import collect_measurement
    from mlrt_design.sim import run_paper

    calls = _counting(
        monkeypatch, calibration, "calibrate", parameters=("noise_position",), starts=1, screen=0
    )
    data = publication_measurements()
    measured = MeasuredIndices(
        tuple(c for c in data if (c.controller, c.scenario) == ("M1", "track1-none")), data.source
    )
    paper = run_paper(Config(), controllers=("M1",), scenarios=("track1-none",))
    computed = collect_measurement(Config(), paper, measured, calibrate=True)
    loaded = collect_measurement(Config(), paper, measured, calibrate=True)
    assert len(calls) == 1
    assert loaded.calibration.calibrated_config == computed.calibration.calibrated_config
    assert _json(loaded) == _json(computed)


def test_check_loads_its_report_from_the_cache(cache_on, monkeypatch, capsys, tmp_path):
    """`mlrt-design check` computes the gate once per configuration (and code): the second run
    loads it and prints the same JSON to the last digit; another configuration is computed."""
    import mlrt_design.design as design
    from mlrt_design.cli import main

    calls = _counting(monkeypatch, design, "run_checks")
    assert main(["check", "--json"]) == 0
    first = capsys.readouterr().out
    assert main(["check", "--json"]) == 0
    assert capsys.readouterr().out == first
    assert len(calls) == 1
    other = tmp_path / "other.toml"
    other.write_text("[ilc]\nplant_range = 0.2\n")
    assert main(["check", "--json", "--config", str(other)]) == 0
    assert json.loads(capsys.readouterr().out)["config_digest"] != json.loads(first)["config_digest"]
    assert len(calls) == 2
