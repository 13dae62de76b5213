"""The learning laws, one registry keyed by ``[ilc] law``: what the gate, the simulation and the report ask.

A learning law (`LearningLaw`) supplies, from the configuration:

- `trial_update`: the per-trial update the simulation runs between trials (``update(u, e)`` on
  (n_axes, N) arrays; with ``uses_command`` the trial's controller command as well);
- `axis_update`: the same update of one axis as a linear map (u_k, e_k) ↦ u_{k+1} on the
  nominal design loop, without bounds: what the predictions iterate;
- `trial_map`: the lifted trial-to-trial map of the input on a plant-family member, each trial
  from rest (a `scipy.sparse.linalg.LinearOperator`);
- `carried_trial_map`: the map of back-to-back trials with the loop's state carried across the
  trial boundary (`design.carried`), whose spectral radius and transient growth the gate reports;
- `analyse` and `checks`: the gate's figures of an axis and its conditions (`design.gate.Check`):
  for Eq. 18 the sampled family ∞-norm of Q(1 − N_r·L), for the lifted laws their lifted σ̄ over
  the plant family;
- `predicted_trial_e_rms`: the predicted per-trial contraction the report sets beside the
  simulation.

`get_law(config.ilc.law)` returns the configured one; `register_law(law)` adds one (and makes
``ilc.law`` accept its name). Besides, a law may declare (class attributes, False when absent;
asked with `law_trait`):

- ``scales_gains``: it learns with ilc.k_p and ilc.k_d (G_ILC of Eq. 18), so the data set's
  learning_gain_scale applies to it (recorded in `config.learning` for the configuration layer);
- ``frequency_gated``: its trial-to-trial factor on a loop's frequency response is Eq. 18's
  Q(1 − N_r·G_ILC), so a measured FRF gates its convergence (`design.frf_checks`);
- ``exported``: `mlrt_design.export` emits its update in the generated controller (Eq. 18's;
  the norm-optimal law's as dense operators read from a data file, `export.learning`).

Nothing else compares law names. The built-in laws:

- "pd" (`Eq18Law`): u_k = Q·(u_{k−1} + G_ILC·e_{k−1}), Eq. 18 with lead (`design.ilc`);
- "norm-optimal" (`NormOptimalLaw`): the lifted norm-optimal law (`design.lifted_laws`);
- "constrained" (`ConstrainedLawEntry`): its QP form within the amplifiers' range
  (`design.constrained_ilc`), predicted and gated by its unconstrained step.

A new law subclasses `LiftedLaw` (gated by its lifted σ̄ over the family and predicted back to
back, both from its `axis_update` and `trial_map`) or implements the protocol, and is registered
with one call.

References
----------
.. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17-18 and Theorem 1.
.. [2] D. A. Bristow, M. Tharayil, A. G. Alleyne, "A survey of iterative learning control",
   IEEE Control Systems 26 (2006) 96-114.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.config.learning import register_law_name, unregister_law_name
from mlrt_design.design import lifted_laws
from mlrt_design.design.carried import (
    CarriedTrialMap,
    carried_loop,
    carried_map,
    eq18_carried_map,
    loop_is_stable,
)
from mlrt_design.design.constrained_ilc import ConstrainedLaw
from mlrt_design.design.convergence import convergence_norm, ilc_error_ratio, lifted_operator
from mlrt_design.design.family import FamilyMember, plant_family
from mlrt_design.design.gate import Check, below
from mlrt_design.design.ilc import eq18_bins, eq18_step, ilc_update, trial_lengths
from mlrt_design.design.lifted_laws import LiftedLawNorms, lifted_loop, norm_optimal_law
from mlrt_design.errors import MlrtInputError

__all__ = [
    "LearningLaw",
    "TrialUpdate",
    "LiftedLaw",
    "Eq18Law",
    "NormOptimalLawEntry",
    "ConstrainedLawEntry",
    "Eq18Learning",
    "NormOptimalLearning",
    "ConstrainedLearning",
    "PerAxisLearning",
    "register_law",
    "unregister_law",
    "get_law",
    "law_trait",
    "LAW_TRAITS",
    "registered_laws",
    "lifted_checks",
    "carried_figures",
    "CarriedFigures",
    "predicted_trial_errors",
    "predicted_error_ratio",
]


# -- the per-trial updates the simulation runs ------------------------------------------------------


class TrialUpdate(Protocol):
    """What `sim.run_plan` calls after every trial of a learning controller (M3, M4)."""

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        """The next trial's ILC input (n_axes, N) [m, rad] from the last trial's input and error."""
        ...


@dataclass(frozen=True, eq=False)
class Eq18Learning:
    """u_ILC,k = Q·(u_ILC,k−1 + G_ILC·e_k−1) (Eq. 18) on N-sample trials, periodic edges.

    q, g: the effective Q and G_ILC (lead included) at the N-point rfft bins, resolved once from
    config.ilc (`from_config`); applied by `design.ilc.eq18_step`, the operator of `ilc_update`.
    """

    q: np.ndarray
    g: np.ndarray
    n: int

    @classmethod
    def from_config(cls, config: Config, n: int) -> Eq18Learning:
        """The law of config.ilc for trials of `n` samples at config.actuation.sample_rate."""
        v.positive_int("n", n, minimum=2)
        q, g = eq18_bins(config, n)
        return cls(q, g, int(n))

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u = np.asarray(u_prev, dtype=float)
        e = np.asarray(e_prev, dtype=float)
        return eq18_step(self.q, self.g, u, e, -1)


@dataclass(frozen=True, eq=False)
class PerAxisLearning:
    """One linear update per axis, ``updates[i](u_i, e_i) -> u_i⁺`` (a `LiftedLaw`'s trial update)."""

    updates: tuple[Callable[[np.ndarray, np.ndarray], np.ndarray], ...]

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u, e = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        return np.array([f(u[i], e[i]) for i, f in enumerate(self.updates)])


@dataclass(frozen=True, eq=False)
class NormOptimalLearning:
    """Norm-optimal ILC, one lifted law per axis (`design.lifted_laws`, closed form there)."""

    laws: tuple[lifted_laws.NormOptimalLaw, ...]

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u, e = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        return np.array([law.update(u[i], e[i]) for i, law in enumerate(self.laws)])


@dataclass(frozen=True, eq=False)
class ConstrainedLearning:
    """Constrained ILC: per axis the norm-optimal step, or the QP keeping the command in bounds."""

    laws: tuple[ConstrainedLaw, ...]
    uses_command: bool = True

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray, command: np.ndarray) -> np.ndarray:
        u, e = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        c = np.asarray(command, dtype=float)
        return np.array([law.update(u[i], e[i], c[i]) for i, law in enumerate(self.laws)])


