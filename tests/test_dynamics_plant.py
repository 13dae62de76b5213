"""Equilibrium, magnetic stiffness and the decoupled plant (Eq. 5–8).

Every test runs twice: with the machine's magnetic model
(`mlrt_design.magnetics.wrench_matrix_function` at the default configuration, docs/assumptions.rst) and
with the first-harmonic stand-in of tests/test_dynamics_rigid_body.py, which has the same
layout and symmetry and a closed-form field; the structure asserted here (symmetry of I₀ and
K, the field decay, the closed forms of the allocation loop) must hold for both.
"""

import math

import casadi as ca
import numpy as np
import pytest
from test_dynamics_rigid_body import harmonic_gamma

from mlrt_design import dynamics as dy


@pytest.fixture(scope="module", params=["harmonic", "magnetic"])
def model(request, default_config):
    """(name, Γ function, numpy Γ(pose)) of the model under test."""
    if request.param == "harmonic":
        fn = harmonic_gamma(default_config)
        return "harmonic", fn, lambda pose: np.array(fn(pose), dtype=float)
    from mlrt_design.magnetics import wrench_matrix, wrench_matrix_function

    return (
        "magnetic",
        wrench_matrix_function(default_config),
        lambda pose: wrench_matrix(pose, default_config, exact=True),
    )


@pytest.fixture(scope="module")
def gamma(model):
    return model[1]


@pytest.fixture(scope="module")
def eq(default_config, gamma):
    return dy.equilibrium(default_config, gamma)


@pytest.fixture(scope="module")
def stiffness(default_config, gamma, eq):
    return dy.magnetic_stiffness(default_config, gamma, pose=eq.pose, currents=eq.currents)


def test_equilibrium_currents_hold_the_weight(default_config, gamma, eq):
    """Γ(p₀)·I₀ = W_g to round-off (Γ has full rank 6), inside the ±4 A limit, and at rest."""
    weight = default_config.mass.mass * default_config.mass.gravity
    np.testing.assert_allclose(eq.residual, 0, atol=1e-9 * weight)
    assert eq.within_limit and eq.max_abs_current < default_config.actuation.current_limit
    xdot = np.array(dy.rigid_body_function(default_config, gamma)(eq.state, eq.currents, np.zeros(6))).ravel()
    np.testing.assert_allclose(xdot, 0, atol=1e-9)


def test_equilibrium_currents_share_the_machine_symmetry(eq):
    """Rz(π) maps the ring onto itself (p even) and phase i onto i + 4, Rz(π/2) maps the ring
    onto its negative (p·π/2 = 7π) and phase i onto i + 2; W_g is invariant under both, so the
    unique min-norm I₀ satisfies I₀[i+4] = I₀[i] and I₀[i+2] = −I₀[i]. Tolerance 2 % of
    max |I₀|: the magnetic model's stated accuracy.
    """
    i0 = eq.currents
    tol = 0.02 * np.max(np.abs(i0))
    np.testing.assert_allclose(np.roll(i0, -4), i0, atol=tol)
    np.testing.assert_allclose(np.roll(i0, -2), -i0, atol=tol)


def test_stiffness_matches_finite_differences_of_the_numpy_map(model, eq, stiffness):
    """K by CasADi AD vs central differences of the numpy Γ (`magnetics.wrench_matrix`) times I₀.

    Steps 1 µm / 10 µrad: truncation ~h²·∂³W ≈ (k·h)² ≈ 3e-8 relative (k = p/r ≈ 200 /m);
    tolerance 1e-4 of each column's largest entry.
    """
    wrench_matrix = model[2]
    steps = np.array([1e-6] * 3 + [1e-5] * 3)
    fd = np.empty((6, 6))
    for j in range(6):
        dp = np.zeros(6)
        dp[j] = steps[j]
        fd[:, j] = (wrench_matrix(eq.pose + dp) - wrench_matrix(eq.pose - dp)) @ eq.currents / (2 * steps[j])
    for j in range(6):
        np.testing.assert_allclose(stiffness[:, j], fd[:, j], rtol=0, atol=1e-4 * np.max(np.abs(fd[:, j])))


