"""How a measured data set was taken: assumptions about the experiment, not about the table.

A data set of measurements (`mlrt_design.measured`) may leave details of the controller that
produced it unstated; the publication, for example, gives σ = 1000 for its observer but does not say
whether or how D̂ was filtered (Sect. 3.2), nor which learning gains its tables were taken with
beyond the stated G_ILC (Sect. 3.3). Such details are kept here, apart from the configured
controller (which they never change) and from the simulated table (`[simulation]`): they are used
only to reproduce that data set — by `mlrt-design calibrate`, by the runs asked for "as measured"
and by the report's section on the model against measurement — and never by the design checks or
the simulations of the configured design.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from mlrt_design import _validate as v
from mlrt_design.config.learning import law_scales_gains

if TYPE_CHECKING:
    from mlrt_design.config import Config

IndexSignal = Literal["sensor", "position"]

#: the per-axis D̂ filter keys and the experiment axis each one serves
AXIS_LOWPASS_KEYS = {"z": "observer_lowpass_hz_z", "gamma": "observer_lowpass_hz_gamma"}


@dataclass(frozen=True)
class DatasetSettings:
    """Assumptions about the data set the simulated table is compared with (not used by design)."""

    index_signal: IndexSignal = "sensor"
    """the signal the data set's indices were computed from: "sensor", the median-filtered
    measurement the controller saw (a table knows its position only through its sensors, so
    every measured index is of this kind), or "position", the true position (a simulation only)"""
    observer_lowpass_hz: float = 0.0
    """the low-pass filter on D̂ the data set's controller is assumed to have run with [Hz]
    (0 = as configured in observer.lowpass_hz); a labelled assumption about that data set's
    controller, identified by `mlrt-design calibrate`, never applied to the configured design"""
    observer_lowpass_hz_z: float = 0.0
    """the D̂ low-pass filter of the data set's controller in the z experiments (Track1) [Hz]
    (0 = observer_lowpass_hz above); a labelled assumption like it: one filter shared by the z and
    γ observers need not serve both axes' step rejection"""
    observer_lowpass_hz_gamma: float = 0.0
    """the D̂ low-pass filter of the data set's controller in the γ experiments (Track2) [Hz]
    (0 = observer_lowpass_hz above); a labelled assumption like it"""
    learning_gain_scale: float = 1.0
    """the effective learning gains of the data set's controller relative to the configured ones,
    k_ip and k_id of G_ILC (Eq. 18) both scaled by it [-] (1 = as configured), 0.01 to 100; a
    labelled assumption about the learning law the data set ran with, identified by
    `mlrt-design calibrate` from M3/M4 cells, never applied to the configured design (the
    configured ilc.law must learn with k_p and k_d, as "pd" does, when it is not 1:
    `config.learning.law_scales_gains`)"""
    source: str = ""
    """where the values above came from (written by `mlrt-design calibrate`; free text)"""

    def __post_init__(self):
        v.one_of("dataset.index_signal", self.index_signal, ("sensor", "position"))
        for name in ("observer_lowpass_hz", *AXIS_LOWPASS_KEYS.values()):
            value = getattr(self, name)
            v.finite(f"dataset.{name}", value)
            if value != 0.0:
                v.in_range(f"dataset.{name}", value, 0.1, 499.0, unit="Hz", hint="0 means as configured")
        v.in_range(
            "dataset.learning_gain_scale",
            self.learning_gain_scale,
            0.01,
            100.0,
            hint="1 means as configured; the scale multiplies ilc.k_p and ilc.k_d",
        )
        if not isinstance(self.source, str) or len(self.source) > 2000:
            v.fail("dataset.source", "a text of at most 2000 characters", self.source)

    def observer_lowpass_for(self, axis: str | None) -> float:
        """The D̂ filter [Hz] assumed for an experiment on `axis` ("z", "gamma", "xy"; None: the
        shared one): the axis's own when set, else the shared one (0 = as configured)."""
        key = AXIS_LOWPASS_KEYS.get(axis or "")
        own = getattr(self, key) if key else 0.0
        return own if own > 0.0 else self.observer_lowpass_hz