# -- the protocol and the registry --------------------------------------------------------------------


@runtime_checkable
class LearningLaw(Protocol):
    """A learning law as the gate, the simulation and the report use it (module docstring).

    name: the ``[ilc] law`` value; summary: one line for tables; uses_command: the per-trial
    update needs the controller command and the command range (`trial_update`'s
    ``command_bounds``, which the simulation computes from the allocation).
    """

    name: str
    summary: str
    uses_command: bool

    def trial_update(
        self,
        config: Config,
        axes: tuple[str, ...],
        n: int,
        *,
        observer: bool = False,
        command_bounds: np.ndarray | None = None,
    ) -> TrialUpdate:
        """The simulation's update for `axes` and n-sample trials (observer: the M4 loop)."""
        ...

    def axis_update(
        self, config: Config, axis: str, n: int, *, observer: bool = False
    ) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """u_{k+1} = f(u_k, e_k) of one axis, (n,) arrays [m or rad], linear, designed on the nominal loop."""
        ...

    def trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> spla.LinearOperator:
        """The lifted map Δu_k ↦ Δu_{k+1} of the law on `member`'s loop, each trial from rest [-]."""
        ...

    def carried_trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> CarriedTrialMap:
        """The map of back-to-back trials on `member`'s loop, its state carried across the trial
        boundary (`design.carried`): spectral radius and worst-case transient growth."""
        ...

    def analyse(self, config: Config, axis: str) -> dict[str, Any]:
        """The gate's figures of `axis`: `design.IlcAnalysis` fields (family_members or lifted_law)."""
        ...

    def checks(self, config: Config, design) -> list[Check]:
        """The gate's conditions on an `AxisDesign` (its ``ilc`` holds what `analyse` gave)."""
        ...

    def predicted_trial_e_rms(
        self, config: Config, axis: str, *, trial_frequency_hz: float, observer: bool, baseline, trials: int
    ) -> tuple[float, ...]:
        """Predicted e_RMS of trials 0…trials−1 from the run without learning `baseline` (a
        `sim.SimulationResult`: its first trial and its periodic last one); trial_frequency_hz: 1/period
        of the repeated reference [Hz] [m or rad]."""
        ...


