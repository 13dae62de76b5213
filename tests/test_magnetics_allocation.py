"""Current allocation (Eq. 6): minimum-norm pseudoinverse, the bounded QP, CasADi/C forms.

Most tests use `synthetic_gamma` below — a first-harmonic stand-in with the machine's layout
(8 phases × 3 coils at 15° pitch, winding +, −, +, p pole pairs) — so they isolate the
allocation from the field model; the magnetic model itself appears where named.
Independent references: numpy's SVD pseudoinverse, scipy.optimize.lsq_linear (bounded least
squares, a trust-region reflective solver unrelated to the cvxpy/Clarabel QP) and
scipy.optimize.minimize (SLSQP) for the minimum-norm tie-break.
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import lsq_linear, minimize

from mlrt_design import _codegen
from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics.allocation import (
    allocate,
    allocate_with_gamma,
    allocation_function,
    pseudoinverse_allocation,
)
from mlrt_design.magnetics.compiled import compile_function

LIMIT = 4.0


def _rotation(a, b, g):
    """R = Rz(γ)·Ry(β)·Rx(α) (the frame convention of docs/assumptions.md)."""
    rx = ca.vertcat(
        ca.horzcat(1, 0, 0), ca.horzcat(0, ca.cos(a), -ca.sin(a)), ca.horzcat(0, ca.sin(a), ca.cos(a))
    )
    ry = ca.vertcat(
        ca.horzcat(ca.cos(b), 0, ca.sin(b)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(b), 0, ca.cos(b))
    )
    rz = ca.vertcat(
        ca.horzcat(ca.cos(g), -ca.sin(g), 0), ca.horzcat(ca.sin(g), ca.cos(g), 0), ca.horzcat(0, 0, 1)
    )
    return rz @ ry @ rx


def synthetic_gamma(pole_pairs=14, amplitude=1.4, depth=4.0e-3, radius=0.08, signs=(1, -1, 1)):
    """First-harmonic Γ: each coil feels amplitude·exp(−k·depth_m)·(sin(pφ) e_θ + cos(pφ) e_z) per A.

    φ is the coil centre's azimuth in the mover frame, depth_m its depth below the ring's lower
    face, k = p/radius; torque r × F about the pose origin. Not the machine's field model: a
    smooth, pose-dependent stand-in with the stator's symmetry (so the pole-count rule holds).
    """
    p = pole_pairs
    k = p / radius
    pose = ca.SX.sym("pose", 6)
    rot = _rotation(pose[3], pose[4], pose[5])
    columns = []
    for i in range(8):
        column = ca.SX.zeros(6)
        for q, sign in enumerate(signs):
            phi = i * math.pi / 4 + q * math.pi / 12
            centre = ca.DM([radius * math.cos(phi), radius * math.sin(phi), -depth])
            d = rot.T @ (centre - pose[0:3])  # coil centre in the mover frame
            phi_m = ca.atan2(d[1], d[0])
            scale = sign * amplitude * ca.exp(k * (d[2] + depth))
            force_m = scale * ca.vertcat(
                -ca.sin(phi_m) * ca.sin(p * phi_m), ca.cos(phi_m) * ca.sin(p * phi_m), ca.cos(p * phi_m)
            )
            force = rot @ force_m
            column += ca.vertcat(force, ca.cross(rot @ d, force))
        columns.append(column)
    return ca.Function("wrench_matrix", [pose], [ca.horzcat(*columns)], ["pose"], ["gamma"])


NOMINAL = np.array([0.0, 0.0, 3.0e-3, 0.0, 0.0, 0.0])
POSES = [
    NOMINAL,
    np.array([0.4e-3, -0.7e-3, 2.6e-3, 1.5e-3, -0.8e-3, 0.07]),
    np.array([-1.0e-3, 1.0e-3, 3.5e-3, -2.0e-3, 2.0e-3, -0.1]),
]


@pytest.fixture(scope="module")
def gamma_fn():
    return synthetic_gamma()


def _gamma(fn, pose):
    return np.array(fn(pose), dtype=float)


# -- unconstrained: the pseudoinverse ---------------------------------------------------------
@pytest.mark.parametrize("pose", POSES, ids=["nominal", "offset", "corner"])
def test_pseudoinverse_reproduces_the_wrench_inside_the_limit(gamma_fn, pose):
    wrench = np.array([0.3, -0.2, 24.5, 0.02, -0.03, 1.45])  # weight of 2.5 kg plus the §4 torque step
    result = allocate(wrench, pose, Config(), wrench_matrix=gamma_fn)
    g = _gamma(gamma_fn, pose)
    assert result.method == "pseudoinverse" and not result.limited and result.saturated_phases == ()
    assert np.max(np.abs(result.currents)) < LIMIT
    # rounding of an 8-column least-squares solve of a matrix with κ ~ 10: 1e-9 relative is loose
    np.testing.assert_allclose(g @ result.currents, wrench, rtol=0, atol=1e-9 * np.linalg.norm(wrench))
    np.testing.assert_allclose(result.wrench_error, 0.0, atol=1e-9 * np.linalg.norm(wrench))
    # minimum norm: no component along Γ's null space (independent: scipy's null space basis)
    np.testing.assert_allclose(null_space(g).T @ result.currents, 0.0, atol=1e-10)
    np.testing.assert_allclose(result.currents, np.linalg.pinv(g) @ wrench, rtol=1e-9, atol=1e-12)


# -- the bounded QP ---------------------------------------------------------------------------
def _bounded_lsq(g, w, limit):
    """Independent reference: scipy's bounded least squares (trust-region reflective)."""
    ref = lsq_linear(g, w, bounds=(-limit, limit), method="trf", tol=1e-12, lsmr_tol="auto", max_iter=10_000)
    assert ref.success
    return ref.x


