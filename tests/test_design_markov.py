"""`design.markov_parameters`, the one computation of a discrete channel's Markov parameters."""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.signal as ss

from mlrt_design.design import closed_loop, loop_parts, markov_parameters


def test_markov_parameters_are_scipys_impulse_response(default_config):
    """Against `scipy.signal.dimpulse` (a unit pulse simulated sample by sample) on the sampled
    loop with the observer, every channel's D included: agree to rounding (1e-12 of max |h|)."""
    closed = closed_loop(loop_parts(default_config, "z", sampled=True, observer=True))
    n = 1500
    y = ss.dimpulse((closed.A, closed.B, closed.C, closed.D, closed.dt), n=n)[1][0]  # input 0: (n, outputs)
    for output in range(closed.noutputs):
        h = markov_parameters(closed, n, output=output)
        ref = y[:, output]
        assert np.allclose(h, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
        assert h[0] == closed.D[output, 0]


def test_lengths_one_and_two_and_a_length_not_a_power_of_two():
    sys = ct.ss([[0.5, 0.1], [0.0, 0.8]], [[1.0], [1.0]], [[1.0, -2.0]], [[0.3]], 0.01)
    ref = [0.3] + [(sys.C @ np.linalg.matrix_power(sys.A, k - 1) @ sys.B).item() for k in range(1, 37)]
    assert markov_parameters(sys, 1).tolist() == [0.3]
    assert np.allclose(markov_parameters(sys, 2), ref[:2], rtol=1e-14)
    assert np.allclose(markov_parameters(sys, 37), ref, rtol=1e-13, atol=0)


def test_an_unstable_channel_gives_nan_from_where_it_leaves_float_range():
    """h[k] = 1.5^(k−1): finite up to k = 1751 (1.5^1750 ≈ 1.5e308), NaN from k = 1752 on, with
    no floating-point warning (the suite turns warnings into errors)."""
    sys = ct.ss([[1.5]], [[1.0]], [[1.0]], [[0.0]], 0.001)
    h = markov_parameters(sys, 2000)
    k = np.arange(1, 1752)
    assert np.allclose(h[1:1752], 1.5 ** (k - 1.0), rtol=1e-12)
    assert np.isnan(h[1752:]).all()
