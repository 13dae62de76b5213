"""Rigid-body dynamics (Eq. 5) on synthetic current–wrench maps, against closed forms.

These tests do not depend on the magnetic model: they use a constant Γ or a first-harmonic
analytic Γ (below) that has the machine's layout (8 phases of 3 coils, p pole pairs) and is
smooth in all six pose coordinates, so they isolate the dynamics from the field model.
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import null_space

from mlrt_design import dynamics as dy
from mlrt_design.errors import MlrtInputError


def harmonic_gamma(config, amplitude=10.0, depth=4.0e-3):
    """First-harmonic Γ: each coil feels exp(−k·gap)·(sin(pφ) e_θ + cos(pφ) e_z) per ampere
    (`test_sim_synthetic.harmonic_gamma` without per-coil errors). Not the machine's field
    model — a smooth, pose-dependent, full-rank stand-in with the same symmetry."""
    from test_sim_synthetic import harmonic_gamma as stand_in

    return stand_in(config, amplitude=amplitude, depth=depth)


@pytest.fixture(scope="module")
def gamma(default_config):
    return harmonic_gamma(default_config)


def _run(step, state, currents, wrench, n):
    x = np.asarray(state, dtype=float)
    for _ in range(n):
        x = np.array(step(x, currents, wrench), dtype=float).ravel()
    return x


def test_function_interface(default_config, gamma):
    f = dy.rigid_body_function(default_config, gamma)
    assert f.name() == "rigid_body"
    assert f.name_in() == ["state", "currents", "wrench_ext"]
    assert f.name_out() == ["state_dot"]
    assert (f.size_in(0), f.size_in(1), f.size_in(2), f.size_out(0)) == ((12, 1), (8, 1), (6, 1), (12, 1))
    step = dy.rigid_body_step(default_config, 1e-3, gamma, substeps=2)
    assert step.name_out() == ["state_next"]


def test_free_fall_with_zero_current(default_config, gamma):
    """Zero current: the closed form z = z₀ + v₀t − g t²/2, uniform x, y and spin γ.

    RK4 integrates polynomials of degree ≤ 4 exactly, so only round-off remains (1e-12).
    """
    cfg = default_config
    x0 = np.array([1e-4, -2e-4, 3e-3, 0, 0, 0.05, 1e-3, 2e-3, 0.01, 0, 0, 0.3])
    step = dy.rigid_body_step(cfg, 1e-3, gamma)
    t = 0.1
    x = _run(step, x0, np.zeros(8), np.zeros(6), 100)
    g = cfg.mass.gravity
    expected = x0.copy()
    expected[0:6] += x0[6:12] * t
    expected[2] -= 0.5 * g * t**2
    expected[8] -= g * t
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("rotation", ["rigid", "eq5"])
def test_constant_gamma_maps_wrench_through_mass_and_inertia(default_config, rotation):
    """Constant Γ, at rest: p̈ = M⁻¹·(Γ·I + W_ext) − g·e_z, in closed form.

    At α = β = 0 and turn γ the exact rigid body gives η̈ = Rz(γ)ᵀ·I⁻¹·T (torque expressed on
    the mover's axes; I_x = I_y so the inertia commutes with Rz); Eq. 5 gives I⁻¹·T.
    """
    cfg = default_config
    rng = np.random.default_rng(cfg.simulation.seed)
    gamma = rng.normal(size=(6, 8)) * np.array([3, 3, 3, 0.3, 0.3, 0.3])[:, None]
    currents = rng.uniform(-2, 2, size=8)
    w_ext = rng.normal(size=6)
    turn = 0.08
    state = np.array([2e-4, -1e-4, 3.1e-3, 0, 0, turn] + [0] * 6)
    xdot = np.array(dy.rigid_body_function(cfg, gamma, rotation=rotation)(state, currents, w_ext)).ravel()
    wrench = gamma @ currents + w_ext
    m = cfg.mass
    np.testing.assert_allclose(xdot[6:9], wrench[:3] / m.mass - [0, 0, m.gravity], rtol=1e-13, atol=1e-13)
    angular = wrench[3:] / np.array([m.inertia_x, m.inertia_y, m.inertia_z])
    if rotation == "rigid":
        c, s = math.cos(turn), math.sin(turn)
        angular = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ angular
    np.testing.assert_allclose(xdot[9:12], angular, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(xdot[0:6], state[6:12])


def test_torque_free_symmetric_top(default_config, gamma):
    """Gyroscopic terms: I_x = I_y, no torque ⇒ (ω_x + iω_y)(t) = ω⊥·e^{iλt}, λ = (I_z − I_x)ω_z/I_x.

    (Euler's equations of the free symmetric top, e.g. Landau & Lifshitz, Mechanics §33.)
    The angular momentum R·I·ω is conserved too. Gravity is cancelled by an external force.
    RK4 at 1 ms with λ ≈ 15 rad/s: global error ~ (λh)⁴ ≈ 5e-8 relative; tolerance 1e-6.
    """
    cfg = default_config
    m = cfg.mass
    assert m.inertia_x == m.inertia_y
    inertia = np.array([m.inertia_x, m.inertia_y, m.inertia_z])
    omega0 = np.array([0.02, -0.01, 20.0])  # body rates at α = β = 0 equal the angle rates
    x0 = np.concatenate([[0, 0, 3e-3, 0, 0, 0], [0, 0, 0], omega0])
    hold = np.array([0, 0, m.mass * m.gravity, 0, 0, 0])
    step = dy.rigid_body_step(cfg, 1e-3, gamma)
    t = 0.2
    x = _run(step, x0, np.zeros(8), hold, 200)
    alpha, beta, turn = x[3:6]
    omega = np.array(dy.euler_rate_matrix(alpha, beta)).astype(float) @ x[9:12]
    lam = (m.inertia_z - m.inertia_x) * omega0[2] / m.inertia_x
    perp = (omega0[0] + 1j * omega0[1]) * np.exp(1j * lam * t)
    np.testing.assert_allclose(omega, [perp.real, perp.imag, omega0[2]], rtol=1e-6, atol=1e-8)
    rot = np.array(dy.rotation_matrix(alpha, beta, turn)).astype(float)
    np.testing.assert_allclose(rot @ (inertia * omega), inertia * omega0, rtol=1e-7)


def test_euler_rate_matrix_is_the_kinematics_of_r(default_config):
    """[ω_b]× = Rᵀ·Ṙ for R = Rz(γ)Ry(β)Rx(α); Ṙ by central differences (error ~h², h = 1e-6)."""
    eta = np.array([0.3, -0.2, 0.7])
    eta_dot = np.array([0.5, -1.1, 0.8])
    h = 1e-6

    def rot(e):
        return np.array(dy.rotation_matrix(*e)).astype(float)

    skew = rot(eta).T @ (rot(eta + h * eta_dot) - rot(eta - h * eta_dot)) / (2 * h)
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    np.testing.assert_allclose(
        omega, np.array(dy.euler_rate_matrix(eta[0], eta[1])).astype(float) @ eta_dot, atol=1e-9
    )
    np.testing.assert_allclose(skew + skew.T, 0, atol=1e-9)


def test_rk4_step_against_adaptive_integrator(default_config, gamma):
    """One 1 ms sample with held currents vs scipy's DOP853 at rtol 1e-13 (independent solver).

    Deliberately large accelerations (±1 A off the equilibrium: γ̈ ≈ 200 rad/s²). RK4 must
    show its order: halving the step divides the error by ~2⁴ (asserted ≥ 2^3.5), and one
    step per sample must already be accurate to 1e-10 m / rad (the sensors resolve 1e-7).
    """
    cfg = default_config
    eq = dy.equilibrium(cfg, gamma)
    rng = np.random.default_rng(cfg.simulation.seed)
    currents = eq.currents + rng.uniform(-1, 1, size=8)
    w_ext = np.array([0.5, -0.3, 1.0, 0.01, -0.02, 0.1])
    x0 = np.array([3e-4, -2e-4, 2.8e-3, 1e-3, -1.5e-3, 0.07, 5e-3, -9e-3, 2e-3, 0.01, -0.02, 0.3])
    f = dy.rigid_body_function(cfg, gamma)
    sol = solve_ivp(
        lambda _t, x: np.array(f(x, currents, w_ext)).ravel(),
        (0, 1e-3),
        x0,
        method="DOP853",
        rtol=1e-13,
        atol=1e-16,
    )
    reference = sol.y[:, -1]
    errors = []
    for substeps in (1, 2):
        x1 = np.array(dy.rigid_body_step(cfg, 1e-3, gamma, substeps=substeps)(x0, currents, w_ext)).ravel()
        errors.append(np.abs(x1 - reference))
    assert np.max(errors[0][:6]) < 1e-10
    for part in (slice(0, 6), slice(6, 12)):
        assert np.log2(np.max(errors[0][part]) / np.max(errors[1][part])) > 3.5


def test_linearisation_matches_finite_differences(default_config, gamma):
    """A, B of `linearize` (CasADi AD) vs central differences of the nonlinear Eq. 5.

    Step 1e-7 of each coordinate's natural scale; central-difference truncation ~h²·f‴ and
    round-off ~ε·f/h give a relative error ~1e-7; tolerance 1e-5 of each column's size.
    """
    cfg = default_config
    eq = dy.equilibrium(cfg, gamma)
    sys = dy.linearize(cfg, gamma)
    f = dy.rigid_body_function(cfg, gamma)
    z0 = np.concatenate([eq.state, eq.currents, np.zeros(6)])

    def rhs(z):
        return np.array(f(z[:12], z[12:20], z[20:])).ravel()

    scales = np.concatenate([[1e-3] * 3, [1e-3] * 3, [1e-2] * 6, [1.0] * 8, [1.0] * 6])
    jac = np.empty((12, 26))
    for j in range(26):
        dz = np.zeros(26)
        dz[j] = 1e-7 * scales[j]
        jac[:, j] = (rhs(z0 + dz) - rhs(z0 - dz)) / (2 * dz[j])
    ab = np.hstack([sys.A, sys.B])
    for j in range(26):
        size = np.max(np.abs(jac[:, j])) + 1e-12
        np.testing.assert_allclose(ab[:, j], jac[:, j], rtol=0, atol=1e-5 * size)
    assert sys.state_labels == list(dy.STATE_NAMES)
    assert sys.input_labels == list(dy.CURRENT_NAMES + dy.EXTERNAL_WRENCH_NAMES)
    assert sys.output_labels == list(dy.AXES)


def test_equilibrium_is_the_minimum_norm_hold(default_config, gamma):
    """Γ(p₀)·I₀ = W_g, and I₀ ⟂ null(Γ(p₀)) (the characterisation of the min-norm solution)."""
    cfg = default_config
    eq = dy.equilibrium(cfg, gamma)
    np.testing.assert_allclose(eq.residual, 0, atol=1e-10)
    g0 = np.array(gamma(eq.pose)).astype(float)
    np.testing.assert_allclose(null_space(g0).T @ eq.currents, 0, atol=1e-12)
    xdot = np.array(dy.rigid_body_function(cfg, gamma)(eq.state, eq.currents, np.zeros(6))).ravel()
    np.testing.assert_allclose(xdot, 0, atol=1e-12)
    d = eq.to_dict()
    assert d["within_limit"] is True and d["max_abs_current"] == pytest.approx(np.max(np.abs(eq.currents)))


def test_bad_inputs_name_the_parameter(default_config):
    with pytest.raises(MlrtInputError, match="wrench_matrix"):
        dy.rigid_body_function(default_config, np.zeros((6, 7)))
    x = ca.SX.sym("x", 3)
    with pytest.raises(MlrtInputError, match="wrench_matrix"):
        dy.rigid_body_function(default_config, ca.Function("g", [x], [ca.repmat(x, 2, 8)]))
    with pytest.raises(MlrtInputError, match="rotation"):
        dy.rigid_body_function(default_config, np.zeros((6, 8)), rotation="small")
    with pytest.raises(MlrtInputError, match="sample_time"):
        dy.rigid_body_step(default_config, 0.0, np.zeros((6, 8)))
    with pytest.raises(MlrtInputError, match="pose"):
        dy.equilibrium(default_config, np.ones((6, 8)), pose=[0, 0, float("nan"), 0, 0, 0])
