"""Machine parameters: magnet ring, coils, mass properties, actuation, working range.

Defaults are assumed values (the publication gives no geometry; README, "The configuration file").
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
#: Azimuth pitch between phases [rad]: phi_i = (i - 1) * PHASE_PITCH (assumed).
PHASE_PITCH = math.pi / 4


@dataclass(frozen=True)
class MagnetRing:
    """Segmented Halbach ring on the mover's underside (mover frame, origin at its lower face centre).

    Segment k is centred at azimuth θ_k = 2πk/n_segments and polarised
    B_r·(sin(pθ_k)·e_θ + cos(pθ_k)·e_z) (axial–tangential pattern).
    """

    n_segments: int = 56
    """number of annular-sector segments [-], 4 to 1000 (the field model samples 6 azimuths per
    segment; 1000 segments of 0.36° are beyond any ring that is built)"""
    r_inner: float = 0.060
    """inner radius [m], 1 mm to 5 m (a table, not a micro-actuator or a turntable of a building)"""
    r_outer: float = 0.100
    """outer radius [m], above r_inner, at most 5 m"""
    height: float = 0.010
    """axial height [m], 0.1 mm to 1 m"""
    pole_pairs: int = 14
    """pole pairs p around the ring [-]"""
    remanence: float = 1.25
    """remanent flux density B_r [T] (recoil permeability 1), at most 2 T (the strongest NdFeB
    grades reach about 1.5 T)"""

    def __post_init__(self):
        v.positive_int("magnets.n_segments", self.n_segments, minimum=4, maximum=1000)
        v.in_range("magnets.r_inner", self.r_inner, 1e-3, 5.0, unit="m")
        v.in_range("magnets.r_outer", self.r_outer, 1e-3, 5.0, unit="m")
        if self.r_outer <= self.r_inner:
            v.fail("magnets.r_outer", f"> magnets.r_inner = {self.r_inner}", self.r_outer)
        v.in_range("magnets.height", self.height, 1e-4, 1.0, unit="m")
        v.positive_int("magnets.pole_pairs", self.pole_pairs)
        v.in_range("magnets.remanence", self.remanence, 0.0, 2.0, low_open=True, unit="T")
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
    """conductor bundle height, along z [m], at most 1 m"""
    turns: int = 100
    """turns per coil [-], 1 to 100 000"""
    top_z: float = 0.0
    """z of the coils' upper faces [m], within ±0.1 m: the ring's field decays as e^(−2π·d/λ)
    with the distance d over the pole pitch λ (36 mm by default), so coils 10 cm away feel no force"""
    winding_signs: tuple[int, int, int] = (1, -1, 1)
    """winding sense of coils q = 0, 1, 2 of a phase (series connection) [-]"""

    def __post_init__(self):
        v.in_range("coils.span", self.span, 0.0, COIL_PITCH, closed=False, angle=True)
        v.positive("coils.r_inner", self.r_inner)
        if self.r_outer <= self.r_inner:
            v.fail("coils.r_outer", f"> coils.r_inner = {self.r_inner}", self.r_outer)
        v.positive("coils.bundle_width", self.bundle_width)
        v.in_range("coils.bundle_height", self.bundle_height, 0.0, 1.0, low_open=True, unit="m")
        if self.bundle_width >= self.r_outer - self.r_inner:
            v.fail("coils.bundle_width", "smaller than coils.r_outer − coils.r_inner", self.bundle_width)
        v.positive_int("coils.turns", self.turns, maximum=100_000)
        v.in_range("coils.top_z", self.top_z, -0.1, 0.1, unit="m")
        for q, s in enumerate(self.winding_signs):
            if s not in (1, -1):
                v.fail(f"coils.winding_signs[{q}]", "+1 or -1", s)


#: allowed mover mass [kg]: a mover lighter than 1 g cannot carry a magnet ring, none heavier than
#: 10 t is levitated; outside, the plant gain θ = 1/m drives the design's matrices singular
MASS_RANGE = (1e-3, 1e4)
#: allowed moments of inertia [kg·m²]: a 1 g ring of 1 mm radius to 10 t at 1 m
INERTIA_RANGE = (1e-9, 1e4)


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body properties of the mover (Eq. 5)."""

    mass: float = 2.5
    """mover mass m [kg], 1 g to 10 t (a lighter mover cannot carry a magnet ring, no levitated
    table is heavier; far outside, the plant gain 1/m makes the design's matrices singular)"""
    inertia_x: float = 7.7e-3
    """moment of inertia about x [kg·m²], 1e-9 to 1e4 (a 1 g ring of 1 mm radius to 10 t at 1 m)"""
    inertia_y: float = 7.7e-3
    """moment of inertia about y [kg·m²], 1e-9 to 1e4"""
    inertia_z: float = 1.5e-2
    """moment of inertia about z [kg·m²], 1e-9 to 1e4"""
    gravity: float = 9.81
    """gravitational acceleration g [m/s²], above 0, at most 100 (10 g; a lunar table has 1.62)"""

    def __post_init__(self):
        for name in ("mass", "inertia_x", "inertia_y", "inertia_z", "gravity"):
            v.positive(f"mass.{name}", getattr(self, name))
        v.in_range("mass.mass", self.mass, *MASS_RANGE, unit="kg")
        for name in ("inertia_x", "inertia_y", "inertia_z"):
            v.in_range(f"mass.{name}", getattr(self, name), *INERTIA_RANGE, unit="kg·m²")
        v.in_range("mass.gravity", self.gravity, 0.0, 100.0, low_open=True, unit="m/s²")


