"""The calibration's larger family: the trial-synchronous force, the per-axis D̂ filters and the
data set's learning-gain scale; cells of any controller in the fit; the information criteria.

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


@pytest.mark.parametrize(
    "section, key, value",
    [
        ("simulation", "periodic", {"force_1": 6.0}),
        ("simulation", "periodic", {"torque_2": -0.6}),
        ("simulation", "periodic", {"force_2": math.nan}),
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
    z, g, xy = (dataset_config(config, s) for s in ("track1-step", "track2-step", "circle"))
    assert (z.observer.lowpass_hz, g.observer.lowpass_hz, xy.observer.lowpass_hz) == (80.0, 150.0, 80.0)
    for c in (z, g, xy):
        assert c.ilc.k_p == pytest.approx(4.0 * Config().ilc.k_p, rel=1e-15)
        assert c.ilc.k_d == pytest.approx(4.0 * Config().ilc.k_d, rel=1e-15)
        assert c.pid == config.pid
        # folded in: applying the assumptions again changes nothing (the scale is not squared)
        assert dataset_config(c, "track2-step") == c
    # the configured design is untouched, and the default data set is the configured controller
    assert config.observer == Config().observer and config.ilc == Config().ilc
    assert dataset_config(Config(), "track1-step") is not None
    assert dataset_config(Config()) == Config()


def test_dataset_config_refuses_what_it_cannot_apply():
    per_axis = Config().replace(dataset={"observer_lowpass_hz_z": 50.0})
    with pytest.raises(ConfigError, match="`scenario`"):
        dataset_config(per_axis)
    other_law = Config().replace(ilc={"law": "norm-optimal"}, dataset={"learning_gain_scale": 2.0})
    with pytest.raises(ConfigError, match="`dataset.learning_gain_scale`"):
        dataset_config(other_law, "track1-none")
