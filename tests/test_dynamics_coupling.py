"""The interaction measures and the coupling analysis over the working range (Eq. 6–8).

The analysis runs with the machine's magnetic model and with the first-harmonic stand-in of
tests/test_dynamics_rigid_body.py (same layout and symmetry); the closed forms asserted here
hold for both.
"""

import json
import math

import numpy as np
import pytest
from test_dynamics_rigid_body import harmonic_gamma

from mlrt_design import dynamics as dy


def test_perron_interaction_closed_forms(default_config):
    """ρ_PF of a 2×2 is √|g12·g21 / (g11·g22)|; of a triangular matrix 0; of I 0."""
    g = np.array([[2.0, 0.3], [-0.5, 4.0]])
    assert dy.perron_interaction(g) == pytest.approx(math.sqrt(0.3 * 0.5 / 8.0), rel=1e-12)
    assert dy.perron_interaction(np.triu(np.arange(1.0, 37.0).reshape(6, 6))) == pytest.approx(0, abs=1e-12)
    assert dy.perron_interaction(np.eye(6)) == 0
    assert np.isinf(dy.perron_interaction(np.array([[0.0, 1.0], [1.0, 1.0]])))


def test_perron_interaction_ignores_units(default_config):
    """Unchanged by any diagonal input and output scaling (the axes' units), batched too."""
    rng = np.random.default_rng(default_config.simulation.seed)
    g = rng.normal(size=(5, 6, 6)) + 1j * rng.normal(size=(5, 6, 6)) + 4 * np.eye(6)
    d_out, d_in = np.exp(rng.normal(size=6) * 3), np.exp(rng.normal(size=6) * 3)
    scaled = d_out[:, None] * g * d_in[None, :]
    np.testing.assert_allclose(dy.perron_interaction(scaled), dy.perron_interaction(g), rtol=1e-10)
    assert dy.perron_interaction(g).shape == (5,)


def test_axis_interaction_closed_forms(default_config):
    """Row ratios max_j≠i |G_ij|·c_j / (|G_ii|·c_i) by hand on a plant 1/θ with two couplings.

    G_αβ = 0.1·G_αα (torque → torque: c cancels, ratio 0.1); G_xα = a (torque → x): ratio
    a·r_c / G_xx with r_c = 80 mm the coils' mean radius.
    """
    cfg = default_config
    theta = np.diag(dy.inertia_matrix(cfg))
    g = np.diag(1.0 / theta).astype(complex)
    g[3, 4] = -0.1j / theta[3]
    g[0, 3] = 0.5
    scale = dy.command_scale(cfg)
    radius = 0.5 * (cfg.coils.r_inner + cfg.coils.r_outer)
    np.testing.assert_allclose(scale, [1, 1, 1, radius, radius, radius])
    ratio, partner = dy.axis_interaction(g, scale)
    np.testing.assert_allclose(ratio, [0.5 * radius * theta[0], 0, 0, 0.1, 0, 0], rtol=1e-12, atol=1e-15)
    assert partner[0] == 3 and partner[3] == 4
    # batched, and a zero diagonal is an infinite ratio (no SISO loop on that axis)
    g[5, 5] = 0
    ratio, _ = dy.axis_interaction(np.stack([g, g]), scale)
    assert ratio.shape == (2, 6) and np.isinf(ratio[0, 5])


def test_working_range_grid_spans_the_range(default_config):
    wr = default_config.working_range
    poses = dy.working_range_grid(default_config, 2)
    assert poses.shape == (64, 6)
    np.testing.assert_allclose(
        poses.max(axis=0), [wr.xy_max, wr.xy_max, wr.gap_max, wr.tilt_max, wr.tilt_max, wr.turn_max]
    )
    np.testing.assert_allclose(
        poses.min(axis=0), [-wr.xy_max, -wr.xy_max, wr.gap_min, -wr.tilt_max, -wr.tilt_max, -wr.turn_max]
    )


@pytest.fixture(scope="module", params=["harmonic", "magnetic"])
def gamma(request, default_config):
    if request.param == "harmonic":
        return harmonic_gamma(default_config)
    from mlrt_design.magnetics import wrench_matrix_function

    return wrench_matrix_function(default_config)


@pytest.fixture(scope="module")
def result(default_config, gamma):
    return dy.coupling_analysis(default_config, gamma, grid_points=2)