_REGISTRY: dict[str, LearningLaw] = {}
_BUILT_IN = ("pd", "norm-optimal", "constrained")


def register_law(law: LearningLaw) -> LearningLaw:
    """Register `law` under ``law.name`` (replacing one of that name) and let ``ilc.law`` accept it.

    Returns `law`, so that a module can write ``LAW = register_law(MyLaw())``.
    """
    if not isinstance(law, LearningLaw):
        raise MlrtInputError(
            "`law` must implement design.laws.LearningLaw (name, summary, uses_command, trial_update, "
            "axis_update, trial_map, carried_trial_map, analyse, checks, predicted_trial_e_rms); "
            f"got {type(law).__name__}"
        )
    register_law_name(law.name, scales_gains=law_trait(law, "scales_gains"))
    _REGISTRY[law.name] = law
    return law


def unregister_law(name: str) -> None:
    """Remove a law a program registered (the built-in "pd", "norm-optimal", "constrained" stay)."""
    if name in _BUILT_IN:
        raise MlrtInputError(f"`name` must not be a built-in law ({', '.join(_BUILT_IN)}); got {name!r}")
    _REGISTRY.pop(name, None)
    unregister_law_name(name)


def registered_laws() -> tuple[str, ...]:
    """The names of the registered laws, in registration order."""
    return tuple(_REGISTRY)


#: the behaviours a law may declare beyond the protocol (module docstring)
LAW_TRAITS: tuple[str, ...] = ("scales_gains", "frequency_gated", "exported")


def law_trait(law: LearningLaw | str, trait: str) -> bool:
    """Whether `law` (a law or a registered name) declares `trait` (one of `LAW_TRAITS`)."""
    v.one_of("trait", trait, LAW_TRAITS)
    law = get_law(law) if isinstance(law, str) else law
    return bool(getattr(law, trait, False))


def get_law(name: str) -> LearningLaw:
    """The registered law called `name` (``config.ilc.law``); an error naming the registered ones."""
    v.one_of("ilc.law", name, registered_laws())
    return _REGISTRY[name]


# -- the back-to-back prediction (every law) ----------------------------------------------------------


