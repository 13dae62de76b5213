"""The publication's experiments (Sect. 4): names, indices, references, disturbances, seeded randomness."""

import math

import casadi as ca
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.sim import SCENARIO_NAMES, get_scenario
from mlrt_design.sim.scenarios import (
    external_force,
    foam_random_force,
    held_disturbance,
    reference,
    reference_rate,
)

CFG = Config()


def test_names_and_indices_are_the_publications():
    assert SCENARIO_NAMES == (
        "track1-none",
        "track1-step",
        "track1-complex",
        "track1-polyfoam",
        "track2-none",
        "track2-step",
        "track2-complex",
        "circle",
    )
    assert [get_scenario(n).index for n in SCENARIO_NAMES] == [1, 2, 3, 4, 1, 2, 3, 0]
    assert get_scenario("circle").coupled and not get_scenario("track1-none").coupled
    with pytest.raises(MlrtInputError, match="`scenario` must be one of"):
        get_scenario("track3-none")


def test_references_are_the_publications():
    t = np.array([0.0, 0.5, 1.5, 0.1])
    z = reference(get_scenario("track1-none"), t, CFG)[2]
    assert np.allclose(z, 3e-3 + 0.5e-3 * np.sin(np.pi * t))
    g = reference(get_scenario("track2-step"), t, CFG)[5]
    assert np.allclose(g, 0.1 * np.sin(np.pi * t))
    c = reference(get_scenario("circle"), t, CFG)
    assert np.allclose(np.hypot(c[0], c[1]), 0.6e-3)
    assert np.allclose(c[0], 0.6e-3 * np.cos(5 * np.pi * t))
    # the rates are the exact derivatives (central difference, O(h²) ≈ 1e-9 relative)
    for name in ("track1-none", "track2-none", "circle"):
        s, h = get_scenario(name), 1e-6
        numeric = (reference(s, [0.3 + h], CFG)[:, 0] - reference(s, [0.3 - h], CFG)[:, 0]) / (2 * h)
        assert np.allclose(reference_rate(s, 0.3, CFG), numeric, rtol=1e-7, atol=1e-12)


def _force(axis, q, t, kind):
    qs, ts = ca.SX.sym("q"), ca.SX.sym("t")
    expr = external_force(
        axis, CFG.simulation.polyfoam, qs, 0.0, ts, 0.0, 0.0, float(kind == "complex"), float(kind == "foam")
    )
    return float(ca.Function("f", [qs, ts], [expr])(q, t))


def test_complex_disturbances_evaluate_the_formulas():
    # hand evaluation of the complex disturbance (Sect. 4) at z = 3.2 mm, t = 0.3 s (z_p in mm, arccot(x) = atan(1/x) for x > 0)
    zp, t = 3.2, 0.3
    f_ref = math.sin(2 * zp) + math.sin(4 * math.pi * t) + math.atan(1 / zp) + math.exp(-zp)
    assert _force("z", zp * 1e-3, t, "complex") == pytest.approx(f_ref, rel=1e-14)
    g = -0.07
    bracket = (
        math.sin(2 * math.pi * t + math.pi / 2)
        + math.cos(3 * g + math.pi / 2)
        + math.exp(-10 * g)
        + math.atan(20 * g)
        + 30 * g**2
        + math.sin(math.pi * t)
        + 1.5
    )
    assert _force("gamma", g, t, "complex") == pytest.approx(bracket * 600e-3, rel=1e-14)  # N·mm → N·m


def test_foam_pushes_down_only_in_contact():
    foam = CFG.simulation.polyfoam
    assert _force("z", foam.contact_height - 1e-4, 0.0, "foam") == 0.0
    depth = 0.7e-3
    assert _force("z", foam.contact_height + depth, 0.0, "foam") == pytest.approx(-foam.stiffness * depth)


def test_step_is_on_from_5_to_6_s():
    t = np.arange(24000) * 1e-3
    d = held_disturbance(get_scenario("track1-step"), t, CFG)
    assert np.count_nonzero(d) == 1000 and d[5000] == 1.5 and d[4999] == 0.0 and d[6000] == 0.0
    assert held_disturbance(get_scenario("track2-step"), t, CFG)[5500] == pytest.approx(1.45)
    assert not np.any(held_disturbance(get_scenario("track1-complex"), t, CFG))


def test_foam_random_force_is_seeded_band_limited_and_scaled():
    a = foam_random_force(24000, CFG, np.random.default_rng(5))
    b = foam_random_force(24000, CFG, np.random.default_rng(5))
    c = foam_random_force(24000, CFG, np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.sqrt(np.mean(a**2)) == pytest.approx(CFG.simulation.polyfoam.random_rms, rel=1e-12)
    spectrum = np.abs(np.fft.rfft(a)) ** 2
    f = np.fft.rfftfreq(a.size, 1e-3)
    # a 2nd-order low-pass at 5 Hz keeps > 90 % of the power below 15 Hz (white noise: 3 %)
    assert spectrum[f < 15].sum() / spectrum.sum() > 0.9
