"""The design gate: `run_checks`, the `mlrt-design check` command (exit codes, JSON keys), results' to_dict/plot."""

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.design import design_axis, run_checks
from mlrt_design.dynamics import AXES

AXIS_KEYS = (
    ("pid", "crossover_hz"),
    ("pid", "phase_margin_deg"),
    ("pid", "sampled", "phase_margin_deg"),
    ("dob", "bandwidth_hz"),
    ("dob", "sampled", "stable"),
    ("ilc", "convergence_norm"),
    ("ilc", "sampled", "convergence_norm"),
    ("ilc", "lifted_norm"),
)


def _magnetics_available() -> bool:
    try:
        from mlrt_design.magnetics import gamma_conditioning  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def report():
    return run_checks(Config())


def test_default_design_passes_its_checks(report):
    design = [c for c in report.checks if not c.name.startswith("wrench_map.")]
    # 9 + one lifted-norm check per trial length (track, circle) + the PD law over the plant family
    # + the back-to-back map's spectral radius (worst, and per trial length) and transient growth
    assert len(design) == 16 * len(AXES)
    assert all(c.passed for c in design), [c.name for c in design if not c.passed]
    if _magnetics_available():
        assert report.ok, [c.name for c in report.failed]


def test_json_keys(report):
    d = json.loads(json.dumps(report.to_dict(), allow_nan=False))  # JSON-safe: no NaN/inf
    assert d["ok"] is report.ok
    for c in d["checks"]:
        assert {"name", "passed", "value", "limit"} <= set(c)
    assert set(d["axes"]) == set(AXES)
    for axis in AXES:
        for path in AXIS_KEYS:
            node = d["axes"][axis]
            for key in path:
                node = node[key]
            assert isinstance(node, (bool, float)), (axis, path)
    z = d["axes"]["z"]
    assert z["pid"]["crossover_hz"] == pytest.approx(21.0, rel=1e-6)
    assert z["pid"]["phase_margin_deg"] == pytest.approx(68.5, abs=1e-4)
    assert set(z["pid"]["sampled_by_method"]) == {"zoh", "tustin", "forward-euler", "backward-euler"}
    # the default (Tustin) keeps the designed crossover when sampled; ZOH moves it (pid.py finding)
    assert z["pid"]["sampled"]["crossover_hz"] == pytest.approx(21.0, rel=0.01)
    assert z["pid"]["sampled_by_method"]["zoh"]["crossover_hz"] > 35.0


def test_theta_scaled_axes_equal_direct_design(report):
    """design_all_axes reuses z's analysis for γ (gains/θ equal): compare with a direct analysis."""
    direct = design_axis(Config(), "gamma").to_dict()
    reused = report.axes["gamma"].to_dict()

    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, prefix + k + ".")
            else:
                yield prefix + k, v

    a, b = dict(flat(direct)), dict(flat(reused))
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], float) and np.isfinite(a[k]):
            # the same computations on θ-scaled matrices: rounding, plus the bisections' 0.5 % steps
            # and the location of a flat maximum (peak_hz: the value agrees to 1e-6, its place less)
            rel = 1e-2 if "max_sigma" in k else 1e-3 if k.endswith("peak_hz") else 1e-6
            assert b[k] == pytest.approx(a[k], rel=rel, abs=1e-12), k


def _write(tmp_path, text):
    p = tmp_path / "cfg.toml"
    p.write_text(text)
    return str(p)


def test_cli_exit_codes(tmp_path, capsys):
    # k_ip = 1.5 breaks the ILC convergence condition: exit 1, the ILC checks named on stderr
    assert main(["check", "--config", _write(tmp_path, "[ilc]\nk_p = 1.5\n")]) == 1
    out = capsys.readouterr()
    assert "FAILED z.ilc.convergence_norm" in out.err
    assert "FAIL  z.ilc.lifted_norm" in out.out
    assert "FAILED z.pid" not in out.err  # the PID checks are unaffected
    # bad input: exit 2 with one readable line naming the parameter, no traceback
    assert main(["check", "--config", _write(tmp_path, '[ilc]\nk_p = "x"\n')]) == 2
    err = capsys.readouterr().err
    assert "ilc.k_p" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    # --json on a failing design: still valid JSON with ok = false
    assert main(["check", "--json", "--config", _write(tmp_path, "[ilc]\nk_p = 1.5\n")]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] is False
    assert not next(c for c in d["checks"] if c["name"] == "z.ilc.convergence_norm")["passed"]


def test_sampled_tuning_passes_the_gate():
    """tune_for = "sampled": the checked phase margin is the sampled loop's, 68.5° at 21 Hz."""
    cfg = Config().replace(pid={"tune_for": "sampled"})
    d = design_axis(cfg, "z")
    assert d.pid.tuned is d.pid.sampled
    assert d.pid.sampled.phase_margin_deg == pytest.approx(68.5, abs=1e-4)
    assert d.pid.sampled.crossover_hz == pytest.approx(21.0, rel=1e-5)


def test_plots(report, tmp_path):
    d = report.axes["z"]
    for kind in ("bode", "nyquist", "sensitivity", "dob", "learning", "sigma"):
        fig = d.plot(kind=kind)
        assert isinstance(fig, Figure)
        fig.savefig(tmp_path / f"{kind}.png", dpi=60)


def test_observer_sensitivity_advisory_follows_the_bound():
    """The publication's σ = 1000 rad/s leaves the sampled observer loop with Ms above
    observer.max_sensitivity: reported as an advisory note, not a failed gate; a σ below the
    design's own Ms-limited σ clears it (the limit is computed, not assumed here)."""
    from mlrt_design.design import run_checks

    cfg = Config()
    report = run_checks(cfg)
    advisories = [n for n in report.notes if n.startswith("advisory: the sampled observer loop")]
    ms = report.axes["z"].dob.configured.sampled.sensitivity_peak
    assert (ms > cfg.observer.max_sensitivity) == bool(advisories)
    assert report.ok  # an advisory never fails the gate
    limit = report.axes["z"].dob.configured.max_sigma_ms
    calm = run_checks(cfg.replace(observer={"sigma": 0.9 * limit}))
    assert calm.axes["z"].dob.configured.sampled.sensitivity_peak <= cfg.observer.max_sensitivity
    assert not [n for n in calm.notes if n.startswith("advisory: the sampled observer loop")]
    # the note calls σ the publication's only while it is: σ = 800 rad/s still exceeds the bound
    assert "is the publication's value" in advisories[0]
    other = run_checks(cfg.replace(observer={"sigma": 800.0}))
    notes = [n for n in other.notes if n.startswith("advisory: the sampled observer loop")]
    assert notes and "σ = 800 rad/s is the configured value" in notes[0]