def predicted_trial_errors(
    config: Config,
    axis: str,
    e0: np.ndarray,
    trials: int,
    *,
    observer: bool = False,
    first_trial: np.ndarray | None = None,
) -> np.ndarray:
    """The lifted model's error of trials 0…`trials` under the configured law [m or rad].

    Trials run back to back, as on the table: e_k = e_0 − (h ∗ U)[trial k], U the ILC inputs
    u_0 = 0, u_1, … of all trials so far laid end to end and h the Markov parameters of N_r over
    all of them, u_{k+1} = law(u_k, e_k) (the law's `axis_update`). The law's own model is the
    trial from rest (`lifted_loop_matrix`); the prediction adds what it leaves out, the previous
    trials' input still acting at the start of a trial. For the norm-optimal law without the
    robustness filter, from rest, e_k along U_i is ρ_i + λ_i^k·(1 − ρ_i) times e_0's
    (`lifted_laws.NormOptimalDesign`); the constrained law is predicted by its unconstrained
    step, which it is wherever no bound binds.

    Parameters
    ----------
    config : Config
        Design model and law (config.ilc).
    axis : str
        One of `dynamics.AXES`.
    e0 : array_like, shape (n,)
        The error of one trial without learning (periodic steady state of the loop) [m or rad].
    trials : int
        Updates to predict.
    observer : bool, default False
        The loop with the observer (M4) or without (M3).
    first_trial : array_like, shape (n,), optional
        The error of trial 0 when it is not e0: a run that starts with the controllers at rest
        has a start transient in trial 0 only, which a fast law learns and then meets as an
        error of opposite sign in trial 1. Default e0.

    Returns
    -------
    ndarray, shape (trials + 1, n)
    """
    e0 = np.asarray(e0, dtype=float)
    first = e0 if first_trial is None else np.asarray(first_trial, dtype=float)
    if first.shape != e0.shape:
        raise MlrtInputError(f"`first_trial` must have the shape of `e0`, {e0.shape}; got {first.shape}")
    if e0.ndim != 1 or e0.shape[0] < 2 or not np.all(np.isfinite(e0)):
        raise MlrtInputError(f"`e0` must be a finite 1-D trial error of >= 2 samples; got shape {e0.shape}")
    v.positive_int("trials", trials, minimum=0)
    n = e0.shape[0]
    total = n * (trials + 1)
    whole = lifted_loop(config, axis, total, observer=observer)
    law = get_law(config.ilc.law).axis_update(config, axis, n, observer=observer)
    inputs = np.zeros(total)
    u = np.zeros(n)
    out = [first]
    for k in range(1, trials + 1):
        u = law(u, out[-1])
        inputs[k * n : (k + 1) * n] = u
        out.append(e0 - whole.apply(inputs)[k * n : (k + 1) * n])
    return np.array(out)


def predicted_error_ratio(
    config: Config,
    axis: str,
    e0: np.ndarray,
    trials: int,
    *,
    observer: bool = False,
    first_trial: np.ndarray | None = None,
) -> np.ndarray:
    """RMS(e_k)/RMS(e0) for k = 0…`trials` of `predicted_trial_errors` [-] (e0: the periodic one)."""
    errors = predicted_trial_errors(config, axis, e0, trials, observer=observer, first_trial=first_trial)
    return np.sqrt(np.mean(errors**2, axis=1)) / np.sqrt(np.mean(np.asarray(e0, dtype=float) ** 2))


def _back_to_back_e_rms(
    config: Config, axis: str, observer: bool, baseline, trials: int
) -> tuple[float, ...]:
    e0 = float(baseline.trial_e_rms[-1])
    n = baseline.samples_per_trial
    ratio = predicted_error_ratio(
        config, axis, baseline.error[-n:], trials - 1, observer=observer, first_trial=baseline.error[:n]
    )
    return tuple(float(r * e0) for r in ratio)


# -- the gate's conditions ------------------------------------------------------------------------------


def _dense_operator(matvec: Callable[[np.ndarray], np.ndarray], n: int) -> spla.LinearOperator:
    m = np.column_stack([matvec(col) for col in np.eye(n)])
    return spla.aslinearoperator(m)


def lifted_checks(config: Config, d) -> list[Check]:
    """The lifted laws' conditions: σ̄ of the lifted trial map over the family (`LiftedLawNorms`
    in ``d.ilc.lifted_law``), the worst and per trial length, below config.checks.ilc_norm_max."""
    a = d.axis
    ilc_max = config.checks.ilc_norm_max
    lifted = d.ilc.lifted_law
    member, n = lifted.worst_case
    return [
        below(
            f"{a}.ilc.lifted_law.family",
            lifted.worst,
            ilc_max,
            f"largest singular value of the {d.ilc.law} law's lifted trial-to-trial map over the "
            f"plant family (θ·(1 ± {config.ilc.plant_range}), one more sample of delay, with and "
            f"without the observer) and the experiments' trial lengths; worst: {member}, N = {n}",
        ),
        *(
            below(
                f"{a}.ilc.lifted_law.family.N{n}",
                max(x for (m, k), x in lifted.norms.items() if k == n),
                ilc_max,
                f"largest singular value of the {d.ilc.law} law's lifted map over the plant "
                f"family, trials of N = {n} samples",
            )
            for n in sorted({k for _, k in lifted.norms})
        ),
    ]


