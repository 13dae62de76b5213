"""Robust plant family, PD/phase-lead learning-law synthesis and the check gate of the ILC law."""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design.family import NOMINAL, plant_family
from mlrt_design.errors import MlrtInputError


def test_family_spans_theta_delay_and_observer(default_config):
    fam = plant_family(default_config, "z")
    assert len(fam) == 12
    assert fam[0].name == NOMINAL and fam[0].theta_scale == 1.0 and not fam[0].observer
    r = default_config.ilc.plant_range
    combos = {(m.theta_scale, m.extra_delay, m.observer) for m in fam}
    assert combos == {(s, d, o) for s in (1 - r, 1.0, 1 + r) for d in (0, 1) for o in (False, True)}
    base = default_config.actuation.computation_delay_samples
    for m in fam:
        assert m.config.actuation.computation_delay_samples == base + m.extra_delay
    assert len({m.name for m in fam}) == 12


def test_family_member_response_is_its_loop(default_config):
    """A member with one more sample of delay has the phase of N_r lag by more (the extra
    sample costs ωT rad of loop phase, so the closed loop lags more near crossover)."""
    fam = plant_family(default_config, "x")
    f = np.array([20.0])
    nominal = fam[0].reference_response("x", f)
    delayed = next(m for m in fam if m.extra_delay == 1 and m.theta_scale == 1.0 and not m.observer)
    assert np.angle(delayed.reference_response("x", f))[0] < np.angle(nominal)[0]


def test_family_rejects_unknown_axis(default_config):
    with pytest.raises(MlrtInputError, match="`axis` must be"):
        plant_family(default_config, "w")


def test_family_follows_plant_range():
    fam = plant_family(Config().replace(ilc={"plant_range": 0.1}), "z")
    assert sorted({m.theta_scale for m in fam}) == pytest.approx([0.9, 1.0, 1.1])
