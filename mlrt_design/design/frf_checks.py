"""The design conditions evaluated on a measured plant response (`mlrt-design check --frf`).

The measured P (applied command → measured position, `design.frf`) replaces the model's sampled
plant in every loop, at the measured frequencies only; the controller's blocks are the design's
own responses there (z = e^{jωT}, T the sample time):

    L_PID = z^(−n_d)·C·P                 L_DOB = z^(−n_d)·[(C + O_y)·P + O_u]     (`loops.loop_gain`)
    N_r   = z^(−n_d)·C·P / (1 + L)       λ = Q·(1 − N_r·G_ILC)                     (Eq. 25)

with C the discretised PID, O_y, O_u the observer from the measured position and from the
applied command, n_d the computation delay. Only points with coherence ≥ `COHERENCE_MIN` are
used (all, for a file without coherence). Evaluated, per loop:

- the PID loop's phase margin at the gain crossovers inside the measured band (log-linear
  interpolation between points), against checks.sampled_phase_margin_min_deg — a check;
- the observer loop's sensitivity peak Ms over the points, against observer.max_sensitivity —
  reported, with an advisory above it, as `check` does on the model;
- the PD learning law's factor |λ| (M3: PID loop, M4: with the observer): its maximum over the
  points (the ∞-norm over the measured band) against checks.ilc_norm_max — a check — and over
  the learning band (reported);
- coverage: whether the measurement lies inside the plant family's envelope (`design.family`):
  |P| within [|P_θ(1+r)|, |P_θ(1−r)|] and the phase of P/P_nominal within that of the family's
  extra sample of delay [−ωT, 0] — a check that fails at a point only when the measurement's
  whole confidence disk (`MeasuredFrf.radius`, 95 % simultaneous over the m points used:
  per point 1 − 0.05/m, Bonferroni) lies outside, and names the frequencies.

A measured band cannot show what lies beyond it: a crossover or a peak outside the band, and
closed-loop stability (a Nyquist count needs every frequency), are not evaluated here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mlrt_design import _validate as v
from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.checks import Check
from mlrt_design.design.convergence import _factor
from mlrt_design.design.frf import CONFIDENCE, MeasuredFrf
from mlrt_design.design.laws import law_trait
from mlrt_design.design.loops import loop_parts
from mlrt_design.design.pd_law import learning_band_hz

__all__ = [
    "FrfCheckReport",
    "frf_checks",
    "format_frf_checks",
    "loop_responses",
    "family_envelope",
    "COHERENCE_MIN",
    "usable_points",
    "measured_learning_responses",
    "MEASURED_MEMBERS",
]

#: points with a coherence below this are not used [-]
COHERENCE_MIN = 0.9


def loop_responses(config: Config, frf: MeasuredFrf) -> dict[str, np.ndarray]:
    """L and N_r of the PID loop and the observer loop with the measured P (module docstring).

    Returns
    -------
    dict
        "L_pid", "L_dob", "Nr_pid", "Nr_dob": complex arrays on ``frf.frequencies_hz``.
    """
    parts = loop_parts(config, frf.axis, sampled=True, observer=True)
    w = 2.0 * np.pi * frf.frequencies_hz
    z = np.exp(1j * w * parts.dt)
    c = ss_response(parts.controller, w)
    o_y = ss_response(parts.observer, w, 0, 0)
    o_u = ss_response(parts.observer, w, 0, 1)
    d = z ** (-parts.delay)
    p = frf.response
    l_pid = d * c * p
    l_dob = d * ((c + o_y) * p + o_u)
    return {"L_pid": l_pid, "L_dob": l_dob, "Nr_pid": l_pid / (1 + l_pid), "Nr_dob": d * c * p / (1 + l_dob)}


def family_envelope(config: Config, frf: MeasuredFrf) -> dict[str, np.ndarray]:
    """The plant family's envelope of P at the measured frequencies: "nominal" (complex), "mag_low",
    "mag_high" [unit of P], "phase_low_deg", "phase_high_deg" (of P/P_nominal) [deg]."""
    r = config.ilc.plant_range
    w = 2.0 * np.pi * frf.frequencies_hz
    nominal = ss_response(loop_parts(config, frf.axis, sampled=True).plant, w)
    mags = [
        np.abs(ss_response(loop_parts(config, frf.axis, sampled=True, theta_scale=s).plant, w))
        for s in (1 + r, 1 - r)
    ]
    ts = config.actuation.sample_time
    return {
        "nominal": nominal,
        "mag_low": np.minimum(*mags),
        "mag_high": np.maximum(*mags),
        "phase_low_deg": -np.degrees(w * ts),
        "phase_high_deg": np.zeros_like(w),
    }


def _crossover_margins(f: np.ndarray, loop: np.ndarray) -> list[tuple[float, float]]:
    """(crossover [Hz], phase margin [deg]) at every |L| = 1 between consecutive points."""
    lm = np.log(np.abs(loop))
    ph = np.unwrap(np.angle(loop))
    out = []
    for i in np.nonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))[0]:
        t = lm[i] / (lm[i] - lm[i + 1])
        fc = float(np.exp(np.log(f[i]) + t * (np.log(f[i + 1]) - np.log(f[i]))))
        phase = np.degrees(ph[i] + t * (ph[i + 1] - ph[i]))
        out.append((fc, float(abs(np.mod(phase, 360.0) - 180.0))))
    return out


def _bands(f: np.ndarray) -> str:
    """Frequencies as readable ranges: "0.5–2 Hz, 150 Hz"."""
    return (
        ", ".join(f"{x:.3g} Hz" for x in f) if f.size <= 4 else f"{f.size} points, {f[0]:.3g}–{f[-1]:.3g} Hz"
    )


@dataclass(frozen=True)
class FrfCheckReport:
    """The checks on the measured response, the figures behind them and advisories."""

    axis: str
    checks: tuple[Check, ...]
    figures: dict
    notes: tuple[str, ...] = ()
    outside_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def ok(self) -> bool:
        """Every check on the measured response passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def to_dict(self) -> dict:
        return json_safe(
            {
                "axis": self.axis,
                "ok": self.ok,
                "checks": [c.to_dict() for c in self.checks],
                "figures": self.figures,
                "notes": list(self.notes),
                "outside_family_hz": self.outside_hz.tolist(),
            }
        )


