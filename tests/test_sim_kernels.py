"""Simulation kernels: the numpy call of a Function, median network, Chebyshev tables, current limit, Hermite sensor samples, RK4."""

import casadi as ca
import numpy as np
import pytest

from mlrt_design._codegen import compiled
from mlrt_design.sim._kernels import (
    NumpyCall,
    chebyshev_table,
    hermite,
    limit_currents,
    median,
    rk4,
    sensor_buffer_next,
)


@pytest.mark.parametrize("n", [1, 3, 5, 7, 9])
def test_median_network_equals_numpy(n):
    x = ca.SX.sym("x", n)
    f = ca.Function("m", [x], [median([x[i] for i in range(n)])])
    rng = np.random.default_rng(1)
    for _ in range(200):
        v = rng.standard_normal(n)
        assert float(f(v)) == np.median(v)  # a sorting network selects, it does not round


def test_chebyshev_table_meets_its_tolerance():
    # an analytic vector function like Γ along z: exponential decay with a periodic part
    def func(q):
        return np.array([np.exp(-175 * q), np.sin(56 * q) * np.exp(-q), 1.0 + 0.0 * q])

    table = chebyshev_table(func, -0.15, 0.15, tol=1e-9)
    q = np.linspace(-0.15, 0.15, 1001)
    exact = np.array([func(x) for x in q])
    approx = np.array([table(float(x)) for x in q])
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(approx - exact)) / scale < 1e-8  # the tail estimate is a bound up to a small factor
    sx = ca.SX.sym("q")
    f = ca.Function("t", [sx], [table(sx)])
    assert np.allclose(np.array(f(0.05)).ravel(), func(0.05), rtol=0, atol=1e-8 * scale)
    assert np.allclose(table(0.3), table(0.15))  # clamped, no extrapolation


def test_limit_current_scaling_is_the_largest_feasible():
    hold, cmd = ca.SX.sym("h", 8), ca.SX.sym("c", 8)
    s, cur = limit_currents(hold, cmd, 4.0)
    f = ca.Function("lim", [hold, cmd], [s, cur])
    rng = np.random.default_rng(2)
    for _ in range(300):
        h = rng.uniform(-2, 2, 8)
        c = rng.uniform(-6, 6, 8) * rng.uniform(0, 1)
        s_num, i_num = (np.array(v).ravel() for v in f(h, c))
        # brute force: the largest s on a fine grid with every phase inside the limit
        grid = np.linspace(0, 1, 20001)
        ok = np.all(np.abs(h[None, :] + grid[:, None] * c[None, :]) <= 4.0 + 1e-12, axis=1)
        s_ref = grid[ok].max()
        assert s_num[0] == pytest.approx(s_ref, abs=1e-4)
        assert np.all(np.abs(i_num) <= 4.0 + 1e-12)
        assert np.allclose(i_num, h + s_num[0] * c)


def test_hermite_is_exact_for_constant_acceleration():
    q0, v0, a, h = 3e-3, 1.5e-3, -0.7, 1e-3
    q1, v1 = q0 + v0 * h + 0.5 * a * h**2, v0 + a * h
    for tau in np.linspace(0, 1, 11):
        t = tau * h
        assert hermite(q0, v0, q1, v1, h, tau) == pytest.approx(
            q0 + v0 * t + 0.5 * a * t**2, rel=0, abs=1e-18
        )


def test_sensor_window_keeps_the_newest_samples():
    buf = [0.0, 1.0, 2.0]
    # oversampling 4: raw samples at τ = 1/4..1; only the last 3 can reach a window of 3
    new = sensor_buffer_next(buf, 0.0, 4.0e3, 4.0, 4.0e3, 1e-3, 4, [0.0, 0.0, 0.0])
    assert np.allclose(new, [2.0, 3.0, 4.0])  # uniform motion 4 per sample → 1 per raw sample
    new = sensor_buffer_next(buf, 0.0, 0.0, 0.0, 0.0, 1e-3, 1, [0.5])
    assert np.allclose(new, [1.0, 2.0, 0.5])


def test_rk4_order_four():
    # ẋ = −x + sin t: smooth, exact solution known; the error falls 16× per halving
    x0 = ca.SX.sym("x")

    def f(x, t):
        return -x + ca.sin(t)

    errs = []
    for n in (2, 4, 8, 16):
        fn = ca.Function("s", [x0], [rk4(f, x0, 0.0, 0.5, n)])
        exact = 1.5 * np.exp(-0.5) + 0.5 * (np.sin(0.5) - np.cos(0.5))  # x(0) = 1
        errs.append(abs(float(fn(1.0)) - exact))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    # asymptotically 2⁴ = 16; at these step sizes 18.1, 17.0, 16.5 (higher-order terms)
    assert np.all((ratios > 15) & (ratios < 19))


def _mapped_step() -> ca.Function:
    """A small mapaccum like a trial's: state (2,), per-sample input (3, n) → end state, outputs (4, n)."""
    x, w = ca.SX.sym("x", 2), ca.SX.sym("w", 3)
    step = ca.Function(
        "s", [x, w], [ca.vertcat(x[1], -0.3 * x[0] + w[0] * w[1]), ca.vertcat(x, ca.sin(w[1:]))]
    )
    x0, ws = ca.MX.sym("x0", 2), ca.MX.sym("w", 3, 7)
    xs, out = step.mapaccum(7)(x0, ws)
    return ca.Function("trial", [x0, ws], [xs[:, 6], out])


@pytest.mark.parametrize("backend", ["vm", "c"])
def test_numpy_call_gives_the_usual_calls_numbers(backend):
    fn = _mapped_step()
    if backend == "c":
        fn, how = compiled(fn)
        if how != "c":
            pytest.skip("no C compiler")
    rng = np.random.default_rng(3)
    call = NumpyCall(fn)
    for _ in range(3):  # the buffer is reused call after call
        x0, w = rng.standard_normal(2), rng.standard_normal((3, 7))
        x_end, out = call(x0, w)
        usual = fn(x0, w)
        assert x_end.shape == (2, 1) and out.shape == (4, 7)
        # the same arithmetic on the same doubles: equal bit for bit, in CasADi's column-major order
        assert np.array_equal(x_end, usual[0].full()) and np.array_equal(out, usual[1].full())
    with pytest.raises(ValueError, match=r"input 1 of trial: shape \(7, 3\), expected \(3, 7\)"):
        call(x0, w.T)


def test_numpy_call_of_a_sparse_output_densifies_it():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("f", [x], [ca.vertcat(x[0], ca.SX(1, 1), 2 * x[1])])  # a structural zero
    (out,) = NumpyCall(fn)(np.array([1.5, -2.0]))
    assert np.array_equal(out, [[1.5], [0.0], [-4.0]])
