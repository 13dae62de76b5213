"""Observer design: σ and the velocity filter for the most low-frequency rejection (Eq. 15–17).

The publication fixes L = σ = 1000 rad/s and the toolkit's analysis (`dob`) only checks it. Here
the two parameters the observer has — σ [rad/s] and the velocity estimate's filter f_v [Hz]
(`observer.velocity_filter_hz`) — are chosen:

    minimise   |T_dy,DOB / T_dy,PID| at 2 Hz          (the complex disturbance's frequency)
    subject to Ms ≤ observer.max_sensitivity           every observer member of the plant family
               noise gain ≤ observer.max_noise_gain_ratio   (`design.family`: θ × (1 ± r) and
               closed loop stable                            nominal, configured delay and one more)

where the noise gain is the peak of sensor noise → commanded force with the observer over the
same peak with the PID alone (each member against its own PID loop). Every loop is the sampled
one with the median filter's lag (`loops.measurement_lag`).

Optimiser (`METHOD`): nested one-dimensional searches, no gradient. For a fixed f_v the
constraints fail beyond a largest σ (a larger σ raises the loop's high-frequency gain: Ms and
the noise gain grow, the pole near z = −1 moves out) while the rejection at 2 Hz improves with σ,
so the best σ for that filter is the feasibility boundary, found by a log scan (6 per decade) up
to the first failing σ and bisection in log σ (the same scheme as `dob.max_sigma`; a scan, not a bracket, because the
margins need not vary monotonically far from the boundary). Over f_v the boundary σ*(f_v) rises
while Ms binds (a faster velocity estimate adds less lag) and falls once the noise gain binds,
so the best filter is found by a coarse log grid and bounded Brent (scipy `minimize_scalar`)
in the best grid cell. A gradient NLP (CasADi `nlpsol`) is not used: Ms is a peak over frequency
and stability a yes/no, both non-smooth in (σ, f_v), and two variables are cheap to search.

The loops are θ-free: the PID is tuned per axis for the same crossover and margin (gains ∝ θ)
and the observer uses the axis's θ, so L(z) and every ratio here are the same on every axis.
The synthesis runs on `DESIGN_AXIS` and reports every axis (tested equal).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.dob import _peak, _pm_ms, _stable
from mlrt_design.design.estimate_bandwidth import effective_bandwidth_hz
from mlrt_design.design.family import plant_family
from mlrt_design.design.loops import closed_loop, loop_gain, loop_parts
from mlrt_design.design.margins import frequency_grid
from mlrt_design.design.observer import observer_from_parameters
from mlrt_design.dynamics import AXES, axis_inertia

__all__ = [
    "ObserverSynthesis",
    "ObserverTradeoff",
    "observer_metrics",
    "observer_tradeoff",
    "synthesize_observer",
    "DESIGN_AXIS",
    "METHOD",
]

#: axis the synthesis runs on (every axis has the same normalised loop, module docstring)
DESIGN_AXIS = "z"
#: frequency [Hz] of the rejection the synthesis maximises (the complex disturbance's 2 Hz)
REJECTION_HZ = 2.0
#: σ search range [rad/s]
SIGMA_RANGE = (10.0, 1.0e4)
#: velocity-filter search range [Hz]; the upper end is a fraction of the sample rate (below Nyquist)
VELOCITY_FILTER_MIN_HZ = 10.0
VELOCITY_FILTER_MAX_FRACTION = 0.45
METHOD = (
    "nested 1-D searches: largest feasible σ per velocity filter by a log scan (6 per decade) up to "
    "the first failure and bisection to 1 %; the filter by a 7-point log grid and bounded Brent (scipy minimize_scalar) "
    "in the best cell; no gradient NLP because Ms (a peak over frequency) and stability are "
    "non-smooth in (σ, f_v)"
)

Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class _Point:
    """Metrics of one (σ, f_v) over the family's observer members."""

    ms_family: float  # worst Ms, inf if a member is unstable
    ms_member: str  # the member with that Ms
    noise_gain: float  # worst noise → input peak ratio DOB / PID alone
    rejection: float  # |T_dy,DOB / T_dy,PID| at REJECTION_HZ, nominal member
    ms: float  # nominal θ, configured delay
    ms_extra_delay: float  # nominal θ, one more sample


