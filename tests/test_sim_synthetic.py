"""A synthetic current–wrench map Γ for simulation tests that must not depend on the field model.

`harmonic_gamma` has the machine's layout (8 phases of 3 coils, alternating winding signs,
p pole pairs) and a first-harmonic field exp(−k·depth)·(sin(pφ) e_θ + cos(pφ) e_z), k = p/r̄,
with per-coil gain and phase errors for a "true" table. Its amplitude gives about 3.5 N/A of
vertical force and 0.28 N·m/A of torque about z per phase at the 3 mm gap (the order of the
default machine's Γ), so currents and the ±4 A limit are of the machine's order.
`synthetic_table` passes it to a run as its `SimulatedTable` (`build_plan(..., table=...)`).
"""

import functools
import math
import types

import casadi as ca
import numpy as np

from mlrt_design import dynamics as dy
from mlrt_design.sim import SimulatedTable, default_table


def harmonic_gamma(config, gains=None, phases=None, amplitude=4.4, depth=4.0e-3):
    """Γ(pose) (6×8) of the first-harmonic stand-in; gains (24,) [-], phases (24,) [rad] per coil."""
    p = config.magnets.pole_pairs
    radius = 0.5 * (config.coils.r_inner + config.coils.r_outer)
    k = p / radius
    gains = np.ones(24) if gains is None else np.asarray(gains)
    phases = np.zeros(24) if phases is None else np.asarray(phases)
    pose = ca.SX.sym("pose", 6)
    rot = dy.rotation_matrix(pose[3], pose[4], pose[5])
    columns = []
    for i in range(8):
        column = ca.SX.zeros(6)
        for q, sign in enumerate(config.coils.winding_signs):
            c = 3 * i + q
            phi = i * math.pi / 4 + q * math.pi / 12
            centre = ca.DM([radius * math.cos(phi), radius * math.sin(phi), -depth])
            d = ca.mtimes(rot.T, centre - pose[0:3])  # coil centre in the mover frame
            phi_m = ca.atan2(d[1], d[0])
            scale = sign * gains[c] * amplitude * ca.exp(k * d[2])
            arg = p * phi_m + phases[c]
            force_m = scale * ca.vertcat(
                -ca.sin(phi_m) * ca.sin(arg), ca.cos(phi_m) * ca.sin(arg), ca.cos(arg)
            )
            force = ca.mtimes(rot, force_m)
            column += ca.vertcat(force, ca.cross(ca.mtimes(rot, d), force))
        columns.append(column)
    return ca.Function("wrench_matrix", [pose], [ca.horzcat(*columns)], ["pose"], ["gamma"])


def imperfect_gamma(config, seed=1):
    """The stand-in with seeded per-coil errors: gain 1 % (1σ, turns and remanence), phase 1°."""
    rng = np.random.default_rng(seed)
    return harmonic_gamma(
        config, 1.0 + 0.01 * rng.standard_normal(24), math.radians(1.0) * rng.standard_normal(24)
    )


@functools.lru_cache(maxsize=4)
def _stand_ins(magnets, coils):
    """(stand-in, imperfect twin) for the geometry `magnets`, `coils`: one pair per geometry, so
    the runs of a test share their tables and compiled Γ."""
    geometry = types.SimpleNamespace(magnets=magnets, coils=coils)
    return harmonic_gamma(geometry), imperfect_gamma(geometry)


def synthetic_table(config, mismatch=True) -> SimulatedTable:
    """The simulated table of `config` with the stand-in as Γ_model and its imperfect twin as Γ_true
    (or the stand-in itself without `mismatch`); mass properties from `config`."""
    model, truth = _stand_ins(config.magnets, config.coils)
    return default_table(config, model_gamma=model, true_gamma=truth if mismatch else model)