def test_stiffness_has_the_machine_symmetry(stiffness):
    """Structure of K = ∂(Γ(p)·I₀)/∂p at p₀ from the symmetries of ring, coils and I₀:

    - Rz(π) (x, y, α, β → −) leaves the system invariant: no coupling between {z, γ} and
      {x, y, α, β};
    - Rz(π/2) too (see the currents test): K_xx = K_yy, K_αα = K_ββ, K_xβ = −K_yα, K_xα = K_yβ;
    - the Lorentz wrench at fixed currents is the gradient of the co-energy Σ I_i·Ψ_i(p), and
      the torque at p₀ is zero, so K is symmetric (K_ij and K_ji share units: N/rad = N·m/m).
    Entries are compared on the scale √(|K_ii|·|K_jj|) of their pair; tolerance 2 %, the
    magnetic model's stated accuracy.
    """
    k = stiffness
    d = np.abs(np.diag(k))
    scale = np.sqrt(np.outer(d, d))
    odd, even = [0, 1, 3, 4], [2, 5]
    assert np.all(np.abs(k[np.ix_(odd, even)]) < 0.02 * scale[np.ix_(odd, even)])
    assert np.all(np.abs(k[np.ix_(even, odd)]) < 0.02 * scale[np.ix_(even, odd)])
    assert abs(k[0, 0] - k[1, 1]) < 0.02 * scale[0, 1]
    assert abs(k[3, 3] - k[4, 4]) < 0.02 * scale[3, 4]
    assert abs(k[0, 4] + k[1, 3]) < 0.02 * scale[0, 4]
    assert abs(k[0, 3] - k[1, 4]) < 0.02 * scale[0, 3]
    assert np.all(np.abs(k - k.T) < 0.02 * scale + 1e-9)


def test_vertical_stiffness_is_the_field_decay(default_config, stiffness):
    """K_zz ≈ −k·m·g: the force per ampere decays like exp(−k·z), k = p/r between the coils'
    outer and inner radii (the ring's fundamental; 143–226 /m at the defaults). Higher
    harmonics decay faster, so the band is widened by 20 % upward and 10 % downward.
    """
    cfg = default_config
    weight = cfg.mass.mass * cfg.mass.gravity
    p = cfg.magnets.pole_pairs
    decay = -stiffness[2, 2] / weight
    assert 0.9 * p / cfg.coils.r_outer < decay < 1.2 * p / cfg.coils.r_inner


def test_linearisation_contains_the_stiffness(default_config, gamma, eq, stiffness):
    """A's acceleration–pose block is M⁻¹·K and B's current block M⁻¹·Γ(p₀) (Eq. 5 at p₀)."""
    sys = dy.linearize(default_config, gamma, at=eq)
    m_inv = np.linalg.inv(dy.inertia_matrix(default_config))
    np.testing.assert_allclose(sys.A[6:, :6], m_inv @ stiffness, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sys.A[:6, 6:], np.eye(6))
    g0 = np.array(gamma(eq.pose)).astype(float)
    np.testing.assert_allclose(sys.B[6:, :8], m_inv @ g0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sys.B[6:, 8:], m_inv, rtol=1e-12)


def test_fixed_allocation_siso_gain_error_is_bounded_by_the_stiffness(default_config, gamma, stiffness):
    """Fixed allocation at p₀: G(s) = (M s² − K)⁻¹, so θ_i·(jω_c)²·G_ii = [(I + N)⁻¹]_ii with
    N = M⁻¹K/ω_c². For ρ = ρ(|N|) < 1 (Perron root: the smallest ∞-norm over axis scalings),
    |[(I + N)⁻¹]_ii − 1| ≤ ρ/(1 − ρ) and |[(I + N)⁻¹]_ii − 1 + N_ii| ≤ ρ²/(1 − ρ). Both bounds
    come from the stiffness alone; the response comes from the state-space model.
    """
    cfg = default_config
    omega_c = 2 * math.pi * cfg.pid.crossover_hz
    theta = np.diag(dy.inertia_matrix(cfg))
    n = np.linalg.inv(dy.inertia_matrix(cfg)) @ stiffness / omega_c**2
    rho = float(np.max(np.abs(np.linalg.eigvals(np.abs(n)))))
    assert rho < 0.5  # the SISO picture at ω_c needs the stiffness to be small against θ·ω_c²
    sys = dy.decoupled_plant(cfg, gamma, scheme="fixed")
    g = sys(1j * omega_c)
    siso = np.diag(g) * theta * (1j * omega_c) ** 2
    assert np.all(np.abs(siso - 1) <= rho / (1 - rho))
    assert np.all(np.abs(siso - 1 + np.diag(n)) <= rho**2 / (1 - rho))


def test_tracking_allocation_cancels_the_stiffness(default_config, gamma):
    """Γ(p)·Γ⁺(p) = I identically, so with the allocation at the true pose each axis is exactly
    1/(θ s²) at p₀ (kinematic terms vanish at rest with zero tilt and turn): round-off only.
    """
    cfg = default_config
    sys = dy.decoupled_plant(cfg, gamma, scheme="tracking")
    omega_c = 2 * math.pi * cfg.pid.crossover_hz
    g = sys(1j * omega_c) * (1j * omega_c) ** 2
    np.testing.assert_allclose(g, np.linalg.inv(dy.inertia_matrix(cfg)), rtol=1e-7, atol=1e-9)
    assert sys.input_labels == list(dy.COMMAND_NAMES) and sys.output_labels == list(dy.AXES)