class _Evaluator:
    """(σ, f_v) ↦ `_Point`, memoised; the PID-only loops resolved once."""

    def __init__(self, config: Config, axis: str, frf=None):
        self.config, self.axis = config, axis
        self.theta = float(axis_inertia(config, axis))
        self.lowpass_hz = config.observer.lowpass_hz
        self.members = [m for m in plant_family(config, axis) if m.observer]
        self.pid = [
            loop_parts(m.config, axis, sampled=True, observer=False, theta_scale=m.theta_scale)
            for m in self.members
        ]
        self.dt = self.pid[0].dt
        self.w = frequency_grid(self.dt, n=400)
        self.w_rej = np.array([2.0 * np.pi * REJECTION_HZ])
        self.noise_pid = [self._noise_peak(closed_loop(p)) for p in self.pid]
        self.t_dy_pid = [abs(ss_response(closed_loop(p), self.w_rej, 0, 1)[0]) for p in self.pid]
        self.measured = None if frf is None else _MeasuredLoop(config, frf)
        self.memo: dict[tuple[float, float], _Point] = {}
        self.evaluations = 0
        # points asked for, memo hits included: what one synthesis visits does not depend on what
        # an earlier one (sharing this cached evaluator) already computed
        self.calls = 0

    def _noise_peak(self, cl) -> float:
        """Peak of sensor noise → command of the closed loop `cl` (`dob._peak`: certified ∞-norm)."""
        return _peak(cl, self.w, np.abs(ss_response(cl, self.w, 1, 2)), _stable(cl), 1, 2)

    def __call__(self, sigma: float, fv: float) -> _Point:
        self.calls += 1
        key = (float(sigma), float(fv))
        if key not in self.memo:
            self.memo[key] = self._evaluate(*key)
        return self.memo[key]

    def _evaluate(self, sigma: float, fv: float) -> _Point:
        self.evaluations += 1
        o = observer_from_parameters(self.theta, sigma, self.lowpass_hz, fv, self.dt)
        ms_all, noise, rej, ms_nom, ms_d1 = [], [], np.nan, np.nan, np.nan
        for m, pid, n_pid, t_pid in zip(self.members, self.pid, self.noise_pid, self.t_dy_pid, strict=True):
            parts = dataclasses.replace(pid, observer=o)
            _, ms, stable = _pm_ms(loop_gain(parts), self.w)
            ms = ms if stable else float("inf")
            ms_all.append(ms)
            cl = closed_loop(parts)
            noise.append(_peak(cl, self.w, np.abs(ss_response(cl, self.w, 1, 2)), stable, 1, 2) / n_pid)
            if m.theta_scale == 1.0 and m.extra_delay == 0:
                rej = abs(ss_response(cl, self.w_rej, 0, 1)[0]) / t_pid
                ms_nom = ms
            elif m.theta_scale == 1.0 and m.extra_delay == 1:
                ms_d1 = ms
        names = [m.name for m in self.members]
        if self.measured is not None:
            ms_all.append(self.measured.ms(sigma, fv))
            names.append(self.measured.name)
        i = int(np.argmax(ms_all))
        return _Point(ms_all[i], names[i], max(noise), float(rej), ms_nom, ms_d1)


class _MeasuredLoop:
    """A measured plant P (`design.frf`) as one more observer member (`tune --frf`): the loop
    L = z^(−n_d)·[(C + O_y)·P + O_u] (`frf_checks.loop_responses`) on its usable points, with the
    candidate observer of the measured axis; Ms = max 1/|1 + L| over the points (a measurement is
    known only there; its closed-loop stability cannot be counted from a band)."""

    name = "measured FRF, DOB"

    def __init__(self, config: Config, frf):
        from mlrt_design.design.frf_checks import usable_points

        sub = usable_points(config, frf)
        parts = loop_parts(config, sub.axis, sampled=True, observer=False)
        self.w = 2.0 * np.pi * sub.frequencies_hz
        self.p = sub.response
        self.c = ss_response(parts.controller, self.w)
        self.d = np.exp(-1j * self.w * parts.dt * parts.delay)
        self.dt = parts.dt
        self.theta = float(axis_inertia(config, sub.axis))
        self.lowpass_hz = config.observer.lowpass_hz

    def ms(self, sigma: float, fv: float) -> float:
        o = observer_from_parameters(self.theta, sigma, self.lowpass_hz, fv, self.dt)
        loop = self.d * ((self.c + ss_response(o, self.w, 0, 0)) * self.p + ss_response(o, self.w, 0, 1))
        return float(np.max(1.0 / np.abs(1.0 + loop)))


