"""An experiment defined here only, registered with one call, runs through check, simulate and report.

The test experiment is a shorter Track1: z_d = 3 + 0.3·sin(2πt) mm (a 1 s trial of its own name,
"short"), with the step and the complex disturbance together, in a table of its own. No module of
the package is edited for it: the design check (`design.run_checks`: the lifted and back-to-back
maps over its trial length), the simulation (`sim.simulate`, `sim.run_paper`), the results
tables and the report's results collection (`report.collect.last_trial_windows`,
`report.sections_results.experiment_section`) find it through `config.experiments`. It is removed
again after the module (the registry is global; the suite's workers run other modules after it),
and its configuration is one no other test uses (the design's caches are keyed by configuration).

Reference values: the reference against its formula evaluated here; the trial length 1 s × 1 kHz;
the last-trial window ((n − 1)·1 s, n·1 s) for n = 7 trials; the step (5–6 s, config.simulation.step)
inside the run, so e_max_all (after 0.5 s) exceeds e_M of the last trial.
"""

import math

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.config import experiments as ex
from mlrt_design.errors import ConfigError

NAME = "short-step-complex"
TRIALS = 7  # 7 s: the step (5 s to 6 s) acts in the sixth trial


@pytest.fixture(scope="module")
def experiment():
    entry = ex.register_experiment(
        ex.Experiment(
            name=NAME,
            index=9,
            track="short",
            label="short track",
            description="the short track (z)",
            title="Short track (z), tracking error",
            axis="z",
            reference=ex.Reference(2.0 * math.pi, (ex.Wave("z", 0.3e-3, centre=3.0e-3),)),
            disturbances=("step", "complex"),
        )
    )
    yield entry
    ex.unregister_experiment(NAME)
    assert NAME not in ex.experiment_names()


@pytest.fixture(scope="module")
def cfg(experiment):
    # a configuration of this module only (its sensor noise): no cache of another test holds its
    # design. Not a seed of its own: that would be another simulated table, whose Γ_true costs a
    # 13 s compile on an empty cache. Its loop of the new trial length is compiled like any other
    # (a SISO loop compiles in ~0.3 s and runs the test's trials 40× faster than CasADi's VM)
    return Config().replace(simulation={"n_trials": TRIALS, "noise": {"position": 0.5125e-6}})


def test_one_entry_is_in_every_query(experiment):
    from mlrt_design import sim
    from mlrt_design.sim import scenarios

    assert ex.experiment_names()[-1] == NAME and ex.get_experiment(NAME) is experiment
    assert NAME in sim.SCENARIO_NAMES and sim.SCENARIOS[NAME] is experiment
    assert sim.get_scenario(NAME) is experiment
    assert ("short", "Short track (z), tracking error", (NAME,)) in scenarios.TABLES
    assert NAME in scenarios.STEP_SCENARIOS and NAME in ex.step_experiments()
    assert ex.trial_periods()["short"] == 1.0 and ex.TRIAL_PERIODS["short"] == 1.0
    assert ex.trial_lengths(1000.0) == {"track": 2000, "circle": 400, "short": 1000}
    # the publication's experiments keep their places (their random sequences are seeded by them)
    assert ex.experiment_names()[:8] == (
        "track1-none",
        "track1-step",
        "track1-complex",
        "track1-polyfoam",
        "track2-none",
        "track2-step",
        "track2-complex",
        "circle",
    )
    # an undisturbed baseline of the axis is still Track1's
    assert ex.undisturbed_experiment(axis="z").name == "track1-none"
    assert ex.undisturbed_experiment(track="short") is None


def test_registration_is_validated(experiment):
    with pytest.raises(ConfigError, match="not registered yet"):
        ex.register_experiment(experiment)
    clash = ex.Experiment("short-other", 1, "short2", "s", "s", "t", "z", experiment.reference, trial="track")
    with pytest.raises(ConfigError, match="`experiment.trial`"):  # "track" is 2 s, this 1 s
        ex.register_experiment(clash)
    with pytest.raises(ConfigError, match="`experiment.disturbances`"):
        ex.Experiment("x", 1, "x", "x", "x", "x", "z", experiment.reference, disturbances=("wind",))
    with pytest.raises(ConfigError, match="`scenario`"):
        ex.get_experiment("short-other")
    assert "short-other" not in ex.experiment_names()


def test_check_covers_its_trial_length(cfg):
    from mlrt_design.design import run_checks

    report = run_checks(cfg)
    names = {c.name for c in report.checks}
    for axis in report.axes:
        assert f"{axis}.ilc.lifted_norm.short" in names
        assert f"{axis}.ilc.carried.spectral_radius.short" in names
        lifted = {x.trial: x for x in report.axes[axis].ilc.lifted}
        assert lifted["short"].samples == 1000 and lifted["short"].period_s == 1.0


def test_simulate_runs_its_reference_disturbances_and_trials(cfg):
    from mlrt_design.sim import build_plan, simulate

    plan = build_plan(cfg, "M4", NAME)
    t = plan.time
    assert plan.samples_per_trial == 1000 and plan.n_trials == TRIALS and plan.axes == ("z",)
    np.testing.assert_array_equal(plan.reference[0], 3.0e-3 + 0.3e-3 * np.sin(2.0 * math.pi * t))
    assert plan.switches["complex_on"] == 1.0 and plan.switches["foam_on"] == 0.0
    step = cfg.simulation.step
    on = (t >= step.start - 5e-4) & (t < step.end - 5e-4)
    np.testing.assert_array_equal(plan.held[on], step.force)  # no vibration, no periodic force by default
    np.testing.assert_array_equal(plan.held[~on], 0.0)

    result = simulate(cfg, "M4", NAME)
    assert result.unit == "m" and not result.contour
    assert len(result.trial_e_rms) == TRIALS
    assert result.e_max_all > result.e_max  # the step, before the last trial, is in e_max_all only


def test_report_collects_its_table_window_and_step(cfg):
    from types import SimpleNamespace

    from mlrt_design.report.collect import last_trial_windows
    from mlrt_design.report.render import prose_text
    from mlrt_design.report.sections_results import experiment_section
    from mlrt_design.sim import run_paper

    windows = last_trial_windows(cfg)
    assert windows[NAME] == (6.0, 7.0)
    paper = run_paper(cfg, controllers=("M1", "M4"), scenarios=(NAME,))
    assert paper.table_keys() == ["short"]
    header, rows = paper.table("short")
    assert header[0] == "controller" and len(rows) == 2
    step_header, step_rows = paper.step_table()
    assert step_header[1].startswith(NAME) and [r[0] for r in step_rows] == ["M1", "M4"]
    # no undisturbed experiment on its track: no recovery threshold, the cells say so
    assert step_rows[0][2:] == ["—", "—"]
    assert "short.csv" in paper.files(dpi=20)
    assert "Indices over the last trial (short track: 6–7 s)" in paper.to_markdown()

    data = SimpleNamespace(paper=paper, windows=windows, config=cfg, step_table=paper.step_table())
    sec = experiment_section(data, {})
    titles = [s.title for s in sec.subsections]
    assert titles == ["Short track (z), tracking error", "Step rejection (whole run after 0.5 s)"]
    text = prose_text(sec.blocks[0])
    assert "short track: 6–7 s" in text and "Track1, Track2: 12–14 s" in text  # 7 trials of each
