"""The ∞-norm primitive (`design.hinf`) against independent computations.

Reference: python-control's own frequency response (`ct.frequency_response`, not the toolkit's
`_freq.ss_response`) on a uniform 5 001-point grid over the whole band, then a 5 001-point zoom of ±2 grid
steps around its largest point (spacing below 1e-5 of the resonance's width: its own error is
below 1e-9 relative). `hinf_norm` certifies its value within [value, value·(1 + 2·RTOL)],
RTOL = 1e-6, so 3e-6 is the tolerance; the accuracy the gate is held to is 1e-4.
"""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design.hinf import RTOL, complementary_sensitivity, hinf_norm, peak_gain, sensitivity
from mlrt_design.design.loops import closed_loop, loop_gain, loop_parts
from mlrt_design.design.margins import loop_margins
from mlrt_design.design.observer import observer_from_parameters
from mlrt_design.design.observer_synthesis import observer_metrics
from mlrt_design.dynamics import axis_inertia

TOL = 3 * RTOL


def _dense_peak(sys: ct.StateSpace, output: int = 0, input: int = 0, top: float | None = None) -> float:
    """Independent peak: python-control's response, uniform grid up to `top` [rad/s] (default
    Nyquist) then a fine zoom."""
    chan = sys[output, input]
    top = top if top is not None else np.pi / sys.dt
    w = np.linspace(top * 1e-6, top * (1 - 1e-9), 5_001)
    mag = np.abs(ct.frequency_response(chan, w).complex).ravel()
    i = int(np.argmax(mag))
    step = w[1] - w[0]
    wz = np.linspace(max(w[i] - 2 * step, top * 1e-7), min(w[i] + 2 * step, top * (1 - 1e-9)), 5_001)
    return float(max(mag.max(), np.abs(ct.frequency_response(chan, wz).complex).max()))


def _family_loops(config: Config):
    """(name, loop gain, closed loop) of the plant family's observer members with the configured observer."""
    from mlrt_design.design.family import plant_family

    out = []
    theta = float(axis_inertia(config, "z"))
    for m in plant_family(config, "z"):
        if not m.observer:
            continue
        pid = loop_parts(m.config, "z", sampled=True, observer=False, theta_scale=m.theta_scale)
        o = observer_from_parameters(
            theta,
            config.observer.sigma,
            config.observer.lowpass_hz,
            config.observer.velocity_filter_hz,
            pid.dt,
        )
        parts = dataclasses.replace(pid, observer=o)
        out.append((m.name, loop_gain(parts), closed_loop(parts), closed_loop(pid)))
    return out


def test_second_order_resonance_closed_form():
    """ωn²/(s² + 2ζωn s + ωn²) peaks at 1/(2ζ√(1 − ζ²)) (closed form); ζ = 1e-3 (peak 500, half-power
    width 0.2 %) on a 50-point grid whose largest value is far below: the certificate finds it."""
    zeta, wn = 1e-3, 2 * np.pi * 99.0
    g = ct.ss(ct.tf([wn**2], [1, 2 * zeta * wn, wn**2]))
    w = np.geomspace(1.0, 1e4, 50)
    grid = float(np.abs(ct.frequency_response(g, w).complex).max())
    exact = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2))
    assert grid < 0.5 * exact  # the grid alone misses the peak
    p = hinf_norm(g, w=w)
    assert p.value == pytest.approx(exact, rel=TOL)
    assert p.w == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-3)


def test_discrete_first_order_closed_form():
    """1/(z − a): the norm is 1/(1 − |a|), at 0 Hz for a > 0 and at Nyquist for a < 0."""
    for a in (0.9, -0.9):
        g = ct.ss([[a]], [[1.0]], [[1.0]], [[0.0]], 1e-3)
        assert hinf_norm(g).value == pytest.approx(1.0 / (1.0 - abs(a)), rel=TOL)


def test_peak_gain_refines_every_local_maximum():
    """Two resonances; the higher one is the *lower* on the grid: refining only the grid's
    maximum would return the wrong peak."""
    g1 = ct.tf([10.0**2], [1, 2 * 0.05 * 10.0, 10.0**2])
    g2 = ct.tf([100.0**2], [1, 2 * 0.02 * 100.0, 100.0**2])
    g = ct.ss(g1 + g2)
    w = np.geomspace(1.0, 1e3, 60)

    def mag(x):
        return np.abs(ct.frequency_response(g, np.atleast_1d(x)).complex).ravel()

    p = peak_gain(mag, w)
    assert p.value == pytest.approx(_dense_peak(g, top=1e3), rel=1e-8)
    assert p.value == pytest.approx(hinf_norm(g).value, rel=TOL)


@pytest.fixture(scope="module")
def publication():
    return Config()  # σ = 1000 rad/s, 200 Hz velocity filter (Sect. 3)