@pytest.mark.parametrize(
    "wrench",
    [
        np.array([0.0, 0.0, 120.0, 0.0, 0.0, 0.0]),  # far beyond the vertical authority
        np.array([15.0, -10.0, 60.0, 1.0, -0.5, 6.0]),  # every axis, several phases saturate
        np.array([0.0, 0.0, 24.5, 0.0, 0.0, 9.0]),  # torque about z beyond the limit
    ],
    ids=["vertical", "mixed", "torque"],
)
@pytest.mark.parametrize("pose", POSES[:2], ids=["nominal", "offset"])
def test_qp_respects_the_limit_and_reaches_the_bounded_optimum(gamma_fn, wrench, pose):
    g = _gamma(gamma_fn, pose)
    result = allocate(wrench, pose, Config(), wrench_matrix=gamma_fn)
    pinv = np.linalg.pinv(g) @ wrench
    assert np.max(np.abs(pinv)) > LIMIT  # the case is one where the limit binds
    assert result.limited and result.method == "qp"
    np.testing.assert_allclose(result.unconstrained_currents, pinv, rtol=1e-9)
    # Clarabel's interior point stops at ~1e-8 relative gaps: a hair outside the box is rounding
    assert np.max(np.abs(result.currents)) <= LIMIT * (1 + 1e-9)
    assert result.saturated_phases and all(
        abs(abs(result.currents[k]) - LIMIT) < 1e-5 for k in result.saturated_phases
    )
    np.testing.assert_allclose(result.wrench_error, g @ result.currents - wrench, atol=1e-12)
    qp_error = np.linalg.norm(result.wrench_error)
    clip_error = np.linalg.norm(g @ np.clip(pinv, -LIMIT, LIMIT) - wrench)
    assert qp_error <= clip_error  # also guaranteed by the safeguard; optimality: lsq_linear below
    ref_error = np.linalg.norm(g @ _bounded_lsq(g, wrench, LIMIT) - wrench)
    # both solvers converge to 1e-8 or better in the objective; 1e-6 relative leaves margin
    assert qp_error == pytest.approx(ref_error, rel=1e-6, abs=1e-9)


