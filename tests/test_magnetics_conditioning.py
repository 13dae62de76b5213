"""Rank and conditioning of Γ over the working range, the pole-count rule, force constants.

The pole-count rule (`pole_count_rank`, derived from the 8-point harmonics of the phase
patterns) is checked against an independent computation: the numerical rank (SVD) of the
first-harmonic stand-in `synthetic_gamma` for every p, and of the magnetic model for rank-
deficient pole counts that the configuration rejects (built by bypassing its validation).
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from test_magnetics_allocation import synthetic_gamma

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics.conditioning import (
    RANK_RTOL,
    conditioning_from_samples,
    evaluate_gamma,
    force_constants,
    gamma_conditioning,
    pole_count_rank,
    torque_radius,
    working_range_poses,
    wrench_scaling,
)

R_C = 0.08  # the default coils' mean radius [m]


def _numerical_rank(gamma):
    sv = np.linalg.svd(wrench_scaling(R_C) @ gamma, compute_uv=False)
    return int(np.sum(sv > RANK_RTOL * sv[0]))


# -- the pole-count rule ------------------------------------------------------------------
@pytest.mark.parametrize("p", range(1, 25))
def test_pole_count_rule_predicts_the_rank_of_a_first_harmonic_gamma(p):
    """The rule's bound is the rank the stand-in actually has at every γ (zero tilt, centred)."""
    fn = synthetic_gamma(pole_pairs=p)
    poses = np.zeros((5, 6))
    poses[:, 2] = 3.0e-3
    poses[:, 5] = np.linspace(0.0, 2 * math.pi / p, 5, endpoint=False) + 0.013
    ranks = {_numerical_rank(g) for g in evaluate_gamma(fn, poses)}
    rule = pole_count_rank(p)
    assert ranks == {rule.fundamental_bound}
    # the pole-count rule (docs/assumptions.md): full rank exactly when p mod 8 ∈ {2, 6} (for the + − + winding, at every p ≤ 24)
    assert (rule.fundamental_bound == 6) == (p % 8 in (2, 6))
    assert (rule.explanation == "") == (p % 8 in (2, 6))


def test_explanation_derives_the_rank_loss():
    rule = pole_count_rank(16, segments_per_pole_pair=4)
    assert rule.fundamental_bound == rule.harmonics_bound == 3
    text = rule.explanation
    assert "p mod 8 = 0" in text and "rank Γ ≤ 3" in text and "{2, 6}" in text
    assert "only a cosine" in text and "same pattern" in text  # harmonic 0 degenerate; 7 ≡ −1
    # p = 4: the + − + coils cancel harmonic 4 (F_z, T_z vanish), the rest spans 3, 5 ≡ −3
    four = pole_count_rank(4)
    assert four.fundamental_bound == 2 and "cancel harmonic 4" in four.explanation
    # odd p: the ring's harmonics 5p, −3p, … land in other classes and lift the bound weakly
    odd = pole_count_rank(7, segments_per_pole_pair=4)
    assert odd.fundamental_bound == 5 and odd.harmonics_bound == 6 and "weak directions" in odd.explanation
    # 8 segments per wavelength: every harmonic n·p (n ≡ 1 mod 8) aliases to the fundamental's class
    assert pole_count_rank(7, segments_per_pole_pair=8).harmonics_bound == 5


def test_conditioning_of_samples_reports_rank_and_explanation():
    poses = working_range_poses(Config())
    good = conditioning_from_samples(
        evaluate_gamma(synthetic_gamma(14), poses), poses, torque_radius=R_C, pole_rule=pole_count_rank(14, 4)
    )
    assert good.rank == 6 and good.explanation == "" and math.isfinite(good.max_condition_number)
    # the worst κ really is the largest over the samples (independent: numpy's cond per pose)
    kappa = np.linalg.cond(wrench_scaling(R_C) @ evaluate_gamma(synthetic_gamma(14), poses))
    assert good.max_condition_number == pytest.approx(kappa.max(), rel=1e-9)
    np.testing.assert_array_equal(good.worst_pose, poses[np.argmax(kappa)])

    poses_16 = np.array([[0, 0, 3e-3, 0, 0, g] for g in (0.0, 0.05, 0.1)])
    bad = conditioning_from_samples(
        evaluate_gamma(synthetic_gamma(16), poses_16),
        poses_16,
        torque_radius=R_C,
        pole_rule=pole_count_rank(16, 4),
    )
    assert bad.rank == 3 and bad.max_condition_number == math.inf and "p mod 8 = 0" in bad.explanation
    data = json.loads(json.dumps(bad.to_dict(), allow_nan=False))
    assert data["rank"] == 3 and data["max_condition_number"] is None and data["expected_rank"] == 3