def test_publication_observer_family_ms_and_noise_gain(publication):
    """The publication's observer over the family: Ms of every member and the noise gain, as
    `observer_metrics` reports them, against the independent dense computation. The θ×0.7,
    delay+1 member's resonance near 99 Hz is the sharp one (a 400-point grid gave 13.80)."""
    loops = _family_loops(publication)
    ms_ref, noise_ref = [], []
    for name, loop, cl, cl_pid in loops:
        ms_ref.append(_dense_peak(sensitivity(loop)))
        noise_ref.append(_dense_peak(cl, 1, 2) / _dense_peak(cl_pid, 1, 2))
        assert hinf_norm(sensitivity(loop)).value == pytest.approx(ms_ref[-1], rel=TOL), name
    m = observer_metrics(publication)
    assert m["ms_family"] == pytest.approx(max(ms_ref), rel=TOL)
    assert m["noise_gain"] == pytest.approx(max(noise_ref), rel=TOL)
    assert max(ms_ref) > 14.0  # the sharp member: the grid's 13.80 would fail the comparison above


def test_loop_margins_peaks_are_norms(publication):
    """`loop_margins`' Ms and Mt (the gate's) on the sharp member equal the independent peaks."""
    name, loop, _, _ = next(x for x in _family_loops(publication) if x[0] == "θ×0.70, delay+1, DOB")
    lm = loop_margins(loop)
    assert lm.sensitivity_peak == pytest.approx(_dense_peak(sensitivity(loop)), rel=TOL)
    assert lm.complementary_peak == pytest.approx(_dense_peak(complementary_sensitivity(loop)), rel=TOL)
    assert 95.0 < lm.sensitivity_peak_hz < 103.0


def _dense_noise_gain(config: Config) -> float:
    """Independent peak of the PD law's noise gain √(1 + |Q·G·N_r|²/(1 − |λ|²)) over the family:
    `convergence.learning_factor_parts` (Q, G_ILC, λ; not the synthesis' vectorised kernel) on a
    40 000-point log grid to Nyquist, then a 20 001-point zoom of ±2 steps around the maximum."""
    from mlrt_design.design.convergence import learning_factor_parts
    from mlrt_design.design.family import plant_family

    nyq = 0.5 / config.actuation.sample_time * (1 - 1e-9)

    def gain(m, f):
        q, g, lam = learning_factor_parts(m.config, f, m.reference_response("z", f))
        return np.sqrt(1 + np.abs(q * g * m.reference_response("z", f)) ** 2 / (1 - np.abs(lam) ** 2))

    best = 0.0
    for m in plant_family(config, "z"):
        f = np.geomspace(1e-3, nyq, 40_000)
        y = gain(m, f)
        i = int(np.argmax(y))
        fz = np.geomspace(f[max(i - 2, 0)], f[min(i + 2, f.size - 1)], 20_001)
        best = max(best, float(y.max()), float(gain(m, fz).max()))
    return best


def test_pd_law_noise_gain_is_the_refined_peak():
    """`pd_metrics`' noise gain (what the learning-law synthesis is verified against and `tune`
    reports) is the refined peak over the family, to 1e-9 of the independent dense sweep, for a
    fast law whose noise gain peaks in the loop's band (the tuned default's parameters)."""
    from mlrt_design.design.pd_law import pd_metrics

    cfg = Config().replace(ilc={"law": "pd", "k_p": 0.809, "k_d": -9.11e-5, "lead": 1, "q_cutoff_hz": 17.4})
    m = pd_metrics(cfg, lifted=False)
    ref = _dense_noise_gain(cfg)
    assert m.noise_gain == pytest.approx(ref, rel=1e-9)


def test_convergence_norm_is_the_refined_peak_of_a_coarse_grid():
    """The gate's ‖Q(1 − N_r·G_ILC)‖∞ (`convergence.convergence_norm`) from a 60-point grid equals the
    peak of an independent 200 000-point sweep with a zoom (`learning_factor_parts`) to 1e-9, on
    the sampled loop with the observer and on the θ × 1.3 member."""
    from mlrt_design.design.convergence import convergence_norm, learning_factor_parts, reference_response

    cfg = Config()
    nyq = 0.5 / cfg.actuation.sample_time * (1 - 1e-9)
    for kw in ({"observer": True}, {"theta_scale": 1.3}):

        def lam(f, kw=kw):
            return np.abs(
                learning_factor_parts(cfg, f, reference_response(cfg, "z", f, sampled=True, **kw))[2]
            )

        f = np.geomspace(1e-3, nyq, 200_000)
        y = lam(f)
        i = int(np.argmax(y))
        fz = np.geomspace(f[max(i - 2, 0)], f[min(i + 2, f.size - 1)], 20_001)
        ref = max(float(y.max()), float(lam(fz).max()))
        norm = convergence_norm(cfg, "z", np.geomspace(1e-3, nyq, 60), sampled=True, **kw)[0]
        assert norm.norm == pytest.approx(ref, rel=1e-9)