@dataclass(frozen=True)
class Actuation:
    """Amplifiers and real-time controller."""

    current_limit: float = 4.0
    """amplifier current limit, every phase [A], above 0, at most 10 kA"""
    sample_rate: float = 1000.0
    """controller sample rate [Hz], 10 Hz to 100 kHz: at 10 Hz the 0.4 s circle trial has 4
    samples; at 100 kHz the design check's lifted ILC map of a 2 s trial has 200 000 samples and
    takes about 10 s (real-time controllers of such tables run at 1–20 kHz)"""
    computation_delay_samples: int = 0
    """computation delay between sampling and output [samples], 0 to 20: each sample costs
    ω_c·T of phase (7.6° at 21 Hz and 1 kHz, so 9 samples use up the 68.5° margin) and is one more
    state of every sampled loop the design analyses"""

    @property
    def sample_time(self) -> float:
        """controller sample time [s]"""
        return 1.0 / self.sample_rate

    def __post_init__(self):
        v.in_range("actuation.current_limit", self.current_limit, 0.0, 1e4, low_open=True, unit="A")
        v.in_range("actuation.sample_rate", self.sample_rate, 10.0, 1e5, unit="Hz")
        v.positive_int(
            "actuation.computation_delay_samples", self.computation_delay_samples, minimum=0, maximum=20
        )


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
    """Pose range over which the model, Γ and the design are checked."""

    nominal_gap: float = 3.0e-3
    """nominal air gap z [m]"""
    gap_min: float = 2.5e-3
    """smallest air gap z [m]"""
    gap_max: float = 3.5e-3
    """largest air gap z [m], at most 0.1 m (coils farther away feel no force, see coils.top_z)"""
    xy_max: float = 1.0e-3
    """largest |x|, |y| [m], at most 0.1 m"""
    tilt_max: float = 2.0e-3
    """largest |α|, |β| [rad], at most 0.2 rad (11°; a flat table with a few-mm gap tilts by mrad)"""
    turn_max: float = 0.1
    """largest |γ| [rad], at most π"""
    grid_points: int = 3
    """grid points per pose coordinate for checks over the range [-], 2 to 9 (the grid has
    grid_points⁶ poses: 531 441 at 9)"""

    def __post_init__(self):
        v.positive("working_range.gap_min", self.gap_min)
        if not self.gap_min <= self.nominal_gap <= self.gap_max:
            v.fail(
                "working_range.nominal_gap",
                f"within [gap_min, gap_max] = [{self.gap_min}, {self.gap_max}]",
                self.nominal_gap,
            )
        v.in_range("working_range.gap_max", self.gap_max, 0.0, 0.1, unit="m")
        for name, high, unit in (
            ("xy_max", 0.1, "m"),
            ("tilt_max", 0.2, "rad"),
            ("turn_max", math.pi, "rad"),
        ):
            v.in_range(f"working_range.{name}", getattr(self, name), 0.0, high, unit=unit)
        v.positive_int("working_range.grid_points", self.grid_points, minimum=2, maximum=9)