def test_turned_table_couples_tilt_axes_by_tan_gamma(default_config, gamma):
    """At turn γ a stator-frame torque T_x acts on the mover's axes as Rz(γ)ᵀ·T (α, β are the
    mover's tilts), so the α–β pair has ρ_PF = |tan γ| (I_x = I_y) and everything else
    decouples; rotating the commands into the mover frame removes it (closed form).
    """
    cfg = default_config
    turn = cfg.working_range.turn_max
    pose = [0, 0, cfg.working_range.nominal_gap, 0, 0, turn]
    omega_c = 2 * math.pi * cfg.pid.crossover_hz
    stator = dy.decoupled_plant(cfg, gamma, pose=pose)(1j * omega_c)
    mover = dy.decoupled_plant(cfg, gamma, pose=pose, torque_frame="mover")(1j * omega_c)
    assert dy.perron_interaction(stator) == pytest.approx(math.tan(turn), rel=1e-6)
    assert dy.perron_interaction(mover) < 1e-6


def test_model_error_gain_is_seen_by_the_allocation(default_config, gamma):
    """A true Γ 3 % stronger than the model: H = 1.03·I, so every SISO gain is 3 % high and
    nothing couples (closed form)."""
    cfg = default_config
    pose = ca.MX.sym("pose", 6)
    strong = ca.Function("wrench_matrix", [pose], [1.03 * gamma(pose)], ["pose"], ["gamma"])
    sys = dy.decoupled_plant(cfg, strong, allocation_wrench_matrix=gamma)
    omega_c = 2 * math.pi * cfg.pid.crossover_hz
    g = sys(1j * omega_c) * (1j * omega_c) ** 2
    np.testing.assert_allclose(g, 1.03 * np.linalg.inv(dy.inertia_matrix(cfg)), rtol=1e-7, atol=1e-9)


def test_axis_plants_are_the_diagonal_of_the_decoupled_plant(default_config, gamma):
    """`axis_plant` (Eq. 7, 1/(θ s²)) is what the 6-DOF model with tracking allocation gives on
    its diagonal at p₀, over two decades around the crossover (round-off only: both are exact
    double integrators there, see test_tracking_allocation_cancels_the_stiffness).
    """
    cfg = default_config
    sys = dy.decoupled_plant(cfg, gamma)
    omegas = 2 * math.pi * cfg.pid.crossover_hz * np.logspace(-1, 1, 5)
    full = np.array([sys(1j * w) for w in omegas])
    for k, axis in enumerate(dy.AXES):
        plant = dy.axis_plant(cfg, axis)
        assert plant.input_labels == ["u"] and plant.output_labels == ["y"]
        siso = np.array([complex(plant(1j * w)) for w in omegas])
        np.testing.assert_allclose(full[:, k, k], siso, rtol=1e-7)
        np.testing.assert_allclose(siso * (1j * omegas) ** 2 * dy.axis_inertia(cfg, axis), 1, rtol=1e-12)


@pytest.fixture(scope="module")
def magnetic_gamma(default_config):
    from mlrt_design.magnetics import wrench_matrix_function

    return wrench_matrix_function(default_config)


def test_translational_stiffness_is_traceless(default_config, magnetic_gamma):
    """Earnshaw for current loops: with the currents held, Σ_j ∂F_j/∂p_j = −∫ J·(∇ × B) dV = 0
    at any pose, for any currents and any quadrature nodes, because the magnets' field is
    curl-free where the coils are (no free currents there). So a restoring vertical stiffness
    (K_zz < 0) comes with lateral stiffness of the opposite sign, K_xx + K_yy = −K_zz.
    Tolerance 2 % of the largest translational diagonal entry, the magnetic model's stated
    accuracy. The harmonic stand-in is not
    the force of a field, so this test uses the magnetic model only.
    """
    cfg = default_config
    gamma = magnetic_gamma
    rng = np.random.default_rng(cfg.simulation.seed)
    wr = cfg.working_range
    poses = [
        dy.nominal_pose(cfg),
        np.array([wr.xy_max, -wr.xy_max, wr.gap_min, wr.tilt_max, -wr.tilt_max, wr.turn_max]),
    ]
    for pose in poses:
        currents = rng.uniform(-2, 2, size=8)
        k = dy.magnetic_stiffness(cfg, gamma, pose=pose, currents=currents)
        assert abs(np.trace(k[:3, :3])) < 0.02 * np.max(np.abs(np.diag(k)[:3]))
