"""A measured frequency response: estimate from periodic data, confidence bounds, CSV in and out.

The estimator (`estimate_frf`) is the one for periodic excitation with averaged spectra
(Pintelon & Schoukens, *System Identification: A Frequency Domain Approach*, 2nd ed. 2012,
Sect. 2.5 and 7.2): with P steady-state periods of the excitation, the DFT of each period of the
input U_p(k) and the output Y_p(k) at the excited lines k, their means Ū, Ȳ and the sample
(co)variances σ²_U, σ²_Y, σ_YU over the periods,

    Ĝ(k)      = Ȳ(k) / Ū(k)
    σ²_Ĝ(k)   = |Ĝ|²/P · (σ²_Y/|Ȳ|² + σ²_U/|Ū|² − 2·Re(σ_YU/(Ȳ·Ū*)))        (first order)
    γ²(k)     = |Σ_p Y_p U_p*|² / (Σ_p |U_p|² · Σ_p |Y_p|²)                 (coherence over the periods)

Whole periods of a periodic signal have no leakage (rectangular window, exact DFT lines), and
noise in U as well as in Y (closed loop: the controller feeds the sensor noise back into U)
averages out of Ȳ/Ū, so Ĝ is consistent where the classical H1 = S_yu/S_uu of closed-loop
data is biased. The error of Ĝ is approximately circular complex Gaussian: the true response
lies, with probability c, within the radius σ̂_Ĝ·√F⁻¹(c; 2, 2(P − 1)) of Ĝ (`MeasuredFrf.radius`;
σ̂ estimated from the P periods; c = 95 %, P = 30: 1.79·σ̂), i.e. within a relative magnitude error
of radius/|Ĝ| and a phase error of arcsin(radius/|Ĝ|). First order in the noise: valid where the
coherence is high (at low coherence σ̂ overstates the error).

CSV (`MeasuredFrf.to_csv`, `read_frf`): ``#`` comment lines, then a header row and one row per
frequency, comma-separated. Columns: ``frequency_hz`` and either ``re, im`` or ``magnitude,
phase_deg`` (linear magnitude in the response's unit, phase in degrees), optionally ``coherence``
[-] and ``std`` (σ_Ĝ, same unit as the response); a ``# periods_averaged: P`` comment gives the
bounds their degrees of freedom, ``# axis:`` and ``# sample_time:`` (s) the axis and the sampling.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlrt_design._atomic import write_bytes_atomically
from mlrt_design._json import json_safe
from mlrt_design._validate import fail

__all__ = ["MeasuredFrf", "estimate_frf", "read_frf", "CONFIDENCE", "ESTIMATOR", "PLANT_QUANTITY"]

#: probability of the confidence bounds [-]
CONFIDENCE = 0.95
#: what `estimate_frf` computes
ESTIMATOR = (
    "periodic excitation, averaged spectra: Ĝ = Ȳ/Ū over the steady-state periods, σ_Ĝ from the "
    "periods' sample (co)variances (Pintelon & Schoukens 2012, Sect. 2.5)"
)
#: the quantity an identification of the table measures (`sim.identification`)
PLANT_QUANTITY = (
    "plant P: applied command u_applied [N or N·m] → measured position [m or rad] (the median "
    "filter's output), closed loop, indirect method P = Y/U"
)


@dataclass(frozen=True)
class MeasuredFrf:
    """A frequency response on measured points.

    Attributes
    ----------
    axis : str
        The axis.
    frequencies_hz : numpy.ndarray
        The measured frequencies, shape (m,) [Hz].
    response : numpy.ndarray
        The response, complex, shape (m,) [m/N or rad/(N·m) for the plant].
    coherence : numpy.ndarray or None
        Coherence per frequency, shape (m,) [-]; None: not measured.
    std : numpy.ndarray or None
        σ of the response (circular complex), shape (m,) [the response's unit]; None: not
        measured.
    quantity : str
        What was measured (default `PLANT_QUANTITY`).
    source : str
        Where it comes from.
    sample_time : float
        Sample time of the measurement [s]; 0: unknown.
    info : dict
        Details of the experiment (periods, amplitude, …).
    """

    axis: str
    frequencies_hz: np.ndarray
    response: np.ndarray
    coherence: np.ndarray | None = None
    std: np.ndarray | None = None
    quantity: str = PLANT_QUANTITY
    source: str = ""
    sample_time: float = 0.0
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        f = np.asarray(self.frequencies_hz, dtype=float)
        g = np.asarray(self.response, dtype=complex)
        if f.ndim != 1 or f.size == 0 or g.shape != f.shape:
            fail("frequencies_hz", "a non-empty 1-D array the shape of `response`", f.shape)
        if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(np.diff(f) > 0)):
            fail("frequencies_hz", "positive, finite and increasing [Hz]", f"{f[:3]}…")
        if not np.all(np.isfinite(g)):
            fail("response", "finite complex values", "non-finite entries")
        for name in ("coherence", "std"):
            x = getattr(self, name)
            if x is not None:
                x = np.asarray(x, dtype=float)
                if x.shape != f.shape or not np.all(np.isfinite(x)) or np.any(x < 0):
                    fail(name, "finite, non-negative, one per frequency", f"shape {x.shape}")
                object.__setattr__(self, name, x)
        if self.coherence is not None and np.any(self.coherence > 1.0 + 1e-9):
            fail("coherence", "in [0, 1]", float(np.max(self.coherence)))
        object.__setattr__(self, "frequencies_hz", f)
        object.__setattr__(self, "response", g)

    # -- bounds -------------------------------------------------------------------------------------
    def radius(self, confidence: float = CONFIDENCE) -> np.ndarray:
        """Radius of the `confidence` disk around each response point (NaN where std is unknown).

        σ_Ĝ·√F⁻¹(c; 2, 2(P − 1)) with P the periods averaged (``info["periods_averaged"]``): σ_Ĝ is
        itself estimated from the P periods, so |Ĝ − G|²/σ̂²_Ĝ follows Fisher's F with 2 and
        2(P − 1) degrees of freedom (circular complex errors); without P, the known-σ limit
        σ_Ĝ·√(−ln(1 − c)) (Rayleigh).
        """
        if self.std is None:
            return np.full(self.frequencies_hz.shape, np.nan)
        p = int(self.info.get("periods_averaged", 0) or 0)
        if p >= 2:
            from scipy.stats import f as fisher

            return self.std * math.sqrt(float(fisher.ppf(confidence, 2, 2 * (p - 1))))
        return self.std * math.sqrt(-math.log(1.0 - confidence))

    def magnitude_bound(self, confidence: float = CONFIDENCE) -> np.ndarray:
        """Relative magnitude error bound radius/|G| [-] at `confidence`."""
        return self.radius(confidence) / np.abs(self.response)

    def phase_bound_deg(self, confidence: float = CONFIDENCE) -> np.ndarray:
        """Phase error bound arcsin(radius/|G|) [deg] at `confidence` (90° where radius ≥ |G|)."""
        rel = np.minimum(self.magnitude_bound(confidence), 1.0)
        return np.degrees(np.arcsin(rel))

    def reliable(self, coherence_min: float) -> np.ndarray:
        """Mask of the points with coherence ≥ `coherence_min` (all points when none is given)."""
        if self.coherence is None:
            return np.ones(self.frequencies_hz.shape, dtype=bool)
        return self.coherence >= coherence_min

    # -- views --------------------------------------------------------------------------------------
    def to_frd(self):
        """The response as a python-control `FrequencyResponseData` (ω [rad/s]; dt the sample time)."""
        import control as ct

        w = 2.0 * np.pi * self.frequencies_hz
        if self.sample_time:
            return ct.frd(self.response, w, dt=self.sample_time)
        return ct.frd(self.response, w)

    def to_dict(self) -> dict:
        return json_safe(
            {
                "axis": self.axis,
                "quantity": self.quantity,
                "source": self.source,
                "sample_time": self.sample_time,
                "frequencies_hz": self.frequencies_hz.tolist(),
                "re": self.response.real.tolist(),
                "im": self.response.imag.tolist(),
                "coherence": None if self.coherence is None else self.coherence.tolist(),
                "std": None if self.std is None else self.std.tolist(),
                "info": self.info,
            }
        )

    def csv_text(self) -> str:
        """The CSV text (module docstring): comments, header, rows with re/im."""
        buf = io.StringIO()
        buf.write(f"# axis: {self.axis}\n# quantity: {self.quantity}\n# source: {self.source}\n")
        buf.write(f"# sample_time: {self.sample_time!r}\n")
        for k, v in self.info.items():
            buf.write(f"# {k}: {v}\n")
        cols = ["frequency_hz", "re", "im"]
        cols += ["coherence"] if self.coherence is not None else []
        cols += ["std"] if self.std is not None else []
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for i, f in enumerate(self.frequencies_hz):
            row = [repr(float(f)), repr(float(self.response[i].real)), repr(float(self.response[i].imag))]
            if self.coherence is not None:
                row.append(repr(float(self.coherence[i])))
            if self.std is not None:
                row.append(repr(float(self.std[i])))
            w.writerow(row)
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write the CSV atomically; returns the path."""
        return write_bytes_atomically(path, self.csv_text().encode("utf-8"))

    def _repr_html_(self) -> str:
        coh = (
            ""
            if self.coherence is None
            else f", coherence ≥ 0.9 at {int(np.sum(self.coherence >= 0.9))} points"
        )
        return (
            f"<b>Measured FRF</b> of axis {self.axis}: {self.frequencies_hz.size} points from "
            f"{self.frequencies_hz[0]:.3g} to {self.frequencies_hz[-1]:.3g} Hz{coh}<br>{self.quantity}"
        )


def estimate_frf(
    u: np.ndarray,
    y: np.ndarray,
    sample_time: float,
    lines: np.ndarray,
    *,
    axis: str,
    quantity: str = PLANT_QUANTITY,
    source: str = "",
    info: dict | None = None,
) -> MeasuredFrf:
    """Ĝ = Ȳ/Ū with σ_Ĝ and the coherence from P periods of periodic data (module docstring).

    Parameters
    ----------
    u, y : ndarray, shape (P, N)
        Input and output, one steady-state period per row (P ≥ 2) [units of the input, output].
    sample_time : float
        [s]; the lines' frequencies are k/(N·sample_time).
    lines : ndarray of int
        The excited DFT lines k (1 ≤ k < N/2).
    axis, quantity, source, info
        Carried into the result.

    Returns
    -------
    MeasuredFrf
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim != 2 or u.shape != y.shape or u.shape[0] < 2:
        fail("u, y", "arrays of shape (periods ≥ 2, samples per period), equal", (u.shape, y.shape))
    p, n = u.shape
    k = np.asarray(lines, dtype=int)
    if k.size == 0 or np.any(k < 1) or np.any(k >= n / 2):
        fail("lines", f"excited DFT lines in [1, {n // 2})", k)
    uk = np.fft.rfft(u, axis=1)[:, k]
    yk = np.fft.rfft(y, axis=1)[:, k]
    um, ym = uk.mean(axis=0), yk.mean(axis=0)
    du, dy = uk - um, yk - ym
    var_u = np.sum(np.abs(du) ** 2, axis=0) / (p - 1)
    var_y = np.sum(np.abs(dy) ** 2, axis=0) / (p - 1)
    cov_yu = np.sum(dy * np.conj(du), axis=0) / (p - 1)
    g = ym / um
    rel = var_y / np.abs(ym) ** 2 + var_u / np.abs(um) ** 2 - 2.0 * np.real(cov_yu / (ym * np.conj(um)))
    std = np.abs(g) * np.sqrt(np.maximum(rel, 0.0) / p)
    syu = np.sum(yk * np.conj(uk), axis=0)
    coh = np.abs(syu) ** 2 / (np.sum(np.abs(uk) ** 2, axis=0) * np.sum(np.abs(yk) ** 2, axis=0))
    f = k / (n * sample_time)
    return MeasuredFrf(
        axis,
        f,
        g,
        np.clip(coh, 0.0, 1.0),
        std,
        quantity,
        source,
        float(sample_time),
        {"estimator": ESTIMATOR, "periods_averaged": p, **(info or {})},
    )


def read_frf(path: str | Path, *, axis: str | None = None) -> MeasuredFrf:
    """Read a measured FRF from CSV (module docstring for the format).

    Parameters
    ----------
    path : str or Path
        The file.
    axis : str, optional
        The axis (default the file's ``# axis:`` comment, else "z").

    Returns
    -------
    MeasuredFrf

    Raises
    ------
    MlrtInputError
        A missing or unreadable file, unknown columns, or values that are not numbers.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        fail("--frf", "a readable UTF-8 CSV file", str(p), str(exc))
    meta: dict[str, str] = {}
    rows = []
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            key, _, value = s[1:].partition(":")
            meta[key.strip()] = value.strip()
            continue
        rows.append(s)
    if len(rows) < 2:
        fail("--frf", "a CSV with a header row and at least one data row", str(p))
    header = [h.strip().lower() for h in next(csv.reader([rows[0]]))]
    data = []
    for i, r in enumerate(csv.reader(rows[1:]), start=2):
        try:
            data.append([float(x) for x in r])
        except ValueError:
            fail("--frf", "numbers in every data row", f"row {i}: {r}", str(p))
        if len(data[-1]) != len(header):
            fail("--frf", f"{len(header)} values per row (the header's)", f"row {i}: {r}", str(p))
    a = np.array(data)
    col = {h: a[:, j] for j, h in enumerate(header)}
    if "frequency_hz" not in col:
        fail("--frf", "a CSV with a frequency_hz column", header, str(p))
    if {"re", "im"} <= col.keys():
        g = col["re"] + 1j * col["im"]
    elif {"magnitude", "phase_deg"} <= col.keys():
        g = col["magnitude"] * np.exp(1j * np.radians(col["phase_deg"]))
    else:
        fail("--frf", "columns re, im or magnitude, phase_deg", header, str(p))
    known = {"frequency_hz", "re", "im", "magnitude", "phase_deg", "coherence", "std"}
    if set(header) - known:
        fail("--frf", "columns among " + ", ".join(sorted(known)), header, str(p))
    try:
        ts = float(meta.get("sample_time", "0") or 0.0)
        periods = int(meta.get("periods_averaged", "0") or 0)
    except ValueError:
        ts, periods = 0.0, 0
    return MeasuredFrf(
        axis or meta.get("axis", "z"),
        col["frequency_hz"],
        g,
        col.get("coherence"),
        col.get("std"),
        meta.get("quantity", PLANT_QUANTITY),
        meta.get("source", str(p)),
        ts,
        {"periods_averaged": periods} if periods else {},
    )
