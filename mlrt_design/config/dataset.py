"""How a measured data set was taken: assumptions about the experiment, not about the table.

A data set of measurements (`mlrt_design.measured`) may leave details of the controller that
produced it unstated; the publication, for example, gives σ = 1000 for its observer but does not say
whether or how D̂ was filtered (Sect. 3.2). Such details are kept here, apart from the configured
controller (which they never change) and from the simulated table (`[simulation]`): they are used
only to reproduce that data set — by `mlrt-design calibrate` and by the report's section on the
model against measurement — and never by the design checks or the simulations of the configured
design.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from mlrt_design import _validate as v

if TYPE_CHECKING:
    from mlrt_design.config import Config

IndexSignal = Literal["sensor", "position"]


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
    source: str = ""
    """where the values above came from (written by `mlrt-design calibrate`; free text)"""

    def __post_init__(self):
        v.one_of("dataset.index_signal", self.index_signal, ("sensor", "position"))
        if self.observer_lowpass_hz != 0.0:
            v.in_range(
                "dataset.observer_lowpass_hz",
                self.observer_lowpass_hz,
                0.1,
                499.0,
                unit="Hz",
                hint="0 means as configured",
            )
        if not isinstance(self.source, str) or len(self.source) > 2000:
            v.fail("dataset.source", "a text of at most 2000 characters", self.source)


def dataset_config(config: Config) -> Config:
    """The configuration that reproduces the data set: the configured controller with the data
    set's controller assumptions (`config.dataset`) in place; the configured design unchanged.

    Used by the calibration and by the runs asked for "as measured" (`sim.simulate(...,
    as_measured=True)`, ``--as-measured``); never by the design checks.
    """
    lowpass = config.dataset.observer_lowpass_hz
    if lowpass > 0.0 and lowpass != config.observer.lowpass_hz:
        return config.replace(observer={"lowpass_hz": lowpass})
    return config


def dataset_assumptions_text(config: Config) -> str:
    """The [dataset] assumptions of `config` in words, for labels ("index signal sensor, D̂ low-pass 41 Hz")."""
    d = config.dataset
    lowpass = f"D̂ low-pass {d.observer_lowpass_hz:g} Hz" if d.observer_lowpass_hz > 0.0 else "D̂ as configured"
    return f"index signal {d.index_signal}, {lowpass}"