def _eq18_checks(config: Config, d) -> list[Check]:
    a = d.axis
    ilc_max = config.checks.ilc_norm_max
    family = max(d.ilc.family_continuous + d.ilc.family_sampled)
    worst = max(d.ilc.family_members, key=d.ilc.family_members.get)
    return [
        below(
            f"{a}.ilc.convergence_norm",
            d.ilc.continuous.norm,
            ilc_max,
            "ILC ‖Q(1 − N_r·G_ILC)‖∞, continuous PID loop",
        ),
        below(
            f"{a}.ilc.sampled.convergence_norm",
            d.ilc.sampled.norm,
            ilc_max,
            "ILC ‖Q(1 − N_r·G_ILC)‖∞, sampled PID loop",
        ),
        below(
            f"{a}.ilc.sampled_with_dob.convergence_norm",
            d.ilc.sampled_with_dob.norm,
            ilc_max,
            "ILC ‖Q(1 − N_r·G_ILC)‖∞, sampled loop with the observer (M4)",
        ),
        below(
            f"{a}.ilc.lifted_norm",
            d.ilc.lifted_norm,
            ilc_max,
            "largest singular value of the lifted trial-to-trial map (configured filtering), the worst "
            "over the trial lengths of the experiments ("
            + ", ".join(f"{x.trial} N = {x.samples}" for x in d.ilc.lifted)
            + ")",
        ),
        *(
            below(
                f"{a}.ilc.lifted_norm.{x.trial}",
                x.norm,
                ilc_max,
                f"largest singular value of the lifted trial-to-trial map over one {x.trial} trial "
                f"({x.period_s:g} s, N = {x.samples} samples)",
            )
            for x in d.ilc.lifted
        ),
        below(
            f"{a}.ilc.plant_family",
            family,
            ilc_max,
            f"ILC ‖·‖∞ over θ·(1 ± {config.ilc.plant_range}), continuous and sampled: the largest",
        ),
        below(
            f"{a}.ilc.family.sampled_norm",
            d.ilc.family_norm,
            ilc_max,
            f"ILC ‖Q(1 − N_r·G_ILC)‖∞ (lead {d.ilc.lead}), sampled, the largest over the plant family "
            f"(θ·(1 ± {config.ilc.plant_range}), one more sample of delay, with and without the "
            f"observer, the median lag); worst: {worst}",
        ),
    ]


# -- the built-in laws and the base of lifted ones -------------------------------------------------


class LiftedLaw:
    """Base of a law gated by its lifted σ̄ over the plant family and predicted back to back.

    A subclass sets `name` and `summary` and defines `axis_update`; `trial_map` defaults to the
    dense map built column by column from `axis_update` on the member's lifted loop (n
    applications: define it matrix-free, with its adjoint, for long trials), the per-trial update
    to `axis_update` per axis.
    """

    name: str = ""
    summary: str = ""
    uses_command: bool = False

    def axis_update(self, config: Config, axis: str, n: int, *, observer: bool = False):
        raise NotImplementedError

    def trial_update(self, config, axes, n, *, observer=False, command_bounds=None) -> TrialUpdate:
        return PerAxisLearning(tuple(self.axis_update(config, a, n, observer=observer) for a in axes))

    def trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> spla.LinearOperator:
        law = self.axis_update(config, axis, n, observer=member.observer)
        plant = lifted_loop(member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale)
        return _dense_operator(lambda x: law(x, -plant.apply(x)), n)

    def carried_trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> CarriedTrialMap:
        loop = carried_loop(member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale)
        update = self.axis_update(config, axis, n, observer=member.observer)
        return carried_map(loop, self.trial_map(config, axis, n, member), update)

    def analyse(self, config: Config, axis: str) -> dict[str, Any]:
        return {"lifted_law": _family_norms(self, config, axis)}

    def checks(self, config: Config, design) -> list[Check]:
        return lifted_checks(config, design)

    def predicted_trial_e_rms(self, config, axis, *, trial_frequency_hz, observer, baseline, trials):
        return _back_to_back_e_rms(config, axis, observer, baseline, trials)