@functools.lru_cache(maxsize=64)  # a calibration asks it per run, for a few configurations
def dataset_config(config: Config, axis: str | None = None) -> Config:
    """The configuration that reproduces the data set: the configured controller with the data
    set's controller assumptions (`config.dataset`) in place; the configured design unchanged.

    Parameters
    ----------
    config : Config
        The configuration; its `[dataset]` holds the assumptions.
    axis : {"z", "gamma", "xy"}, optional
        The tracked axis of the experiment to be run (`sim.get_scenario(name).axis`): it selects
        the per-axis D̂ filter (`observer_lowpass_hz_z`, `observer_lowpass_hz_gamma`). Without it
        only the shared filter applies, and per-axis filters that are set raise (they would be
        silently lost).

    Used by the calibration and by the runs asked for "as measured" (`sim.simulate(...,
    as_measured=True)`, ``--as-measured``); never by the design checks. The assumptions are
    folded into the returned configuration (its `[dataset]` then holds only the shared filter
    that was applied and a scale of 1), so applying it twice gives the same configuration.

    Raises
    ------
    ConfigError
        A learning-gain scale other than 1 with a configured law that does not learn with k_p
        and k_d (`config.learning.law_scales_gains`; the scale multiplies k_ip and k_id of
        Eq. 18); per-axis filters without an axis.
    """
    d = config.dataset
    if axis is not None:
        v.one_of("axis", axis, ("z", "gamma", "xy"))
    elif any(getattr(d, key) > 0.0 for key in AXIS_LOWPASS_KEYS.values()):
        v.fail(
            "axis",
            "given when dataset.observer_lowpass_hz_z or _gamma is set (the experiment's axis selects one)",
            axis,
        )
    updates = {}
    lowpass = d.observer_lowpass_for(axis)
    if lowpass > 0.0 and lowpass != config.observer.lowpass_hz:
        updates["observer"] = {"lowpass_hz": lowpass}
    if d.learning_gain_scale != 1.0:
        if not law_scales_gains(config.ilc.law):
            v.fail(
                "dataset.learning_gain_scale",
                '1 unless ilc.law learns with k_p and k_d (it scales k_ip and k_id of Eq. 18, as "pd" '
                f'does; ilc.law is "{config.ilc.law}")',
                d.learning_gain_scale,
            )
        s = d.learning_gain_scale
        updates["ilc"] = {"k_p": config.ilc.k_p * s, "k_d": config.ilc.k_d * s}
    if not updates:
        return config
    # the assumptions are folded in, so that applying them again changes nothing (the scale
    # would multiply the gains twice)
    updates["dataset"] = {
        "observer_lowpass_hz": lowpass,
        **{key: 0.0 for key in AXIS_LOWPASS_KEYS.values()},
        "learning_gain_scale": 1.0,
    }
    return config.replace(**updates)


def dataset_differs(config: Config, axes) -> bool:
    """Whether the [dataset] assumptions change the runs of experiments on any of `axes`."""
    return any(dataset_config(config, a) != config for a in axes)


def dataset_assumptions_text(config: Config) -> str:
    """The [dataset] assumptions of `config` in words, for labels ("index signal sensor, D̂ low-pass 41 Hz")."""
    d = config.dataset
    lowpass = f"D̂ low-pass {d.observer_lowpass_hz:g} Hz" if d.observer_lowpass_hz > 0.0 else "D̂ as configured"
    parts = [f"index signal {d.index_signal}", lowpass]
    for axis, key in AXIS_LOWPASS_KEYS.items():
        if getattr(d, key) > 0.0:
            parts.append(f"D̂ low-pass on {'γ' if axis == 'gamma' else axis} {getattr(d, key):g} Hz")
    if d.learning_gain_scale != 1.0:
        parts.append(f"learning gains ×{d.learning_gain_scale:.4g}")
    return ", ".join(parts)
