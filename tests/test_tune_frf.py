"""`tune --frf`: a measured plant joins the family the syntheses constrain.

The measurement is synthetic, with a known mismatch: the sampled plant of a table 1.9× heavier
than the model (θ × 1.9, outside the ±30 % family) with one more sample of delay, measured with a
20 % standard deviation (a short, noisy experiment). Its confidence disks reach into the family's
envelope, so coverage passes, but the default tuned design's learning law diverges on the point
estimate (`check --frf` fails on the PID loop's convergence norm). The reference for "passes" is
`check --frf` itself (`frf_checks`), the gate the tuned file is run through.
"""

from __future__ import annotations

import numpy as np
import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config, load_config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.frf import MeasuredFrf
from mlrt_design.design.frf_checks import MEASURED_MEMBERS, frf_checks
from mlrt_design.design.loops import loop_parts
from mlrt_design.design.tuning import tune


def _heavy_frf() -> MeasuredFrf:
    cfg = Config()
    f = np.geomspace(0.5, 100.0, 70)
    w = 2 * np.pi * f
    ts = cfg.actuation.sample_time
    g = ss_response(loop_parts(cfg, "z", sampled=True, theta_scale=1.9).plant, w) * np.exp(-1j * w * ts)
    return MeasuredFrf("z", f, g, std=0.2 * np.abs(g), sample_time=ts, info={"periods_averaged": 32})


def test_tune_frf_turns_a_failing_measured_check_into_a_pass(tmp_path, capsys):
    frf = _heavy_frf()
    csv = frf.to_csv(tmp_path / "heavy.csv")
    default = tune(Config())
    assert default.feasible and default.frf is None
    before = frf_checks(default.config, frf)
    assert [c.name for c in before.failed] == ["z.frf.ilc.pid.convergence_norm"]
    assert next(c for c in before.checks if c.name == "z.frf.family_covers_measurement").passed

    out = tmp_path / "tuned.toml"
    assert main(["tune", "--frf", str(csv), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "measured plant of axis z" in text and "all checks on the measured response passed" in text
    assert "Also constrained by a measured FRF of axis z (70 points" in out.read_text()
    tuned = load_config(out)
    after = frf_checks(tuned, frf)
    assert after.ok
    # the measured members were constrained: |λ| on the measurement ≤ 1 − margin, as on the model's family
    lam = after.figures["ilc_pid_norm"], after.figures["ilc_dob_norm"]
    assert max(lam) <= 1.0 - tuned.ilc.synthesis_margin + 1e-6
    assert main(["check", "--config", str(out), "--frf", str(csv)]) == 0
    assert main(["check", "--config", str(out)]) == 0  # and the model's gate still passes


def test_tune_frf_json_names_the_measured_members(tmp_path, capsys):
    """The observer synthesis' Ms on the measurement (after ≤ the bound) and the learning law's norm
    on it (before: the publication's law, above the synthesis bound) are in the JSON; what binds
    is on a measured member."""
    frf = _heavy_frf()
    res = tune(Config(), frf=frf)
    d = res.to_dict()
    assert d["frf"]["ok"] is True
    assert d["observer"]["measured"]["ms_after"] <= Config().observer.max_sensitivity * (1 + 1e-9)
    m = d["learning"]["measured"]
    assert m["points"] == 70
    assert m["norm_after"] <= 1.0 - Config().ilc.synthesis_margin + 1e-6 < m["norm_before"]
    assert any(name in res.binding for name in MEASURED_MEMBERS)  # what binds is on the measurement


def test_tune_frf_outside_the_family_is_infeasible_exit_1(tmp_path, capsys):
    """A measurement the family does not cover (θ × 1.9 without its wide bounds) cannot be tuned
    into coverage: exit 1, the failing check named, no file written."""
    frf = _heavy_frf()
    exact = MeasuredFrf("z", frf.frequencies_hz, frf.response, sample_time=frf.sample_time)
    csv = exact.to_csv(tmp_path / "exact.csv")
    out = tmp_path / "tuned.toml"
    assert main(["tune", "--frf", str(csv), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "z.frf.family_covers_measurement fails" in err
    assert not out.exists()


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "--frf"),
        ("frequency_hz,gain\n1,2\n", "--frf"),
        ("# sample_time: 0.002\nfrequency_hz,re,im\n1,1,0\n", "--frf"),
    ],
)
def test_tune_frf_bad_file_exits_2_before_the_synthesis(monkeypatch, tmp_path, capsys, text, message):
    from mlrt_design.design import tuning

    monkeypatch.setattr(tuning, "tune", lambda *a, **k: pytest.fail("synthesis started"))
    path = tmp_path / "f.csv"
    if text is not None:
        path.write_text(text)
    assert main(["tune", "--frf", str(path), "--out", str(tmp_path / "t.toml")]) == 2
    assert message in capsys.readouterr().err
