"""Loop margins against a brute-force frequency sweep and against closed-loop pole computations."""

import dataclasses

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import closed_loop, loop_gain, loop_margins, loop_parts
from mlrt_design.design.margins import phase_margin_fast


def _stable(loop, gain=1.0):
    poles = ct.feedback(gain * loop, 1).poles()
    return bool(np.all(np.abs(poles) < 1)) if loop.dt else bool(np.all(poles.real < 0))


def _brute(loop):
    """Crossovers, PM and phase crossovers from a 400 000-point sweep with linear interpolation."""
    top = np.pi / loop.dt if loop.dt else 2 * np.pi * 1e4
    w = np.geomspace(2 * np.pi * 1e-3, top * (1 - 1e-9), 400_000)
    pts = np.exp(1j * w * loop.dt) if loop.dt else 1j * w
    tf = ct.tf(loop)  # polynomial evaluation: independent of the state-space response code
    resp = np.polyval(tf.num[0][0], pts) / np.polyval(tf.den[0][0], pts)
    mag = np.abs(resp)
    i = np.nonzero(np.diff(np.sign(mag - 1)))[0]
    pms = np.mod(np.angle(resp[i], deg=True), 360) - 180
    j = np.nonzero((np.diff(np.sign(resp.imag)) != 0) & (resp.real[:-1] < 0))[0]
    gms = 1 / mag[j]
    return w[i] / (2 * np.pi), pms, gms, 1 / np.abs(1 + resp), np.abs(resp / (1 + resp))


