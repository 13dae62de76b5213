"""The min/max envelope that thins long error traces for drawing keeps every sample's extreme."""

import numpy as np
import pytest

from mlrt_design.plotting.simulation import _envelope


@pytest.mark.parametrize("n", [4800, 24000, 3001, 12345])
def test_envelope_covers_the_whole_trace(n):
    """A spike in the last sample and one in the first must survive, and the envelope must end
    at the last time (the circle's 4800 samples were cut at 4.5 s, inside its 4.4–4.8 s window)."""
    t = np.arange(n) * 1e-3
    y = np.sin(7.0 * t)
    y[-1], y[0] = 5.0, -5.0
    te, ye = _envelope(t, y, bins=1500)
    assert te[0] == t[0] and te[-1] == t[-1]
    assert ye.max() == 5.0 and ye.min() == -5.0
    assert np.all(np.diff(te) >= 0)
    assert ye.size == te.size <= 2 * 1500


def test_short_trace_is_returned_unchanged():
    t = np.arange(100) * 1e-3
    y = np.cos(t)
    te, ye = _envelope(t, y)
    assert te is t and ye is y