@functools.lru_cache(maxsize=16)
def _family_norms(law: LearningLaw, config: Config, axis: str) -> LiftedLawNorms:
    return lifted_laws.lifted_law_norms(config, axis, law.trial_map)


class Eq18Law:
    """ "pd": Eq. 18 with lead, gated by the sampled ∞-norm of Q(1 − N_r·L) over the plant family."""

    name = "pd"
    summary = "Eq. 18, u_k = Q·(u_(k−1) + G_ILC·z^lead·e_(k−1))"
    uses_command = False
    scales_gains = True
    frequency_gated = True
    exported = True

    def trial_update(self, config, axes, n, *, observer=False, command_bounds=None) -> TrialUpdate:
        return Eq18Learning.from_config(config, n)

    def axis_update(self, config: Config, axis: str, n: int, *, observer: bool = False):
        return lambda u, e: ilc_update(u, e, config)

    def trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> spla.LinearOperator:
        return lifted_operator(
            member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale
        )

    def carried_trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> CarriedTrialMap:
        loop = carried_loop(member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale)
        return eq18_carried_map(member.config, loop)

    def analyse(self, config: Config, axis: str) -> dict[str, Any]:
        f_s = np.geomspace(1e-3, 0.5 / config.actuation.sample_time * (1 - 1e-9), 3000)
        members = {
            m.name: convergence_norm(
                m.config, axis, f_s, sampled=True, observer=m.observer, theta_scale=m.theta_scale
            )[0].norm
            for m in plant_family(config, axis)
        }
        return {"family_members": members}

    def checks(self, config: Config, design) -> list[Check]:
        return _eq18_checks(config, design)

    def predicted_trial_e_rms(self, config, axis, *, trial_frequency_hz, observer, baseline, trials):
        """At the trial's fundamental frequency in the periodic steady state (`ilc_error_ratio`)."""
        e0 = float(baseline.trial_e_rms[-1])
        f0 = trial_frequency_hz
        return tuple(
            float(abs(ilc_error_ratio(config, axis, [f0], k, observer=observer)[0]) * e0)
            for k in range(trials)
        )


class NormOptimalLawEntry(LiftedLaw):
    """ "norm-optimal": the lifted norm-optimal law with its robustness filter (`design.lifted_laws`)."""

    name = "norm-optimal"
    summary = "norm-optimal, min w_e·‖e_(k+1)‖² + w_Δ·‖Δu‖² + w_u·‖u_(k+1)‖² per trial"
    exported = True

    def axis_update(self, config: Config, axis: str, n: int, *, observer: bool = False):
        return norm_optimal_law(config, axis, n, observer=observer).update

    def trial_update(self, config, axes, n, *, observer=False, command_bounds=None) -> TrialUpdate:
        return NormOptimalLearning(tuple(norm_optimal_law(config, a, n, observer=observer) for a in axes))

    def trial_map(self, config: Config, axis: str, n: int, member: FamilyMember) -> spla.LinearOperator:
        return lifted_laws.norm_optimal_trial_map(config, axis, n, member)

    def analyse(self, config: Config, axis: str) -> dict[str, Any]:
        return {"lifted_law": lifted_laws.lifted_law_norms(config, axis)}