def usable_points(config: Config, frf: MeasuredFrf, coherence_min: float = COHERENCE_MIN) -> MeasuredFrf:
    """The points of `frf` the checks and the syntheses use: coherence ≥ `coherence_min` (all, for a
    file without coherence) and below the Nyquist frequency 1/(2T).

    Raises
    ------
    MlrtInputError
        An axis not in `dynamics.AXES`, a sample time other than the configured one, or no point left.
    """
    from mlrt_design.dynamics import AXES

    v.one_of("axis", frf.axis, AXES)
    v.in_range("coherence_min", coherence_min, 0.0, 1.0, closed=False)
    ts = config.actuation.sample_time
    if frf.sample_time and abs(frf.sample_time - ts) > 1e-9 * ts:
        v.fail("--frf", f"a response sampled at the configured {ts:g} s", frf.sample_time)
    keep = frf.reliable(coherence_min) & (frf.frequencies_hz < 0.5 / ts)
    if not np.any(keep):
        v.fail("--frf", f"at least one point with coherence ≥ {coherence_min:g} below Nyquist", frf.source)
    return MeasuredFrf(
        frf.axis,
        frf.frequencies_hz[keep],
        frf.response[keep],
        None if frf.coherence is None else frf.coherence[keep],
        None if frf.std is None else frf.std[keep],
        frf.quantity,
        frf.source,
        frf.sample_time,
        frf.info,
    )