@pytest.mark.parametrize(
    "scheme, frame", [("fixed", "stator"), ("tracking", "stator"), ("tracking", "mover")]
)
def test_grid_evaluation_is_the_decoupled_plant(default_config, gamma, scheme, frame):
    """The analysis linearises through a first-order Taylor model of Γ (its value and Jacobian
    at the pose, compiled once); `decoupled_plant` differentiates through Γ itself. At a turned,
    tilted, off-centre corner with the pose error δ both must give the same A, B (round-off;
    1e-9 of each block's largest entry).
    """
    from mlrt_design.dynamics.coupling import _batched, _gamma_and_jacobian, _local_functions

    cfg = default_config
    wr = cfg.working_range
    pose = np.array([wr.xy_max, -wr.xy_max, wr.gap_max, -wr.tilt_max, wr.tilt_max, wr.turn_max])
    delta = dy.default_pose_error(cfg)
    sys = dy.decoupled_plant(cfg, gamma, scheme=scheme, torque_frame=frame, pose=pose, pose_error=delta)
    evaluate = _gamma_and_jacobian(gamma)
    alloc_pose = dy.nominal_pose(cfg) if scheme == "fixed" else pose + delta
    g_p, g_a = _batched(evaluate, 1, pose[None]), _batched(evaluate, 1, alloc_pose[None])
    local = _local_functions(cfg, scheme, frame, "rigid")
    state = np.concatenate([pose, np.zeros(6)])
    h = _batched(local, 1, state[None], np.zeros((1, 6)), delta[None], pose[None], *g_p, *g_a)[0][0]
    command0 = np.linalg.solve(h, dy.weight_wrench(cfg))
    a, b = _batched(local, 1, state[None], command0[None], delta[None], pose[None], *g_p, *g_a)[3:]
    np.testing.assert_allclose(a[0], sys.A, rtol=0, atol=1e-9 * np.max(np.abs(sys.A[6:, :6])))
    np.testing.assert_allclose(b[0], sys.B, rtol=0, atol=1e-9 * np.max(np.abs(sys.B)))


def test_coupling_result_is_json_and_consistent(default_config, result):
    """to_dict is JSON; the nominal stiffness ratios are K_ii/(θ_i·ω_c²) of `magnetic_stiffness`."""
    d = json.loads(json.dumps(result.to_dict()))
    assert set(d["schemes"]) == {"fixed", "tracking", "tracking_mover_torques"}
    assert d["n_poses"] == 64
    theta = np.diag(dy.inertia_matrix(default_config))
    omega_c = 2 * math.pi * default_config.pid.crossover_hz
    np.testing.assert_allclose(result.stiffness_ratio, np.diag(result.stiffness) / (theta * omega_c**2))
    table = json.loads(json.dumps(result.table()))
    assert [row["axis"] for row in table] == list(dy.AXES)
    assert {row["partner"] for row in table} <= set(dy.AXES)
    np.testing.assert_allclose([row["theta"] for row in table], theta)
    pm = math.radians(default_config.pid.phase_margin_deg)
    # |t| at crossover of a loop with |L| = 1 and phase −180° + PM
    assert result.complementary_sensitivity_crossover == pytest.approx(
        abs(1 / (1 + np.exp(1j * (pm - math.pi))))
    )


def test_allocation_must_track_the_turn(default_config, result):
    """A fixed Γ⁺(p₀) at γ = ±0.1 rad is p·γ = 1.4 rad of electrical angle off: the produced
    wrench is far from the commanded one. Tracking the pose (with the one-sample error δ)
    keeps the allocation within 1 % gain and interaction (δγ·p ≈ 5 mrad electrical).
    """
    fixed, tracking = result.schemes["fixed"], result.schemes["tracking"]
    assert fixed.allocation_interaction > 0.5
    assert tracking.allocation_interaction < 0.01
    assert tracking.allocation_gain_error < 0.01
    assert tracking.hold_current_max < default_config.actuation.current_limit


def test_kinematic_tilt_coupling_and_its_removal(default_config, result):
    """With stator-frame torques the α–β pair couples by tan γ at the turned corners (closed form,
    test_dynamics_plant); the Perron root of the whole plant is at least that of any principal
    submatrix (monotonicity of the Perron root), so ≥ tan(turn_max) up to the δ effects (1 %).
    Rotating the torque commands leaves only the allocation's own interaction (< 1 %).
    """
    tan_turn = math.tan(default_config.working_range.turn_max)
    tracking, rotated = result.schemes["tracking"], result.schemes["tracking_mover_torques"]
    assert tracking.plant_interaction_crossover > 0.99 * tan_turn
    assert rotated.plant_interaction_crossover < 0.01
    assert result.decentralized_margin("tracking_mover_torques") > result.decentralized_margin("tracking") > 0
    # the same per axis: the α and β rows see each other through tan γ, the rest stay small
    rows = {row["axis"]: row for row in result.table("tracking")}
    for axis, partner in (("alpha", "beta"), ("beta", "alpha")):
        assert rows[axis]["off_diagonal_ratio"] > 0.99 * tan_turn and rows[axis]["partner"] == partner
    assert all(row["off_diagonal_ratio"] < 0.01 for row in result.table("tracking_mover_torques"))
