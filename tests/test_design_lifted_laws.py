"""Norm-optimal ILC in lifted form: the closed form, its per-direction contraction, the family check.

References: the closed form u+ = Q_u·u + L·e is checked against the dense matrices of its
definition (H = w_e·N_rᵀN_r + (w_Δ + w_u)·I solved by LAPACK), independent of the matrix-free
CG path; agreement to 1e-10 relative (the CG stops at a 1e-13 residual, H's condition number
is ~20).
"""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design.convergence import lifted_loop_matrix
from mlrt_design.design.laws import predicted_trial_errors
from mlrt_design.design.lifted_laws import (
    lifted_law_norms,
    lifted_loop,
    norm_optimal_design,
    norm_optimal_law,
)
from mlrt_design.errors import MlrtInputError

N = 400


def _dense(cfg, axis="x", n=N, observer=False):
    w = cfg.ilc.norm_optimal
    nr = lifted_loop_matrix(cfg, axis, n, observer=observer)
    h = w.weight_error * nr.T @ nr + (w.weight_change + w.weight_input) * np.eye(n)
    lmat = w.weight_error * np.linalg.solve(h, nr.T)
    qmat = np.linalg.solve(h, w.weight_error * nr.T @ nr + w.weight_change * np.eye(n))
    return nr, lmat, qmat


@pytest.mark.parametrize("observer", [False, True])
def test_closed_form_is_the_dense_definition(observer):
    cfg = Config().replace(ilc={"norm_optimal": {"q_filter": False}})
    nr, lmat, qmat = _dense(cfg, observer=observer)
    law = norm_optimal_law(cfg, "x", N, observer=observer)
    np.testing.assert_array_equal(law.loop.matrix(), nr)  # the law's N_r is lifted_loop_matrix
    rng = np.random.default_rng(2)
    u, e = rng.standard_normal((2, N))
    np.testing.assert_allclose(law.update(u, e), qmat @ u + lmat @ e, rtol=1e-10, atol=1e-12)


def test_per_direction_contraction_is_the_lifted_map():
    """λ_i = w_Δ/(w_e σ_i² + w_Δ + w_u) are the eigenvalues of the nominal map Q_u − L·N_r (= w_Δ·H⁻¹)."""
    cfg = Config().replace(ilc={"norm_optimal": {"q_filter": False}})
    nr, lmat, qmat = _dense(cfg)
    design = norm_optimal_design(cfg, "x", N)
    assert design.to_dict()["contraction_max"] == pytest.approx(design.contraction.max())
    assert "contraction" in design._repr_html_() and design.method
    eig = np.sort(np.linalg.eigvalsh(0.5 * ((qmat - lmat @ nr) + (qmat - lmat @ nr).T)))
    np.testing.assert_allclose(eig, np.sort(design.contraction), rtol=1e-9, atol=1e-12)
    # and the error along U_i after K trials is ρ_i + λ_i^K(1 − ρ_i) of e_0's (from rest)
    u_svd, s, _ = np.linalg.svd(nr)
    np.testing.assert_allclose(s, design.singular_values, rtol=1e-9, atol=1e-12)
    e0 = u_svd[:, 3] * 1e-6
    u, e = np.zeros(N), e0
    for _ in range(4):
        u = qmat @ u + lmat @ e
        e = e0 - nr @ u
    assert u_svd[:, 3] @ e == pytest.approx(design.error_ratio(4)[3] * 1e-6, rel=1e-8)


def test_robust_monotonic_convergence_over_the_family():
    """σ̄ of the filtered law's trial map below 1 on every family member and trial length (measured
    0.73 worst on z), and the unfiltered law is not robust: the check can fail."""
    norms = lifted_law_norms(Config(), "z")
    assert len(norms.norms) == 24 and norms.passed and norms.worst < 0.8
    assert norms.norms[("nominal", 400)] < 1.0
    d = norms.to_dict()
    assert d["passed"] and d["worst"] == norms.worst and len(d["norms"]) == 24
    assert f"{norms.worst:.4g}" in norms._repr_html_()
    # without the robustness filter the law inverts N_r at the observer loop's 100 Hz peak of the
    # member θ×0.7, one more sample of delay (measured σ̄ = 4.9): that member is outside
    import scipy.sparse.linalg as spla

    from mlrt_design.design.family import plant_family

    raw = Config().replace(ilc={"norm_optimal": {"q_filter": False}})
    member = next(m for m in plant_family(raw, "z") if m.name == norms.worst_case[0])
    plant = lifted_loop(member.config, "z", N, observer=True, theta_scale=member.theta_scale)
    op = norm_optimal_law(raw, "z", N, observer=True).trial_map(plant)
    assert spla.svds(op, k=1, return_singular_vectors=False, tol=1e-6)[0] > 1.5


def test_lifted_loop_command_channel_and_input_errors():
    cfg = Config()
    y = lifted_loop(cfg, "z", 50)
    u = lifted_loop(cfg, "z", 50, output="u")
    # steady state of the reference → command channel is 0 (the plant is a double integrator)
    assert abs(u.h.sum()) < 1e-3 * np.abs(u.h).max() * 50 and y.h[0] == 0.0
    with pytest.raises(MlrtInputError, match="`output` must be one of"):
        lifted_loop(cfg, "z", 50, output="force")
    with pytest.raises(MlrtInputError, match="`e0` must be"):
        predicted_trial_errors(cfg, "z", np.array([np.nan, 1.0]), 2)
    with pytest.raises(MlrtInputError, match="`ilc.norm_optimal.weight_change` must be"):
        Config().replace(ilc={"norm_optimal": {"weight_change": 0.0}})
    with pytest.raises(MlrtInputError, match="`ilc.norm_optimal.q_filter` must be true or false"):
        Config().replace(ilc={"norm_optimal": {"q_filter": "yes"}})
    with pytest.raises(MlrtInputError, match="`ilc.constrained.command_fraction` must be"):
        Config().replace(ilc={"constrained": {"command_fraction": 1.5}})