def _violations(p: _Point, config: Config) -> list[str]:
    """Readable constraints `p` breaks (empty: feasible)."""
    obs, out = config.observer, []
    if not np.isfinite(p.ms_family):
        out.append(f"closed-loop stability of the loop {p.ms_member}")
    elif p.ms_family > obs.max_sensitivity:
        out.append(f"Ms ≤ {obs.max_sensitivity:g} of the loop {p.ms_member} (Ms {p.ms_family:.4g})")
    if p.noise_gain > obs.max_noise_gain_ratio:
        out.append(
            f"noise gain ≤ {obs.max_noise_gain_ratio:g} (observer.max_noise_gain_ratio; {p.noise_gain:.4g})"
        )
    return out


def _largest_sigma(ev: _Evaluator, fv: float) -> float:
    """Largest σ [rad/s] in SIGMA_RANGE meeting every constraint at filter `fv` (0: none does)."""
    lo_s, hi_s = np.log(SIGMA_RANGE[0]), np.log(SIGMA_RANGE[1])
    grid = np.linspace(lo_s, hi_s, int(round((hi_s - lo_s) / np.log(10.0) * 6)) + 1)

    def ok(log_sigma: float) -> bool:
        return not _violations(ev(float(np.exp(log_sigma)), fv), ev.config)

    if not ok(grid[0]):
        return 0.0
    hi = next((g for g in grid[1:] if not ok(g)), None)
    if hi is None:
        return float(np.exp(grid[-1]))
    lo = hi - (grid[1] - grid[0])
    while hi - lo > 0.01:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return float(np.exp(lo))


def observer_metrics(config: Config, axis: str = DESIGN_AXIS) -> dict:
    """The observer's figures for `config` on `axis` (the `before`/`after` keys of `ObserverSynthesis`).

    Parameters
    ----------
    config : Config
        The design (observer.sigma, observer.velocity_filter_hz, the PID, ilc.plant_range).
    axis : str
        The axis (every axis gives the same figures, module docstring).

    Returns
    -------
    dict
        sigma [rad/s]; velocity_filter_hz [Hz]; ms, ms_extra_delay: sensitivity peak of the nominal
        sampled loop with the observer, configured delay and one more sample [-]; ms_family: worst
        over the family's observer members [-] (inf: one is unstable); rejection_2hz: |T_dy| with
        the observer over PID alone at 2 Hz [-]; noise_gain: noise → input peak with the observer over
        PID alone, worst over the family [-]; effective_bandwidth_hz: D → D̂ with the velocity filter,
        sampled [Hz] (`dob.effective_bandwidth_hz`); bandwidth_hz: σ/2π [Hz].
    """
    obs = config.observer
    p = _evaluator(config, axis)(obs.sigma, obs.velocity_filter_hz)
    return {
        "sigma": float(obs.sigma),
        "velocity_filter_hz": float(obs.velocity_filter_hz),
        "ms": p.ms,
        "ms_extra_delay": p.ms_extra_delay,
        "ms_family": p.ms_family,
        "rejection_2hz": p.rejection,
        "noise_gain": p.noise_gain,
        "effective_bandwidth_hz": effective_bandwidth_hz(config, axis),
        "bandwidth_hz": float(obs.sigma / (2.0 * np.pi)),
    }


@functools.lru_cache(maxsize=16)  # two configurations × six axes in one synthesis
def _evaluator(config: Config, axis: str) -> _Evaluator:
    return _Evaluator(config, axis)


@dataclass(frozen=True)
class ObserverTradeoff:
    """The observer's trade-off at one velocity filter, against σ.

    Attributes
    ----------
    velocity_filter_hz : float
        The velocity filter the curve is taken at [Hz].
    sigma : numpy.ndarray
        Observer gains σ of the curve [rad/s].
    rejection_2hz : numpy.ndarray
        |T_dy| with the observer over PID alone at 2 Hz, per σ [-].
    ms_family : numpy.ndarray
        Worst sensitivity peak Ms over the family's observer members, per σ [-].
    ms_extra_delay : numpy.ndarray
        Ms of the nominal loop with one more sample of delay, per σ [-].
    noise_gain : numpy.ndarray
        Noise → input peak with the observer over PID alone, worst over the family, per σ [-].
    feasible : numpy.ndarray
        Boolean, per σ: every constraint holds.
    max_sensitivity : float
        The bound on Ms (observer.max_sensitivity) [-].
    max_noise_gain_ratio : float
        The bound on the noise gain (observer.max_noise_gain_ratio) [-].
    """

    velocity_filter_hz: float
    sigma: np.ndarray
    rejection_2hz: np.ndarray
    ms_family: np.ndarray
    ms_extra_delay: np.ndarray
    noise_gain: np.ndarray
    feasible: np.ndarray
    max_sensitivity: float
    max_noise_gain_ratio: float

    def to_dict(self) -> dict:
        return json_safe(
            {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in dataclasses.asdict(self).items()}
        )

    def plot(self, fig=None, *, marks=()):
        """A Figure: rejection at 2 Hz against Ms and against the noise gain; `marks`: (label, metrics
        dict) points to show, e.g. the publication's and the tuned design."""
        from mlrt_design.plotting.design import plot_observer_tradeoff

        return plot_observer_tradeoff(self, fig=fig, marks=marks)


