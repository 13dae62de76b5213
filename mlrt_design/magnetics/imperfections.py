"""Manufacturing imperfections of the simulated true table (docs/assumptions.md): magnetisation
and winding errors.

Per magnet segment k: a remanence factor 1 + δ_k and a small tilt of the polarisation direction
by a vector (a_k1, a_k2) of angles about the two axes perpendicular to it (e_r and the direction
d × e_r in the segment's local basis), |a| the tilt angle. Per coil: an error of the effective
number of turns. The values are drawn once from a numpy Generator; the object is frozen and
hashable, so Γ of one imperfect table is built (and cached) once and its force ripple is a
function of the pose only, the same in every trial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import COILS_PER_PHASE, N_PHASES, Config
from mlrt_design.errors import MlrtInputError

__all__ = ["Imperfections", "simulated_table_imperfections"]


@dataclass(frozen=True)
class Imperfections:
    """Errors of one physical table. remanence_factor (n_segments,) [-]; polarization_tilt
    (n_segments, 2) [rad]; turns (24,) [turns], added to coils.turns; coil_offset (24, 3) [m],
    each coil's displacement in the stator frame (x, y, z), or None for coils in place."""

    remanence_factor: tuple[float, ...]
    polarization_tilt: tuple[tuple[float, float], ...]
    turns: tuple[float, ...]
    coil_offset: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self):
        n = len(self.remanence_factor)
        if len(self.polarization_tilt) != n or any(len(t) != 2 for t in self.polarization_tilt):
            raise MlrtInputError(
                f"`polarization_tilt` must have {n} pairs (one per segment); got {len(self.polarization_tilt)}"
            )
        if len(self.turns) != N_PHASES * COILS_PER_PHASE:
            raise MlrtInputError(
                f"`turns` must have {N_PHASES * COILS_PER_PHASE} entries; got {len(self.turns)}"
            )
        if self.coil_offset is not None and (
            len(self.coil_offset) != N_PHASES * COILS_PER_PHASE or any(len(d) != 3 for d in self.coil_offset)
        ):
            raise MlrtInputError(
                f"`coil_offset` must have {N_PHASES * COILS_PER_PHASE} (x, y, z) triples; got "
                f"{len(self.coil_offset)} entries"
            )
        offsets = [] if self.coil_offset is None else [a for d in self.coil_offset for a in d]
        values = [
            *self.remanence_factor,
            *(a for t in self.polarization_tilt for a in t),
            *self.turns,
            *offsets,
        ]
        if not all(np.isfinite(values)):
            raise MlrtInputError("`imperfections` must be finite numbers; got NaN or inf")
        if min(self.remanence_factor) <= 0:
            raise MlrtInputError(f"`remanence_factor` must be > 0; got {min(self.remanence_factor)}")

    @classmethod
    def none(cls, config: Config) -> Imperfections:
        """No errors (the ideal table)."""
        n = config.magnets.n_segments
        return cls((1.0,) * n, ((0.0, 0.0),) * n, (0.0,) * (N_PHASES * COILS_PER_PHASE))

    @classmethod
    def sample(
        cls,
        config: Config,
        rng: np.random.Generator,
        *,
        remanence: float = 0.0,
        polarization_angle: float = 0.0,
        turns: float = 0.0,
        position: float = 0.0,
    ) -> Imperfections:
        """Draw independent normal errors: remanence 1σ relative [-], polarisation tilt 1σ per
        perpendicular axis [rad], turns 1σ [turns] (config.simulation.mismatch), and coil
        displacement 1σ per stator axis [m] (drawn last, only when > 0, so the other draws do
        not depend on it)."""
        for name, value in (
            ("remanence", remanence),
            ("polarization_angle", polarization_angle),
            ("turns", turns),
            ("position", position),
        ):
            v.non_negative(name, value)
        if not isinstance(rng, np.random.Generator):
            raise MlrtInputError(f"`rng` must be a numpy.random.Generator; got {type(rng).__name__}")
        n = config.magnets.n_segments
        rem = 1.0 + remanence * rng.standard_normal(n)
        tilt = polarization_angle * rng.standard_normal((n, 2))
        dturns = turns * rng.standard_normal(N_PHASES * COILS_PER_PHASE)
        if np.any(rem <= 0) or np.any(config.coils.turns + dturns <= 0):
            raise MlrtInputError("`remanence`/`turns` errors so large that a remanence or turn count is <= 0")
        offset = None
        if position > 0:
            offset = tuple(
                tuple(float(a) for a in d)
                for d in position * rng.standard_normal((N_PHASES * COILS_PER_PHASE, 3))
            )
        return cls(
            tuple(float(x) for x in rem),
            tuple((float(a), float(b)) for a, b in tilt),
            tuple(float(x) for x in dturns),
            offset,
        )

    def apply_to_polarization(self, local: np.ndarray) -> np.ndarray:
        """Imperfect polarisations (n, 3) in the local (e_r, e_θ, e_z) basis from the ideal ones [T]."""
        local = np.asarray(local, dtype=float)
        if len(local) != len(self.remanence_factor):
            raise MlrtInputError(
                f"`imperfections` has {len(self.remanence_factor)} segments; the ring has {len(local)}"
            )
        out = np.empty_like(local)
        tilt = np.asarray(self.polarization_tilt)
        for k, m in enumerate(local):
            norm = np.linalg.norm(m)
            d = m / norm
            e1 = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            e1 = e1 - d * (d @ e1)
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(d, e1)
            a = tilt[k, 0] * e1 + tilt[k, 1] * e2
            angle = np.linalg.norm(a)
            d_new = d if angle == 0 else np.cos(angle) * d + np.sin(angle) * a / angle
            out[k] = norm * self.remanence_factor[k] * d_new
        return out


def simulated_table_imperfections(config: Config) -> Imperfections | None:
    """The seeded errors of the simulated true table of `config`, or None without mismatch.

    `Imperfections.sample` with config.simulation.mismatch (1σ values) and the generator
    `default_rng(SeedSequence([config.simulation.seed, 1]))`: the draw `sim.truth` uses for
    Γ_true, so the field model of the default true table can ship (`field`, `shipped`).
    """
    mm = config.simulation.mismatch
    if mm.remanence == 0.0 and mm.polarization_angle == 0.0 and mm.turns == 0.0:
        return None
    rng = np.random.default_rng(np.random.SeedSequence([config.simulation.seed, 1]))
    return Imperfections.sample(
        config, rng, remanence=mm.remanence, polarization_angle=mm.polarization_angle, turns=mm.turns
    )
