"""Machine parameters: magnet ring, coils, mass properties, actuation, working range.

Defaults are the assumed values of BRIEF §6 (the publication gives no geometry).
All lengths [m], angles [rad], flux density [T], mass [kg], inertia [kg·m²].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mlrt_design import _validate as v

#: Number of phases (actuator units / current amplifiers) of the stator.
N_PHASES = 8
#: Coils per phase; coil q of phase i sits at azimuth phi_i + q * COIL_PITCH.
COILS_PER_PHASE = 3
#: Azimuth pitch between neighbouring coils [rad] (24 coils fill the circle).
COIL_PITCH = math.pi / 12
#: Azimuth pitch between phases [rad]: phi_i = (i - 1) * PHASE_PITCH (assumed, BRIEF §1).
PHASE_PITCH = math.pi / 4


@dataclass(frozen=True)
class MagnetRing:
    """Segmented Halbach ring on the mover's underside (mover frame, origin at its lower face centre).

    Segment k is centred at azimuth θ_k = 2πk/n_segments and polarised
    B_r·(sin(pθ_k)·e_θ + cos(pθ_k)·e_z) (axial–tangential pattern).
    """

    n_segments: int = 56
    """number of annular-sector segments [-]"""
    r_inner: float = 0.060
    """inner radius [m]"""
    r_outer: float = 0.100
    """outer radius [m]"""
    height: float = 0.010
    """axial height [m]"""
    pole_pairs: int = 14
    """pole pairs p around the ring [-]"""
    remanence: float = 1.25
    """remanent flux density B_r [T] (recoil permeability 1)"""

    def __post_init__(self):
        v.positive_int("magnets.n_segments", self.n_segments, minimum=4)
        v.positive("magnets.r_inner", self.r_inner)
        v.positive("magnets.r_outer", self.r_outer)
        if self.r_outer <= self.r_inner:
            v.fail("magnets.r_outer", f"> magnets.r_inner = {self.r_inner}", self.r_outer)
        v.positive("magnets.height", self.height)
        v.positive_int("magnets.pole_pairs", self.pole_pairs)
        v.positive("magnets.remanence", self.remanence)
        if self.n_segments % self.pole_pairs:
            v.fail(
                "magnets.n_segments",
                f"a multiple of magnets.pole_pairs = {self.pole_pairs}",
                self.n_segments,
                "every pole pair needs the same number of segments",
            )
        if self.n_segments < 3 * self.pole_pairs:
            v.fail(
                "magnets.n_segments",
                f"at least 3 segments per wavelength, >= 3·magnets.pole_pairs = {3 * self.pole_pairs}",
                self.n_segments,
                "the Halbach pattern B_r·(sin(pθ_k)·e_θ + cos(pθ_k)·e_z), θ_k = 2πk/n_segments, has "
                "no tangential segment with 2 per wavelength (sin(πk) = 0: an alternating axial ring, "
                "not a Halbach one) and is uniformly axial with 1 (no torque about z); default 4",
            )


@dataclass(frozen=True)
class CoilSet:
    """The 24 flat fan-shaped coils of the stator (stator frame, top faces at z = top_z)."""

    span: float = math.radians(14.0)
    """azimuthal span of one coil, measured at the bundle centreline [rad]"""
    r_inner: float = 0.062
    """inner radius of the bundle centreline [m]"""
    r_outer: float = 0.098
    """outer radius of the bundle centreline [m]"""
    bundle_width: float = 0.005
    """conductor bundle width, in the coil plane [m]"""
    bundle_height: float = 0.008
    """conductor bundle height, along z [m]"""
    turns: int = 100
    """turns per coil [-]"""
    top_z: float = 0.0
    """z of the coils' upper faces [m]"""
    winding_signs: tuple[int, int, int] = (1, -1, 1)
    """winding sense of coils q = 0, 1, 2 of a phase (series connection) [-]"""

    def __post_init__(self):
        v.in_range("coils.span", self.span, 0.0, COIL_PITCH, closed=False, angle=True)
        v.positive("coils.r_inner", self.r_inner)
        if self.r_outer <= self.r_inner:
            v.fail("coils.r_outer", f"> coils.r_inner = {self.r_inner}", self.r_outer)
        v.positive("coils.bundle_width", self.bundle_width)
        v.positive("coils.bundle_height", self.bundle_height)
        if self.bundle_width >= self.r_outer - self.r_inner:
            v.fail("coils.bundle_width", "smaller than coils.r_outer − coils.r_inner", self.bundle_width)
        v.positive_int("coils.turns", self.turns)
        v.finite("coils.top_z", self.top_z)
        for q, s in enumerate(self.winding_signs):
            if s not in (1, -1):
                v.fail(f"coils.winding_signs[{q}]", "+1 or -1", s)


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body properties of the mover (Eq. 5)."""

    mass: float = 2.5
    """mover mass m [kg]"""
    inertia_x: float = 7.7e-3
    """moment of inertia about x [kg·m²]"""
    inertia_y: float = 7.7e-3
    """moment of inertia about y [kg·m²]"""
    inertia_z: float = 1.5e-2
    """moment of inertia about z [kg·m²]"""
    gravity: float = 9.81
    """gravitational acceleration g [m/s²]"""

    def __post_init__(self):
        for name in ("mass", "inertia_x", "inertia_y", "inertia_z", "gravity"):
            v.positive(f"mass.{name}", getattr(self, name))


@dataclass(frozen=True)
class Actuation:
    """Amplifiers and real-time controller."""

    current_limit: float = 4.0
    """amplifier current limit, every phase [A]"""
    sample_rate: float = 1000.0
    """controller sample rate [Hz]"""
    computation_delay_samples: int = 0
    """computation delay between sampling and output [samples] (0 or more)"""

    @property
    def sample_time(self) -> float:
        """controller sample time [s]"""
        return 1.0 / self.sample_rate

    def __post_init__(self):
        v.positive("actuation.current_limit", self.current_limit)
        v.positive("actuation.sample_rate", self.sample_rate)
        v.positive_int("actuation.computation_delay_samples", self.computation_delay_samples, minimum=0)


@dataclass(frozen=True)
class Quadrature:
    """Gauss–Legendre quadrature of the Lorentz force over the coil volume (Eq. 1)."""

    nodes: int = 3
    """Gauss nodes per axis of each coil conductor piece [-]"""

    def __post_init__(self):
        v.positive_int("quadrature.nodes", self.nodes)
        if self.nodes > 12:
            v.fail("quadrature.nodes", "<= 12", self.nodes, "more nodes cost time and gain nothing")


@dataclass(frozen=True)
class WorkingRange:
    """Pose range over which the model, Γ and the design are checked (BRIEF §6)."""

    nominal_gap: float = 3.0e-3
    """nominal air gap z [m]"""
    gap_min: float = 2.5e-3
    """smallest air gap z [m]"""
    gap_max: float = 3.5e-3
    """largest air gap z [m]"""
    xy_max: float = 1.0e-3
    """largest |x|, |y| [m]"""
    tilt_max: float = 2.0e-3
    """largest |α|, |β| [rad]"""
    turn_max: float = 0.1
    """largest |γ| [rad]"""
    grid_points: int = 3
    """grid points per pose coordinate for checks over the range [-]"""

    def __post_init__(self):
        v.positive("working_range.gap_min", self.gap_min)
        if not self.gap_min <= self.nominal_gap <= self.gap_max:
            v.fail(
                "working_range.nominal_gap",
                f"within [gap_min, gap_max] = [{self.gap_min}, {self.gap_max}]",
                self.nominal_gap,
            )
        for name in ("xy_max", "tilt_max", "turn_max"):
            v.non_negative(f"working_range.{name}", getattr(self, name))
        v.positive_int("working_range.grid_points", self.grid_points, minimum=2)