@pytest.mark.parametrize(
    ("sampled", "observer", "delay", "method"),
    [
        (False, False, 0, "tustin"),
        (True, False, 0, "tustin"),
        (True, False, 1, "tustin"),
        (True, True, 1, "tustin"),
        (True, False, 0, "zoh"),
        (True, True, 0, "zoh"),
        (True, False, 0, "forward-euler"),
        (True, False, 0, "backward-euler"),
    ],
)
def test_margins_match_brute_force_sweep(sampled, observer, delay, method):
    cfg = Config().replace(pid={"discretization": method})
    parts = loop_parts(cfg, "z", sampled=sampled, observer=observer, delay_samples=delay)
    loop = loop_gain(parts)
    m = loop_margins(loop)
    fc, pms, gms, s, t = _brute(loop)
    # the sweep's resolution is 3e-5 decades: crossover to 1e-4 relative, phase to 0.01°
    assert m.crossover_hz == pytest.approx(fc[np.argmin(pms)], rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(np.min(pms), abs=1e-2)
    assert m.gain_margin_lower == pytest.approx(np.max(gms[gms < 1]), rel=1e-3)
    if np.any(gms > 1):
        assert m.gain_margin_upper == pytest.approx(np.min(gms[gms > 1]), rel=1e-3)
    else:
        assert m.gain_margin_upper == np.inf
    assert m.sensitivity_peak == pytest.approx(np.max(s), rel=1e-4)
    assert m.complementary_peak == pytest.approx(np.max(t), rel=1e-4)
    assert m.stable and _stable(loop)
    # the crossover reported really has |L| = 1 (python-control's polynomial method for sampled
    # loops reports spurious crossovers, issue #523, which is why sampled loops go through an FRD)
    w = 2 * np.pi * m.crossover_hz
    pt = np.exp(1j * w * loop.dt) if loop.dt else 1j * w
    assert abs(complex(loop(pt))) == pytest.approx(1.0, rel=1e-5)
    pm_fast, stable = phase_margin_fast(
        loop, np.geomspace(2 * np.pi * 1e-2, (np.pi / loop.dt if loop.dt else 6e4), 600)
    )
    assert pm_fast == pytest.approx(m.phase_margin_deg, abs=0.05) and stable


@pytest.mark.parametrize("sampled", [False, True])
def test_gain_margins_bracket_instability(sampled):
    """The conditionally stable loop: stable for gains between the lower and upper margins only."""
    loop = loop_gain(loop_parts(Config(), "z", sampled=sampled))
    m = loop_margins(loop)
    assert 0 < m.gain_margin_lower < 1
    assert _stable(loop, m.gain_margin_lower * 1.01)
    assert not _stable(loop, m.gain_margin_lower * 0.99)
    if np.isfinite(m.gain_margin_upper):
        assert _stable(loop, m.gain_margin_upper * 0.99)
        assert not _stable(loop, m.gain_margin_upper * 1.01)
    else:
        assert not sampled  # the continuous PID loop's phase tends to −180° from above
        assert _stable(loop, 1e4)


def test_delay_margin_in_samples():
    """Adding whole samples of delay to the sampled loop: stable below the delay margin, unstable above."""
    parts = loop_parts(Config(), "z", sampled=True)
    m = loop_margins(loop_gain(parts))
    n_ok = int(np.floor(m.delay_margin_s / parts.dt))
    assert m.delay_margin_s / parts.dt - n_ok > 0.01  # not at a boundary, so the test is decisive
    assert loop_margins(loop_gain(dataclasses.replace(parts, delay=n_ok))).stable
    assert not loop_margins(loop_gain(dataclasses.replace(parts, delay=n_ok + 1))).stable


def test_closed_loop_equals_python_control_interconnect():
    cfg = Config()
    for observer in (False, True):
        parts = loop_parts(cfg, "z", sampled=True, observer=observer, delay_samples=1, theta_scale=1.3)
        dt = parts.dt
        p = ct.ss(*(getattr(parts.plant, x) for x in "ABCD"), dt, inputs="up", outputs="y", name="P")
        c = ct.ss(*(getattr(parts.controller, x) for x in "ABCD"), dt, inputs="em", outputs="uc", name="C")
        delay = ct.ss(ct.tf([1], [1, 0], dt))
        delay = ct.ss(*(getattr(delay, x) for x in "ABCD"), dt, inputs="u", outputs="ua", name="D")
        blocks = [
            p,
            c,
            delay,
            ct.summing_junction(["r", "-ym"], "em", dt=dt),
            ct.summing_junction(["y", "n"], "ym", dt=dt),
            ct.summing_junction(["ua", "d"], "up", dt=dt),
        ]
        if observer:
            o = parts.observer
            blocks.append(ct.ss(o.A, o.B, o.C, o.D, dt, inputs=["ym", "ua"], outputs="ud", name="O"))
            blocks.append(ct.summing_junction(["uc", "-ud"], "u", dt=dt))
        else:
            blocks.append(ct.summing_junction(["uc"], "u", dt=dt))
        ref = ct.interconnect(blocks, inputs=["r", "d", "n"], outputs=["y", "u"])
        mine = closed_loop(parts)
        for f in (0.5, 20.0, 200.0):
            z = np.exp(1j * 2 * np.pi * f * dt)
            np.testing.assert_allclose(mine(z)[:2], ref(z), rtol=1e-8)


def test_python_control_polynomial_margins_spurious_crossover():
    """Why sampled loops go through an FRD: python-control's polynomial method accepts roots of
    |L(z)|² = 1 up to ||z| − 1| < ε^(1/n) (≈ 0.018 here), so a reciprocal root pair off the unit
    circle becomes a "crossover" where |L| is far from 1 (issue #523). Ours has |L| = 1."""
    cfg = Config().replace(pid={"discretization": "zoh"})
    loop = loop_gain(loop_parts(cfg, "z", sampled=True))
    _, pm_ct, _, _, wp_ct, _ = ct.stability_margins(loop, returnall=True)
    mags = np.abs([complex(loop(np.exp(1j * w * loop.dt))) for w in np.atleast_1d(wp_ct)])
    spurious = np.abs(mags - 1) > 1e-3
    if spurious.any():  # python-control 0.10.2: PM 46.8° at 3.47 Hz where |L| = 10.1
        assert np.min(np.atleast_1d(pm_ct)) < loop_margins(loop).phase_margin_deg - 5
    m = loop_margins(loop)
    assert all(
        abs(complex(loop(np.exp(2j * np.pi * f * loop.dt)))) == pytest.approx(1.0, rel=1e-5)
        for f in m.crossovers_hz
    )


@pytest.mark.parametrize("method", ["zoh", "tustin", "backward-euler"])
def test_sampled_step_overshoot_matches_python_control(method):
    """The Markov-sum step response against python-control's simulated `step_info`."""
    from mlrt_design.design import step_overshoot

    cl = closed_loop(loop_parts(Config().replace(pid={"discretization": method}), "z", sampled=True))
    # both compute 100·(max y − y∞)/y∞ from the same sampled response: rounding only
    assert step_overshoot(cl) == pytest.approx(ct.step_info(cl[0, 0])["Overshoot"], rel=1e-9)