def test_qp_reaches_a_feasible_wrench_with_the_smallest_currents(gamma_fn):
    """W inside the current box but Γ⁺·W outside it: zero error, and the minimum-norm I in the box."""
    g = _gamma(gamma_fn, POSES[1])
    rng = np.random.default_rng(7)
    for _ in range(1000):
        target = rng.uniform(-0.98 * LIMIT, 0.98 * LIMIT, 8)
        wrench = g @ target
        if np.max(np.abs(np.linalg.pinv(g) @ wrench)) > LIMIT:
            break
    else:
        pytest.fail("no feasible wrench with a saturating pseudoinverse found")
    result = allocate_with_gamma(wrench, g, LIMIT)
    assert result.limited and result.method == "qp"
    np.testing.assert_allclose(result.wrench_error, 0.0, atol=1e-6 * np.linalg.norm(wrench))
    assert np.linalg.norm(result.currents) <= np.linalg.norm(target) + 1e-6
    # independent tie-break: SLSQP on min ‖I‖² s.t. Γ·I = W, |I| ≤ limit, started from `target`
    ref = minimize(
        lambda i: i @ i,
        target,
        jac=lambda i: 2 * i,
        constraints=[{"type": "eq", "fun": lambda i: g @ i - wrench, "jac": lambda i: g}],
        bounds=[(-LIMIT, LIMIT)] * 8,
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert ref.success
    # both solve the same strictly convex problem to ~1e-8: the minimiser agrees to 1e-4 A
    np.testing.assert_allclose(result.currents, ref.x, atol=1e-4)


def test_weighted_qp_matches_weighted_bounded_least_squares(gamma_fn):
    g = _gamma(gamma_fn, NOMINAL)
    wrench = np.array([15.0, -10.0, 60.0, 1.0, -0.5, 6.0])
    weights = np.array([1.0, 1.0, 1.0, 12.5, 12.5, 12.5])  # torques as forces at 80 mm
    result = allocate_with_gamma(wrench, g, LIMIT, weights=weights)
    ref = _bounded_lsq(weights[:, None] * g, weights * wrench, LIMIT)
    err = np.linalg.norm(weights * result.wrench_error)
    assert err == pytest.approx(np.linalg.norm(weights * (g @ ref - wrench)), rel=1e-6)
    # the weighting changes the answer: the unweighted optimum is worse in the weighted norm
    plain = allocate_with_gamma(wrench, g, LIMIT)
    assert np.linalg.norm(weights * plain.wrench_error) > err * (1 + 1e-3)


def test_result_to_dict_is_json_safe(gamma_fn):
    import json

    result = allocate([0, 0, 200.0, 0, 0, 0], NOMINAL, wrench_matrix=gamma_fn)
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert data["limited"] is True and data["method"] == "qp" and len(data["currents"]) == 8
    assert data["saturated_phases"] == list(result.saturated_phases)


# -- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"wrench": np.zeros(5)}, "`wrench`"),
        ({"wrench": [0, 0, math.nan, 0, 0, 0]}, "`wrench`"),
        ({"wrench": "up"}, "`wrench`"),
        ({"pose": np.zeros((2, 3))}, "`pose`"),
        ({"pose": [0, 0, math.inf, 0, 0, 0]}, "`pose`"),
        ({"params": {"mass": 2.5}}, "`params`"),
        ({"current_limit": -1.0}, "`current_limit`"),
        ({"current_limit": math.nan}, "`current_limit`"),
        ({"weights": [1, 1, 1, 0, 1, 1]}, "`weights`"),
        ({"wrench_matrix": np.zeros((6, 8))}, "`wrench_matrix`"),
    ],
)
def test_bad_input_names_the_parameter(gamma_fn, kwargs, name):
    args = {"wrench": np.zeros(6), "pose": NOMINAL, "params": None, "wrench_matrix": gamma_fn} | kwargs
    with pytest.raises(MlrtInputError, match=name):
        allocate(args.pop("wrench"), args.pop("pose"), args.pop("params"), **args)


def test_bad_gamma_names_the_parameter():
    with pytest.raises(MlrtInputError, match="`gamma`"):
        allocate_with_gamma(np.zeros(6), np.zeros((8, 6)), LIMIT)
    with pytest.raises(MlrtInputError, match="`gamma`"):
        pseudoinverse_allocation(ca.SX.sym("g", 8, 6), ca.SX.sym("w", 6))