def observer_tradeoff(
    config: Config, *, velocity_filter_hz: float | None = None, sigmas=None
) -> ObserverTradeoff:
    """The observer's trade-off curve: rejection at 2 Hz, Ms and noise gain against σ.

    Parameters
    ----------
    config : Config
        The design; its bounds mark the feasible points.
    velocity_filter_hz : float, optional
        Velocity filter [Hz]; default the configured one.
    sigmas : array_like, optional
        σ values [rad/s]; default 25 log-spaced from 10 to 10⁴.

    Returns
    -------
    ObserverTradeoff
    """
    fv = float(config.observer.velocity_filter_hz if velocity_filter_hz is None else velocity_filter_hz)
    sig = np.geomspace(*SIGMA_RANGE, 25) if sigmas is None else np.asarray(sigmas, dtype=float)
    ev = _evaluator(config, DESIGN_AXIS)
    pts = [ev(float(s), fv) for s in sig]
    return ObserverTradeoff(
        velocity_filter_hz=fv,
        sigma=sig,
        rejection_2hz=np.array([p.rejection for p in pts]),
        ms_family=np.array([p.ms_family for p in pts]),
        ms_extra_delay=np.array([p.ms_extra_delay for p in pts]),
        noise_gain=np.array([p.noise_gain for p in pts]),
        feasible=np.array([not _violations(p, config) for p in pts]),
        max_sensitivity=float(config.observer.max_sensitivity),
        max_noise_gain_ratio=float(config.observer.max_noise_gain_ratio),
    )


@dataclass(frozen=True)
class ObserverSynthesis:
    """Result of `synthesize_observer`.

    Attributes
    ----------
    config : Config
        The input configuration with the tuned observer.sigma and
        observer.velocity_filter_hz (the input unchanged when infeasible).
    feasible : bool
        Every constraint met.
    binding : str
        The constraint(s) active at the optimum, or the one no design meets, readable.
    before : dict
        `observer_metrics` of the input on `DESIGN_AXIS` (its keys and units).
    after : dict
        `observer_metrics` of the tuned design on `DESIGN_AXIS`.
    axes : dict[str, tuple[dict, dict]]
        ``{axis: (before, after)}``, `observer_metrics` for every axis.
    tradeoff : ObserverTradeoff
        The trade-off curve at the tuned velocity filter.
    method : str
        The optimiser and why (`METHOD`).
    evaluations : int
        How many (σ, filter) points the search visited, each a loop evaluation over the
        family's six observer members unless already computed.
    """

    config: Config
    feasible: bool
    binding: str
    before: dict
    after: dict
    axes: dict
    tradeoff: ObserverTradeoff
    method: str = METHOD
    evaluations: int = 0
    measured: dict = dataclasses.field(default_factory=dict)
    """with a measured FRF (`tune --frf`): Ms of its loop with the observer on its points,
    before and after [-]; empty without"""

    def to_dict(self) -> dict:
        return json_safe(
            {
                "feasible": self.feasible,
                "binding": self.binding,
                "method": self.method,
                "evaluations": self.evaluations,
                "before": self.before,
                "after": self.after,
                "axes": {a: {"before": b, "after": c} for a, (b, c) in self.axes.items()},
                "tradeoff": self.tradeoff.to_dict(),
                "measured": self.measured,
            }
        )

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><td>{k}</td><td>{self.before[k]:.4g}</td><td>{self.after[k]:.4g}</td></tr>"
            for k in (
                "sigma",
                "velocity_filter_hz",
                "ms",
                "ms_extra_delay",
                "ms_family",
                "rejection_2hz",
                "noise_gain",
                "effective_bandwidth_hz",
            )
        )
        verdict = "feasible" if self.feasible else "infeasible"
        return (
            f"<b>Observer synthesis</b> ({verdict}; binding: {self.binding})"
            f"<table><tr><th></th><th>before</th><th>after</th></tr>{rows}</table>"
        )


