"""The run plan: resolved once, parts replaceable (learning law, simulated table), run-size guard,
named signals, one divergence message."""

import dataclasses
import types

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError, SimulationDiverged
from mlrt_design.sim import build_plan, run_plan, simulate
from mlrt_design.sim.learning import Eq18Learning
from mlrt_design.sim.loop import Layout
from mlrt_design.sim.plan import run_size

SHORT = {"n_trials": 3, "circle_trials": 2}


class ZeroLaw:
    """A learning law that learns nothing, recording what it is given."""

    def __init__(self):
        self.calls = []

    def update(self, u_prev, e_prev):
        self.calls.append((u_prev.shape, e_prev.shape))
        return np.zeros_like(u_prev)


@pytest.mark.parametrize("scenario", ["track1-none", "circle"])
def test_learning_law_is_a_replaceable_part(scenario):
    """M3 with a law that learns nothing is M1 (same signals, DC off both): identical per-trial
    e_RMS, to the bit; the law sees one (n_axes, N) input and error per completed trial. With the
    default law put back explicitly the run is the plain M3 run, and it differs from M1."""
    cfg = Config().replace(simulation=SHORT)
    m1 = simulate(cfg, "M1", scenario)
    plan = build_plan(cfg, "M3", scenario)
    law = ZeroLaw()
    flat = run_plan(dataclasses.replace(plan, learning=law))
    assert flat.trial_e_rms == m1.trial_e_rms
    shape = (len(plan.axes), plan.samples_per_trial)
    assert law.calls == [(shape, shape)] * plan.n_trials
    learned = run_plan(
        dataclasses.replace(plan, learning=Eq18Learning.from_config(cfg, plan.samples_per_trial))
    )
    assert learned.trial_e_rms == simulate(cfg, "M3", scenario).trial_e_rms
    assert learned.trial_e_rms[-1] < m1.trial_e_rms[-1]  # and the law does learn here
    with pytest.raises(MlrtInputError, match="`learning.update` must return"):
        run_plan(dataclasses.replace(plan, learning=types.SimpleNamespace(update=lambda u, e: u[0])))


@pytest.mark.parametrize(
    ("key", "trials", "scenario"), [("n_trials", 1000, "track1-none"), ("circle_trials", 5000, "circle")]
)
def test_a_run_too_large_is_refused_before_anything_is_allocated(key, trials, scenario, monkeypatch):
    """The configuration's bounds already refuse trial counts no machine could hold (10⁸ trials: tens
    of TiB); within them the plan still checks the machine it runs on. With physical memory taken as
    256 MiB, the largest allowed runs (0.5 GiB on Track1, 2.4 GiB on the coupled circle) are refused
    naming the setting, before any array is allocated."""
    from mlrt_design.sim import plan

    monkeypatch.setattr(plan, "_physical_memory", lambda: 256.0 * 2**20)
    cfg = Config().replace(simulation={key: trials})
    with pytest.raises(MlrtInputError, match=f"`simulation.{key}` must be at most"):
        build_plan(cfg, "M1", scenario)


def test_run_size_estimate_covers_the_plans_arrays():
    """The estimate is an upper bound of what the plan holds (reference, signals, noise) plus the
    outputs a run keeps (twice: per trial and joined), and grows linearly with the trials."""
    cfg = Config().replace(simulation=SHORT)
    for scenario in ("track1-polyfoam", "circle"):
        plan = build_plan(cfg, "M4", scenario)
        held = sum(a.nbytes for a in (plan.time, plan.reference, plan.held, plan.foam, plan.noise))
        kept = 2 * 8 * plan.step.outputs.size * plan.time.size
        coupled = plan.model == "coupled-6dof"
        size, seconds = run_size(cfg, plan.scenario, coupled)
        assert held + kept <= size < 3 * (held + kept)
        longer = cfg.replace(simulation={"n_trials": 6, "circle_trials": 4})
        assert run_size(longer, plan.scenario, coupled) == pytest.approx((2 * size, 2 * seconds), rel=1e-12)


def test_signals_are_packed_by_name():
    layout = Layout((("reference", 1), ("time", 1), ("noise", 2)))
    packed = layout.pack({"time": np.arange(3.0), "reference": 0.5, "noise": np.ones((2, 3))}, 3)
    assert np.array_equal(packed, [[0.5] * 3, [0.0, 1.0, 2.0], [1.0] * 3, [1.0] * 3])
    with pytest.raises(KeyError, match="missing"):
        layout.pack({"time": 0.0, "noise": 0.0}, 3)