# -- CasADi and C forms ---------------------------------------------------------------------
def test_casadi_allocation_is_the_pseudoinverse(gamma_fn):
    fn = allocation_function(wrench_matrix=gamma_fn)
    assert fn.name_in() == ["pose", "wrench"] and fn.name_out() == ["currents", "gamma"]
    wrench = np.array([0.3, -0.2, 24.5, 0.02, -0.03, 1.45])
    for pose in POSES:
        currents, gamma = fn(pose, wrench)
        g = _gamma(gamma_fn, pose)
        np.testing.assert_array_equal(np.array(gamma), g)
        # Γᵀ(ΓΓᵀ)⁻¹ squares κ (~10² here): 1e-10 relative still leaves margin over rounding
        np.testing.assert_allclose(
            np.array(currents).ravel(), np.linalg.pinv(g) @ wrench, rtol=1e-10, atol=1e-12
        )


def test_compiled_allocation_matches_the_vm(gamma_fn):
    fn = allocation_function(wrench_matrix=gamma_fn)
    if _codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    compiled, backend = compile_function(fn)
    assert backend == "c"
    wrench = np.array([1.0, 2.0, 24.5, 0.1, -0.1, 1.45])
    for pose in POSES:
        for a, b in zip(compiled(pose, wrench), fn(pose, wrench), strict=True):
            # same operations in C as in the VM, compiled with -O1 (no fast-math): rounding only
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-14)


def test_vm_fallback_warns(gamma_fn, monkeypatch):
    monkeypatch.setattr(_codegen, "compiler", lambda: None)
    fn = allocation_function(wrench_matrix=gamma_fn)
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        compiled, backend = compile_function(fn)
    assert backend == "vm" and compiled is fn


def test_buffered_function_matches_the_plain_call(gamma_fn):
    """Zero-copy buffer calls return what CasADi's ordinary call returns, shapes included."""
    from mlrt_design.magnetics.compiled import BufferedFunction

    fn = allocation_function(wrench_matrix=gamma_fn)
    kernel = BufferedFunction(fn)
    wrench = np.array([1.0, 2.0, 24.5, 0.1, -0.1, 1.45])
    for pose in POSES:
        currents, gamma = kernel(pose, wrench)
        assert currents.shape == (8,) and gamma.shape == (6, 8)
        ref_i, ref_g = fn(pose, wrench)
        np.testing.assert_array_equal(currents, np.array(ref_i).ravel())
        np.testing.assert_array_equal(gamma, np.array(ref_g))
    first = kernel(POSES[0], wrench)[0]
    kernel(POSES[1], 2 * wrench)
    np.testing.assert_array_equal(first, kernel(POSES[0], wrench)[0])  # results are copies
    with pytest.raises(TypeError):
        kernel(POSES[0])


# -- on the magnetic model --------------------------------------------------------------------
def test_allocation_on_the_magnetic_model(default_config):
    """allocate() and the compiled kernel on the real Γ, against numpy's pinv and lsq_linear."""
    from mlrt_design import magnetics
    from mlrt_design.magnetics.allocation import allocation_kernel

    pose = POSES[1]
    g = magnetics.wrench_matrix(pose, default_config, exact=True)
    weight = default_config.mass.mass * default_config.mass.gravity
    hold = np.array([0.0, 0.0, weight, 0.0, 0.0, 1.45])
    result = allocate(hold, pose, default_config, exact=True)
    assert result.method == "pseudoinverse"
    np.testing.assert_allclose(g @ result.currents, hold, atol=1e-9 * weight)
    currents, gamma = allocation_kernel(default_config)(pose, hold)
    # the compiled Γ is the same model; Γᵀ(ΓΓᵀ)⁻¹ vs SVD pinv agree to rounding (κ² ~ 10)
    np.testing.assert_allclose(gamma, g, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(currents, np.linalg.pinv(g) @ hold, rtol=1e-10, atol=1e-12)
    big = np.array([20.0, -15.0, 3 * weight, 1.0, -0.8, 4.0])
    bounded = allocate(big, pose, default_config, exact=True)
    assert bounded.limited and np.max(np.abs(bounded.currents)) <= LIMIT * (1 + 1e-9)
    ref = _bounded_lsq(g, big, LIMIT)
    assert np.linalg.norm(bounded.wrench_error) == pytest.approx(np.linalg.norm(g @ ref - big), rel=1e-6)