def test_unexplained_rank_loss_is_said_so():
    poses = np.array([[0, 0, 3e-3, 0, 0, 0.0]])
    g = np.array(synthetic_gamma(14)(poses[0]))
    g[:, 7] = g[:, 6]  # three pairs of phases made identical: 5 distinct columns, rank ≤ 5
    g[:, 5] = g[:, 4]
    g[:, 3] = g[:, 2]
    res = conditioning_from_samples(g[None], poses, torque_radius=R_C, pole_rule=pole_count_rank(14, 4))
    assert res.rank == _numerical_rank(g) <= 5 and res.expected_rank == 6
    assert "does not explain" in res.explanation


def test_working_range_poses_cover_the_grid_and_a_period(default_config):
    poses = working_range_poses(default_config, turn_samples=8)
    wr = default_config.working_range
    assert np.any(np.all(poses == [0, 0, wr.nominal_gap, 0, 0, 0], axis=1))
    corner = [wr.xy_max, -wr.xy_max, wr.gap_min, wr.tilt_max, -wr.tilt_max, -wr.turn_max]
    assert np.any(np.all(np.isclose(poses, corner, rtol=0, atol=1e-15), axis=1))
    period = 2 * math.pi / default_config.magnets.pole_pairs
    turns = np.unique(poses[:, 5])
    assert turns.min() == -wr.turn_max and turns.max() == pytest.approx(period * 7 / 8)
    # 3 values per coordinate (0 among them), then the period's 8 turns at the 3 centred gaps
    # (γ = 0 shared with the grid): 3⁶ + 3·7 poses; "grid" sweeps at all 3⁵ other points
    assert poses.shape == (3**6 + 3 * 7, 6)
    assert working_range_poses(default_config, turn_samples=8, turn_scan="grid").shape == (3**6 + 3**5 * 7, 6)


def test_bad_input_names_the_parameter():
    with pytest.raises(MlrtInputError, match="`gammas`"):
        conditioning_from_samples(np.zeros((2, 8, 6)), np.zeros((2, 6)), torque_radius=R_C)
    with pytest.raises(MlrtInputError, match="`poses`"):
        conditioning_from_samples(np.zeros((2, 6, 8)), np.zeros((3, 6)), torque_radius=R_C)
    with pytest.raises(MlrtInputError, match="`config`"):
        gamma_conditioning({"magnets": {}})
    with pytest.raises(MlrtInputError, match="`pole_pairs`"):
        pole_count_rank(0)