#: names of the measured FRF's members in the syntheses' family (`tune --frf`)
MEASURED_MEMBERS = ("measured FRF, PID", "measured FRF, DOB")


def measured_learning_responses(config: Config, frf: MeasuredFrf, band_hz: float):
    """The measured plant as two extra members of the learning-law synthesis' family: N_r of the PID
    loop (M3) and of the loop with the observer (M4) on the usable points (`usable_points`), as a
    `pd_law.FamilyResponses` (band: the points ≤ `band_hz` [Hz], which come first)."""
    from mlrt_design.design.pd_law import FamilyResponses

    sub = usable_points(config, frf)
    r = loop_responses(config, sub)
    return FamilyResponses(
        MEASURED_MEMBERS,
        sub.frequencies_hz,
        np.array([r["Nr_pid"], r["Nr_dob"]]),
        int(np.sum(sub.frequencies_hz <= band_hz)),
        config.actuation.sample_time,
        config.ilc.q_damping,
        config.ilc.filtering == "zero-phase",
    )


def frf_checks(config: Config, frf: MeasuredFrf, *, coherence_min: float = COHERENCE_MIN) -> FrfCheckReport:
    """Evaluate the design conditions on the measured response `frf` (module docstring).

    Parameters
    ----------
    config : Config
        The design (controller, observer, learning law, limits, plant_range).
    frf : MeasuredFrf
        The measured plant of one axis (z, gamma or any axis of `dynamics.AXES`).
    coherence_min : float, optional
        Points below this coherence are not used [-], in [0, 1).

    Returns
    -------
    FrfCheckReport

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17 (the loop) and
       Theorem 1, Eq. 25 (the learning factor).
    """
    sub = usable_points(config, frf, coherence_min)
    a = sub.axis
    f = sub.frequencies_hz
    resp = loop_responses(config, sub)
    lim = config.checks
    span = f"measured {f[0]:.3g}–{f[-1]:.3g} Hz, {f.size} points with coherence ≥ {coherence_min:g}"
    checks: list[Check] = []
    notes: list[str] = []
    figures: dict = {"points": int(f.size), "band_hz": [float(f[0]), float(f[-1])]}

    cross = _crossover_margins(f, resp["L_pid"])
    if cross:
        fc, pm = min(cross, key=lambda x: x[1])
        figures.update(pid_crossover_hz=fc, pid_phase_margin_deg=pm)
        checks.append(
            Check(
                f"{a}.frf.pid.phase_margin",
                bool(pm >= lim.sampled_phase_margin_min_deg),
                pm,
                float(lim.sampled_phase_margin_min_deg),
                f"phase margin of the sampled PID loop on the measured plant at {fc:.3g} Hz ({span})",
                ">=",
            )
        )
    else:
        checks.append(
            Check(
                f"{a}.frf.pid.phase_margin",
                False,
                None,
                float(lim.sampled_phase_margin_min_deg),
                f"no gain crossover of the PID loop inside the measured band ({span}): measure a wider band",
                ">=",
            )
        )
    ms_pid = float(np.max(1.0 / np.abs(1.0 + resp["L_pid"])))
    ms_dob = 1.0 / np.abs(1.0 + resp["L_dob"])
    i = int(np.argmax(ms_dob))
    figures.update(pid_ms=ms_pid, dob_ms=float(ms_dob[i]), dob_ms_hz=float(f[i]))
    if ms_dob[i] > config.observer.max_sensitivity:
        notes.append(
            f"advisory: the observer loop's Ms on the measured plant is {ms_dob[i]:.3g} at {f[i]:.3g} Hz, "
            f"above observer.max_sensitivity = {config.observer.max_sensitivity:g}"
        )

    if law_trait(config.ilc.law, "frequency_gated"):
        band = learning_band_hz(config)
        in_band = f <= band
        for loop, nr in (("pid", resp["Nr_pid"]), ("dob", resp["Nr_dob"])):
            lam = np.abs(_factor(config, f, nr, True)[2])
            j = int(np.argmax(lam))
            figures[f"ilc_{loop}_norm"] = float(lam[j])
            figures[f"ilc_{loop}_norm_hz"] = float(f[j])
            figures[f"ilc_{loop}_band"] = float(np.max(lam[in_band])) if np.any(in_band) else None
            label = "the PID loop (M3)" if loop == "pid" else "the loop with the observer (M4)"
            checks.append(
                Check(
                    f"{a}.frf.ilc.{loop}.convergence_norm",
                    bool(lam[j] < lim.ilc_norm_max),
                    float(lam[j]),
                    float(lim.ilc_norm_max),
                    f"max |Q(1 − N_r·G_ILC)| of {label} on the measured plant at {f[j]:.3g} Hz ({span})",
                    "<",
                )
            )
    else:
        notes.append(
            f"the learning law {config.ilc.law!r} is gated by its lifted map, which a frequency response "
            "does not give: its convergence is not evaluated on the measurement"
        )

    env = family_envelope(config, sub)
    mag = np.abs(sub.response)
    # simultaneous over the points (Bonferroni): a point flagged at per-point 95 % would flag ~5 % of an
    # exact measurement's points
    simultaneous = 1.0 - (1.0 - CONFIDENCE) / f.size
    rad = sub.radius(simultaneous) if sub.std is not None else np.zeros_like(mag)
    rad = np.nan_to_num(rad, nan=0.0)
    rel = np.minimum(rad / mag, 1.0)
    ph = np.degrees(np.angle(sub.response / env["nominal"]))
    dph = np.degrees(np.arcsin(rel))
    # beyond the envelope by more than rounding (a member of the family itself lies on its edge)
    tol, tol_deg = 1e-9, 1e-7
    outside = (
        (mag - rad > env["mag_high"] * (1 + tol))
        | (mag + rad < env["mag_low"] * (1 - tol))
        | (ph - dph > env["phase_high_deg"] + tol_deg)
        | (ph + dph < env["phase_low_deg"] - tol_deg)
    )
    figures["outside_family_points"] = int(np.sum(outside))
    checks.append(
        Check(
            f"{a}.frf.family_covers_measurement",
            not bool(np.any(outside)),
            int(np.sum(outside)),
            0,
            (
                "points where the measured response (with its 95 % bound, simultaneous over the points) lies "
                "outside the plant family's "
                f"envelope (θ × (1 ± {config.ilc.plant_range:g}), delay + 0 or 1 sample)"
                + (f": {_bands(f[outside])}" if np.any(outside) else "")
                + " — the family the design was checked on does not hold the table there"
            ),
            "<=",
        )
    )
    return FrfCheckReport(a, tuple(checks), figures, tuple(notes), f[outside])


def format_frf_checks(report: FrfCheckReport) -> str:
    """The readable lines of `report` for `mlrt-design check --frf`."""
    lines = [f"measured plant of axis {report.axis} (check --frf):"]
    width = max(len(c.name) for c in report.checks)
    for c in report.checks:
        value = "n/a" if c.value is None else f"{c.value:.4g}" if isinstance(c.value, float) else str(c.value)
        lines.append(
            f"{'PASS' if c.passed else 'FAIL'}  {c.name:<{width}}  value {value:>12}  limit {c.limit:g}"
        )
    fig = report.figures
    if "dob_ms" in fig:
        lines.append(
            f"  Ms on the measured points: PID loop {fig['pid_ms']:.3g}, with the observer {fig['dob_ms']:.3g}"
        )
    lines.extend(f"note: {n}" for n in report.notes)
    n_fail = len(report.failed)
    lines.append(
        "all checks on the measured response passed"
        if not n_fail
        else f"{n_fail} of {len(report.checks)} checks on the measured response FAILED"
    )
    return "\n".join(lines)