class ConstrainedLawEntry(NormOptimalLawEntry):
    """ "constrained": the norm-optimal cost as a QP within the command range
    (`design.constrained_ilc`); gated and predicted by its unconstrained step."""

    name = "constrained"
    summary = "constrained norm-optimal (QP within the amplifiers' command range)"
    uses_command = True
    exported = False  # a QP per trial (cvxpy): no generated form

    def trial_update(self, config, axes, n, *, observer=False, command_bounds=None) -> TrialUpdate:
        if command_bounds is None:
            raise MlrtInputError("the constrained law needs `command_bounds` (n_axes, 2) [N or N·m]")
        bounds = np.asarray(command_bounds, dtype=float)
        c = config.ilc.constrained
        return ConstrainedLearning(
            tuple(
                ConstrainedLaw(
                    norm_optimal_law(config, a, n, observer=observer),
                    lifted_loop(config, a, n, observer=observer, output="u"),
                    float(bounds[i, 0]),
                    float(bounds[i, 1]),
                    c.knot_spacing,
                    c.violation_weight,
                    c.solver,
                )
                for i, a in enumerate(axes)
            )
        )


@dataclass(frozen=True)
class CarriedFigures:
    """The back-to-back map of one loop and trial length (`design.carried`), for the gate's report.

    Attributes
    ----------
    loop : str
        "PID" (M3) or "PID+DOB" (M4), the nominal member.
    trial : str
        The experiment's trial name.
    samples : int
        Trial length n [samples].
    spectral_radius : float
        ρ(A_c) [-]: back-to-back trials converge iff < 1.
    transient_growth : float
        max_{k≥1} ‖A_c^k‖ [-]; inf when ρ(A_c) ≥ 1.
    transient_trial : int
        The k at which `transient_growth` is reached [trials].
    exact : bool
        The stopping rule was met; False: ‖A_c^k‖ stayed ≥ 1 over the trials tried, and
        `transient_growth` is a lower bound.
    """

    loop: str
    trial: str
    samples: int
    spectral_radius: float
    transient_growth: float
    transient_trial: int
    exact: bool

    def to_dict(self) -> dict:
        return {
            "loop": self.loop,
            "trial": self.trial,
            "samples": self.samples,
            "spectral_radius": self.spectral_radius,
            "transient_growth": self.transient_growth,
            "transient_growth_trial": self.transient_trial,
            "transient_growth_exact": self.exact,
        }


@functools.lru_cache(maxsize=16)
def carried_figures(config: Config, axis: str) -> tuple[CarriedFigures, ...]:
    """ρ and the transient growth of the configured law's back-to-back map on the nominal loops
    without (M3) and with (M4) the observer, for every trial length of the experiments."""
    law = get_law(config.ilc.law)
    nominal = [m for m in plant_family(config, axis) if m.theta_scale == 1.0 and m.extra_delay == 0]
    out = []
    # thousands of small products: one BLAS thread (a pool's threads cost more than they give)
    with threadpool_limits(limits=1, user_api="blas"):
        out = _carried_figures(law, config, axis, nominal)
    return tuple(out)


def _carried_figures(law, config, axis, nominal) -> list[CarriedFigures]:
    out = []
    for trial, n in trial_lengths(config).items():
        for member in sorted(nominal, key=lambda m: m.observer):
            if not loop_is_stable(
                member.config, axis, observer=member.observer, theta_scale=member.theta_scale
            ):
                # the loop itself diverges within a trial: no learning law makes the trials converge
                loop = "PID+DOB" if member.observer else "PID"
                out.append(CarriedFigures(loop, trial, n, math.inf, math.inf, 0, True))
                continue
            cmap = law.carried_trial_map(config, axis, n, member)
            growth, at, exact = cmap.transient
            out.append(
                CarriedFigures(
                    "PID+DOB" if member.observer else "PID", trial, n, cmap.spectral_radius, growth, at, exact
                )
            )
    return out


for _law in (Eq18Law(), NormOptimalLawEntry(), ConstrainedLawEntry()):
    register_law(_law)