# -- force constants on the stand-in: closed form -----------------------------------------
def test_force_constants_closed_form_on_the_stand_in(default_config):
    """Stand-in: phase i's F_z = A·Re(e^{ip(φ_i−γ)}·Σ_q s_q e^{ipqπ/12}), so its peak is A·|Σ|."""
    p, gap = default_config.magnets.pole_pairs, default_config.working_range.nominal_gap
    fc = force_constants(default_config, wrench_matrix=synthetic_gamma(p, amplitude=1.4))
    winding = abs(sum(s * np.exp(1j * p * q * math.pi / 12) for q, s in enumerate((1, -1, 1))))
    amplitude = 1.4 * math.exp(-p / R_C * gap)  # the stand-in's decay over the air gap
    # 64 samples per electrical period: the sampled peak of a sinusoid is ≥ cos(π/64) = 0.9988 of it
    assert fc.peak_vertical_force_constant == pytest.approx(amplitude * winding, rel=1.3e-3)
    assert fc.peak_vertical_force_constant <= amplitude * winding * (1 + 1e-12)
    assert fc.peak_torque_constant_z == pytest.approx(R_C * amplitude * winding, rel=1.3e-3)
    g = np.array(synthetic_gamma(p, amplitude=1.4)(fc.pose))
    np.testing.assert_allclose(g @ fc.levitation_currents, [0, 0, fc.weight, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(g @ fc.weight_torque_currents, [0, 0, fc.weight, 0, 0, 1.45], atol=1e-9)
    json.dumps(fc.to_dict(), allow_nan=False)


# -- the magnetic model ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def magnetics():
    from mlrt_design import magnetics as module

    return module


def test_default_gamma_full_rank_and_well_conditioned(default_config, magnetics):
    res = gamma_conditioning(default_config)
    assert res.rank == 6 and res.expected_rank == 6 and res.explanation == ""
    # sane: κ ≥ 1 by definition; below the design check's own limit (config.checks, 100)
    assert (
        1.0
        < res.nominal_condition_number
        <= res.max_condition_number
        < default_config.checks.condition_number_max
    )
    # independent path: numpy's wrench_matrix at the reported worst pose, numpy's cond
    g = magnetics.wrench_matrix(res.worst_pose, default_config, exact=True)
    assert np.linalg.cond(wrench_scaling(torque_radius(default_config)) @ g) == pytest.approx(
        res.max_condition_number, rel=1e-9
    )
    json.dumps(res.to_dict(), allow_nan=False)


def _unchecked_config(pole_pairs: int, n_segments: int) -> Config:
    """A Config with a pole count that validation rejects (p mod 8 ∉ {2, 6}), for the rank test.

    MagnetRing itself accepts it; only Config.__post_init__ refuses, so the ring is swapped in
    after construction with object.__setattr__ (the dataclass is frozen).
    """
    config = Config()
    ring = dataclasses.replace(config.magnets, pole_pairs=pole_pairs, n_segments=n_segments)
    object.__setattr__(config, "magnets", ring)
    return config


# one ring per rank-deficient residue, p mod 8 = 0 and 4, each with 4 segments per pole pair as
# the default ring; p = 4 rather than 12 for the second: the same residue, and its Magpylib kernel
# costs a third (16 segments, not 48)
@pytest.mark.parametrize(("p", "segments"), [(8, 32), (4, 16)])
def test_rank_deficient_pole_count_on_the_magnetic_model(magnetics, p, segments):
    config = _unchecked_config(p, segments)
    fn = magnetics.wrench_matrix_function(config)
    poses = np.array([[0, 0, 3e-3, 0, 0, g] for g in (0.0, 0.03, 0.1)])
    res = conditioning_from_samples(
        evaluate_gamma(fn, poses),
        poses,
        torque_radius=torque_radius(config),
        pole_rule=pole_count_rank(p, segments // p),
    )
    assert res.rank == 3 == res.expected_rank
    assert f"p mod 8 = {p % 8}" in res.explanation


def test_force_constants_of_the_magnetic_model(default_config, magnetics):
    """docs/assumptions.md (the assumed geometry's own estimate, not a measurement): about 3–4 N/A vertical force and
    0.25–0.3 N·m/A torque about z per phase; weight plus 1.45 N·m under 2 A of minimum-norm
    current. An estimate, so the bands are broad (a factor ~1.5 each way): they catch a model
    off by a unit or a geometry slip, not a few per cent."""
    fc = force_constants(default_config)
    assert 2.0 < fc.peak_vertical_force_constant < 6.0
    assert 0.15 < fc.peak_torque_constant_z < 0.5
    assert fc.weight_torque_current_norm < 3.0
    # "under 2 A" read as the largest phase current (the amplifier's view); as a 2-norm it would
    # contradict the same estimate's 3–4 N/A (8 phases cannot share 24.5 N at < 2 A rms-sum)
    assert float(np.max(np.abs(fc.weight_torque_currents))) < 2.0
    g = magnetics.wrench_matrix(fc.pose, default_config, exact=True)
    # rounding of the pseudoinverse of a 6×8 matrix with κ < 100
    np.testing.assert_allclose(g @ fc.weight_torque_currents, [0, 0, fc.weight, 0, 0, 1.45], atol=1e-9)


# -- the geometry figure (mlrt_design.plotting.geometry) -------------------------------------
def test_geometry_figure_shows_every_segment_and_coil(default_config, magnetics):
    from matplotlib.patches import PathPatch, Wedge

    from mlrt_design.magnetics import coils, magnet_segments
    from mlrt_design.plotting.geometry import plot_geometry

    fig = plot_geometry(default_config, magnet_segments(default_config), coils(default_config))
    ring, stator, section = fig.axes[:3]
    wedges = [p for p in ring.patches if isinstance(p, Wedge)]
    assert len(wedges) == default_config.magnets.n_segments
    # the default pattern repeats up, tangential, down, tangential: 14 of each axial colour
    colours = [tuple(w.get_facecolor()) for w in wedges]
    assert len(set(colours)) == 3 and all(colours.count(c) in (14, 28) for c in set(colours))
    assert sum(isinstance(p, PathPatch) for p in stator.patches) == 24
    labels = sorted(t.get_text() for t in stator.texts if t.get_text()[:1].isdigit())
    expected = sorted(f"{i}{s}" for i in range(1, 9) for s in ("+", "−", "+"))
    assert labels == expected
    assert section.get_xlabel() == "r [mm]" and section.get_ylabel() == "z [mm]"


def test_turn_sweep_is_the_svd_of_the_scaled_model(default_config):
    """turn_sweep: at each sampled (gap, γ) the singular values equal numpy's SVD of
    diag(1,1,1,1/r_c,1/r_c,1/r_c)·wrench_matrix(pose) (an independent evaluation path: the numpy
    wrapper of the model vs the mapped compiled Function); 1e-9 relative — the same model, rounding only."""
    from mlrt_design.magnetics import turn_sweep, wrench_matrix
    from mlrt_design.magnetics.conditioning import torque_radius, wrench_scaling

    sweep = turn_sweep(default_config, samples=8)
    assert sweep.singular_values.shape == (3, 8, 6)
    scale = wrench_scaling(torque_radius(default_config))
    for g, k in ((0, 0), (1, 3), (2, 7)):
        pose = (0.0, 0.0, sweep.gaps[g], 0.0, 0.0, sweep.gamma[k])
        ref = np.linalg.svd(scale @ wrench_matrix(pose, default_config, exact=True), compute_uv=False)
        np.testing.assert_allclose(sweep.singular_values[g, k], ref, rtol=1e-9)
    assert np.all(sweep.condition_number >= 1.0)
    json.dumps(sweep.to_dict(), allow_nan=False)
    assert sweep.gamma[-1] < 2 * np.pi / default_config.magnets.pole_pairs
