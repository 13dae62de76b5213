"""How closely the fitted field model (`magnetics.field`) reproduces Magpylib's exact field,
measured where the force is integrated: at the coils' quadrature nodes at the nominal pose.

The reference is the full ring summed segment by segment with Magpylib's `CylinderSegment`
(exact closed form), an independent route: the model itself samples one reference segment and
assembles the ring by FFT convolution. The report states these measured figures instead of a
remembered one. Magpylib's field at the sampled nodes (19 200 segment evaluations, seconds) is a
function of the ring and the points alone, so it is kept in the disk cache
(`mlrt_design._codegen.cache_dir`) under a key of both and of Magpylib's version, as the field
model's kernel is; the model's field is evaluated every time.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from mlrt_design._codegen import cache_dir, cached_array
from mlrt_design.config import Config

__all__ = ["FieldAccuracy", "field_accuracy", "exact_ring_field"]

#: nodes sampled (fixed seed): the relative RMS over 400 nodes is stable to a few % of itself
_SAMPLES = 400


@dataclass(frozen=True)
class FieldAccuracy:
    """Field model against the exact field at `n_points` coil nodes, table at `pose`.

    Attributes
    ----------
    rms_relative : float
        RMS of |B_model − B_exact| over RMS |B_exact| [-].
    max_relative : float
        The largest component error over the largest |B_exact| component [-].
    n_points : int
        Number of coil nodes compared.
    pose : tuple[float, ...]
        The table's pose (x, y, z, α, β, γ) [m, rad].
    harmonics : int
        Number of harmonics of the fitted field model.
    coefficients : int
        Number of coefficients of the fitted field model.
    """

    rms_relative: float
    max_relative: float
    n_points: int
    pose: tuple[float, ...]
    harmonics: int
    coefficients: int

    def to_dict(self) -> dict:
        return {
            "rms_relative": self.rms_relative,
            "max_relative": self.max_relative,
            "n_points": self.n_points,
            "pose": list(self.pose),
            "harmonics": self.harmonics,
            "coefficients": self.coefficients,
        }


def field_accuracy(config: Config, pose) -> FieldAccuracy:
    """Measure the field model's error at the quadrature nodes (module docstring).

    Parameters
    ----------
    config : Config
        Machine parameters (ring, coils, quadrature).
    pose : array_like, shape (6,)
        Table pose x, y, z [m], α, β, γ [rad]; the nominal pose of the force constants.

    Returns
    -------
    FieldAccuracy
    """
    from mlrt_design.magnetics import coil_nodes, field_model, flux_density
    from mlrt_design.magnetics.geometry import rotation_matrix

    pose = np.asarray(pose, dtype=float)
    nodes = coil_nodes(config).positions
    pick = np.random.default_rng(0).choice(len(nodes), size=min(_SAMPLES, len(nodes)), replace=False)
    points = nodes[np.sort(pick)]
    rot = rotation_matrix(*pose[3:])
    exact = exact_ring_field(config, (points - pose[:3]) @ rot) @ rot.T
    model = flux_density(points, pose, config)
    err = model - exact
    fitted = field_model(config)
    return FieldAccuracy(
        rms_relative=float(np.sqrt(np.mean(err**2) / np.mean(exact**2))),
        max_relative=float(np.max(np.abs(err)) / np.max(np.abs(exact))),
        n_points=len(points),
        pose=tuple(float(x) for x in pose),
        harmonics=len(fitted.harmonics),
        coefficients=fitted.n_coefficients,
    )


def exact_ring_field(config: Config, points: np.ndarray) -> np.ndarray:
    """B (N, 3) [T] of the ideal ring of `config` at `points` (N, 3) [m] in the mover frame, by
    Magpylib's `CylinderSegment` summed over the segments (Eq. 1's field), disk-cached (module
    docstring)."""
    import magpylib

    from mlrt_design.magnetics import magnet_segments

    points = np.ascontiguousarray(points, dtype=float)
    segments = [
        (
            list(map(float, s.polarization)),
            [s.r_inner, s.r_outer, s.height, float(np.degrees(s.phi_start)), float(np.degrees(s.phi_end))],
            s.z_bottom + 0.5 * s.height,
        )
        for s in magnet_segments(config)
    ]
    blob = json.dumps([magpylib.__version__, segments]).encode() + points.tobytes()
    path = cache_dir() / f"exact_ring_field_{hashlib.sha256(blob).hexdigest()[:24]}.npy"

    def summed() -> np.ndarray:
        ring = magpylib.Collection(
            [
                magpylib.magnet.CylinderSegment(
                    polarization=tuple(pol), dimension=tuple(dim), position=(0.0, 0.0, z_mid)
                )
                for pol, dim, z_mid in segments
            ]
        )
        return np.asarray(ring.getB(points), dtype=float)

    return cached_array(path, summed)