def synthesize_observer(config: Config, *, progress: Progress | None = None, frf=None) -> ObserverSynthesis:
    """Choose σ and the velocity filter for the most rejection at 2 Hz under the family's Ms and noise bounds.

    Parameters
    ----------
    config : Config
        The design; observer.max_sensitivity, observer.max_noise_gain_ratio and ilc.plant_range
        set the constraints, observer.lowpass_hz stays as configured.
    progress : callable, optional
        `progress(done, total, label)`, told after each velocity filter tried.
    frf : design.frf.MeasuredFrf, optional
        A measured plant: one more member under the Ms bound, its loop with the observer on its
        usable points (`_MeasuredLoop`; `tune --frf`).

    Returns
    -------
    ObserverSynthesis
        The tuned configuration, the binding constraint, before/after figures and the trade-off curve.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 15–17.
    """
    ev = _evaluator(config, DESIGN_AXIS) if frf is None else _Evaluator(config, DESIGN_AXIS, frf)
    calls_before = ev.calls
    fv_max = VELOCITY_FILTER_MAX_FRACTION * config.actuation.sample_rate
    grid = np.geomspace(VELOCITY_FILTER_MIN_HZ, fv_max, 7)
    total = len(grid) + 12
    done = 0

    def tell(label: str) -> None:
        nonlocal done
        done = min(done + 1, total - 1)
        if progress is not None:
            progress(done, total, label)

    def cost(log_fv: float) -> float:
        fv = float(np.exp(log_fv))
        s = _largest_sigma(ev, fv)
        tell(f"observer: f_v {fv:.0f} Hz, σ {s:.0f} rad/s")
        return ev(s, fv).rejection if s > 0 else np.inf

    costs = [cost(np.log(f)) for f in grid]
    best = int(np.argmin(costs))
    before = observer_metrics(config)
    obs = config.observer

    def measured(sigma: float, fv: float) -> dict:
        if ev.measured is None:
            return {}
        return {
            "ms_before": ev.measured.ms(obs.sigma, obs.velocity_filter_hz),
            "ms_after": ev.measured.ms(sigma, fv),
        }

    if not np.isfinite(costs[best]):
        # no filter admits even the smallest σ: say what fails there at the configured filter
        why = _violations(ev(SIGMA_RANGE[0], config.observer.velocity_filter_hz), config) or ["σ range"]
        curve = observer_tradeoff(config)
        return ObserverSynthesis(
            config,
            False,
            "; ".join(why),
            before,
            before,
            {a: (before, before) for a in AXES},
            curve,
            evaluations=ev.calls - calls_before,
            measured=measured(obs.sigma, obs.velocity_filter_hz),
        )
    lo = np.log(grid[max(best - 1, 0)])
    hi = np.log(grid[min(best + 1, len(grid) - 1)])
    res = so.minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 0.01, "maxiter": 12})
    log_fv = float(res.x) if res.fun <= costs[best] else float(np.log(grid[best]))
    fv = float(np.exp(log_fv))
    sigma = _largest_sigma(ev, fv)
    tuned = config.replace(observer={"sigma": sigma, "velocity_filter_hz": fv})
    binding = _binding(ev, config, sigma, fv, fv_max)
    after = observer_metrics(tuned)
    axes = {a: (observer_metrics(config, a), observer_metrics(tuned, a)) for a in AXES}
    if progress is not None:
        progress(total, total, "observer synthesis done")
    return ObserverSynthesis(
        tuned,
        True,
        binding,
        before,
        after,
        axes,
        observer_tradeoff(tuned),
        evaluations=ev.calls - calls_before,
        measured=measured(sigma, fv),
    )


def _binding(ev: _Evaluator, config: Config, sigma: float, fv: float, fv_max: float) -> str:
    """The constraints active at (σ, f_v): what fails 1 % beyond σ, and at 2 % either way in f_v."""
    active = _violations(ev(sigma * 1.01, fv), config)
    for f in (fv * 0.98, min(fv * 1.02, fv_max)):
        for c in _violations(ev(sigma * 1.01, f), config):
            if c.split(" (")[0] not in [a.split(" (")[0] for a in active]:
                active.append(c)
    if sigma >= SIGMA_RANGE[1] * 0.99:
        active.append(f"σ at the end of its search range ({SIGMA_RANGE[1]:g} rad/s)")
    if fv >= fv_max * 0.98:
        active.append(f"velocity filter at its upper search limit ({fv_max:g} Hz)")
    return "; ".join(active) if active else "none found (flat optimum)"