def test_one_divergence_message_raised_or_returned():
    """A loop that is unstable at the sampled level (observer bandwidth beyond the limit with one
    sample of delay) diverges in its first trial; the raised and the returned message are one."""
    cfg = Config().replace(
        observer={"sigma": 3000.0}, actuation={"computation_delay_samples": 1}, simulation={"n_trials": 1}
    )
    with pytest.raises(SimulationDiverged, match="diverged at t = ") as raised:
        simulate(cfg, "M2", "track1-none")
    returned = simulate(cfg, "M2", "track1-none", raise_on_divergence=False)
    assert returned.diverged and returned.diverged_at == raised.value.time
    assert returned.info["divergence"] == str(raised.value)
    assert returned.summary() == str(raised.value)


def test_bad_plan_options_are_input_errors():
    cfg = Config()
    with pytest.raises(MlrtInputError, match="`force_map` must be True or False"):
        build_plan(cfg, "M1", "track1-none", force_map="exact")
    with pytest.raises(MlrtInputError, match="`force_map` must be one of"):
        build_plan(cfg, "M1", "circle", force_map=False)
    with pytest.raises(MlrtInputError, match="`coupled` must be True for circle"):
        build_plan(cfg, "M1", "circle", coupled=False)
    with pytest.raises(MlrtInputError, match="`controller` must be one of"):
        build_plan(cfg, "M5", "circle")


def test_the_observers_numbers_are_a_runs_input_not_a_new_loop():
    """σ and the D̂ filter's cut-off reach the loop as a signal (loop.OBSERVER_SIGNAL): a run with
    other numbers reuses the compiled trial function, and only the filter's presence (one more
    observer state) shapes a new one. The numbers do reach the run (M2 moves with σ), and the
    controller part with them fixed in (`with_observer_values`, the export's form) computes what
    the part built with them as constants computes, bit for bit on random inputs."""
    from mlrt_design.sim.controllers import axis_controller
    from mlrt_design.sim.loop import (
        CONTROLLER_INPUTS,
        OBSERVER_SIGNAL,
        LoopSettings,
        controller_function,
        observer_values,
        with_observer_values,
    )
    from mlrt_design.sim.siso import AxisPlant

    base = Config().replace(simulation=SHORT)
    faster = base.replace(observer={"sigma": 1500.0})
    filtered = base.replace(observer={"lowpass_hz": 40.0})
    filtered_other = base.replace(observer={"lowpass_hz": 90.0, "sigma": 800.0})
    plans = {
        name: build_plan(c, "M2", "track1-step")
        for name, c in (("base", base), ("faster", faster), ("filtered", filtered), ("other", filtered_other))
    }
    assert plans["faster"].trial_function is plans["base"].trial_function
    assert plans["other"].trial_function is plans["filtered"].trial_function
    assert plans["filtered"].trial_function is not plans["base"].trial_function
    for name, cfg in (("faster", faster), ("other", filtered_other)):
        expected = observer_values((axis_controller(cfg, "z"),))
        assert np.array_equal(plans[name].switches[OBSERVER_SIGNAL][:, 0], expected)
    e_base, e_faster = (run_plan(plans[k]).e_max for k in ("base", "faster"))
    assert e_faster != pytest.approx(e_base, rel=1e-3)  # σ 1500 rejects the step faster

    settings = LoopSettings.from_config(filtered_other)
    ctrl = (axis_controller(filtered_other, "z"),)
    plant = AxisPlant.build(filtered_other, "z", None, None)
    constants = controller_function(settings, ctrl, plant)
    fixed = with_observer_values(controller_function(settings, ctrl, plant, observer_input=True), ctrl)
    assert fixed.name_in() == list(CONTROLLER_INPUTS) == constants.name_in()
    rng = np.random.default_rng(5)
    args = [rng.standard_normal(constants.sparsity_in(i).shape) * 1e-4 for i in range(constants.n_in())]
    for a, b in zip(constants.call(args), fixed.call(args), strict=True):
        assert np.array_equal(a.full(), b.full())
