"""Tolerances of the tables that get built: the distributions a Monte-Carlo study draws from.

Each sample of `mlrt-design montecarlo` is one true table: its own magnet and coil errors,
mass properties, air-gap offset, sensor noise and computation latency, drawn independently
from the distributions below (normal with the given 1σ unless said otherwise). The controller
stays the one designed on the nominal model. Every default is a manufacturing or component
assumption stated in its docstring; set a spread to 0 to hold that quantity at its nominal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mlrt_design import _validate as v

__all__ = ["Tolerances"]


@dataclass(frozen=True)
class Tolerances:
    """Spreads of the uncertain quantities of a built table (1σ of a normal distribution)."""

    remanence: float = 0.01
    """per-segment relative error of the remanence B_r, 1σ [-] (sintered NdFeB magnets of one
    grade vary by up to about ±3 % in B_r, taken as 3σ)"""
    polarization_angle: float = math.radians(1.0)
    """per-segment tilt of the polarisation direction, 1σ per perpendicular axis [rad]
    (magnetisation direction tolerance of about ±2–3°, taken as 3σ)"""
    turns: float = 0.5
    """per-coil error of the effective number of turns, 1σ [turns] (coils of 100 turns wound to
    ±1 turn, taken as 2σ)"""
    coil_position: float = 0.05e-3
    """per-coil displacement along each stator axis x, y, z, 1σ [m] (coils bonded into machined
    pockets to about ±0.15 mm, taken as 3σ)"""
    mass: float = 0.01
    """relative error of the mover's mass, 1σ [-] (a built mover weighed before use rarely
    differs, but glue, screws and cables of a batch vary by about ±3 %, assumed 3σ)"""
    inertia: float = 0.03
    """relative error of each moment of inertia I_x, I_y, I_z, 1σ [-] (CAD estimates miss
    screws, cables and glue; ±9 % taken as 3σ)"""
    gap_offset: float = 0.1e-3
    """offset of the levitation air gap from working_range.nominal_gap, 1σ [m] (sensor
    zero and assembly stack-up of about ±0.3 mm, taken as 3σ)"""
    sensor_noise: float = 0.2
    """relative spread of the sensor noise level around simulation.noise, 1σ of the log of a
    log-normal factor [-] (sensors of one type differ by up to about +50 %/−33 % in noise
    floor, taken as 2σ)"""
    latency_max: float = 1.0e-4
    """extra computation latency beyond actuation.computation_delay_samples, uniform on
    [0, latency_max] [s] (interrupt and ADC conversion jitter of a real-time target, up to
    0.1 ms = 10 % of the 1 kHz sample, assumed)"""

    def __post_init__(self):
        v.in_range("tolerances.remanence", self.remanence, 0.0, 0.2)
        v.in_range("tolerances.polarization_angle", self.polarization_angle, 0.0, 0.2)
        v.in_range("tolerances.turns", self.turns, 0.0, 10.0)
        v.in_range("tolerances.coil_position", self.coil_position, 0.0, 1.0e-3)
        v.in_range("tolerances.mass", self.mass, 0.0, 0.2)
        v.in_range("tolerances.inertia", self.inertia, 0.0, 0.2)
        v.in_range("tolerances.gap_offset", self.gap_offset, 0.0, 1.0e-3)
        v.in_range("tolerances.sensor_noise", self.sensor_noise, 0.0, 2.0)
        v.in_range("tolerances.latency_max", self.latency_max, 0.0, 1.0e-2)
