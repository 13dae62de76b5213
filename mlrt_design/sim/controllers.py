"""The sampled-data controllers M1–M4 (publication Sect. 3, Eq. 17–18), as per-sample kernels.

Every term comes from the design package, so the simulated controller is the analysed one
by construction: the PID is `design.discrete_pid(design.axis_pid(...))` (discretised with
config.pid.discretization), the disturbance observer `design.discrete_observer` (inputs the
filtered position and the net control applied, output u_d = θ·D̂), the ILC update
`design.ilc_update` on stored trial data. Here they are only *stepped*: the state-space
matrices (A, B, C, D) are applied to SX symbols inside the closed-loop step function.

Structure per sample k (Eq. 17, 18): e_PID = (r + u_ILC) − y, u_net = u_PID − u_d.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import control as ct
import numpy as np

from mlrt_design._validate import one_of
from mlrt_design.config import Config
from mlrt_design.config.controllers import CONTROLLER_NAMES, CONTROLLERS, ControllerSpec
from mlrt_design.errors import MlrtInputError

__all__ = [
    "CONTROLLERS",
    "CONTROLLER_NAMES",
    "ControllerSpec",
    "DiscreteLti",
    "AxisController",
    "get_controller",
    "axis_controller",
]


def get_controller(name: str) -> ControllerSpec:
    """The controller called `name` (M1–M4); `MlrtInputError` otherwise."""
    one_of("controller", name, CONTROLLER_NAMES)
    return CONTROLLERS[name]


@dataclass(frozen=True)
class DiscreteLti:
    """x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k] (numpy matrices of a discrete system)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    @classmethod
    def from_statespace(cls, sys: ct.StateSpace, sample_time: float, what: str) -> DiscreteLti:
        """Matrices of a discrete `ct.StateSpace` whose dt must equal `sample_time` [s]."""
        if not sys.isdtime(strict=True) or not np.isclose(float(sys.dt), sample_time, rtol=1e-12):
            raise MlrtInputError(
                f"`{what}` must be discrete with dt = {sample_time} s (the sample time); got dt = {sys.dt}"
            )
        return cls(*(np.array(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D)))

    @property
    def n_states(self) -> int:
        return self.a.shape[0]

    def step(self, x, u):
        """(y[k], x[k+1]) for SX (or numpy) columns x (n,) and u (m,)."""
        if self.n_states == 0:
            return ca.mtimes(ca.DM(self.d), u), x
        y = ca.mtimes(ca.DM(self.c), x) + ca.mtimes(ca.DM(self.d), u)
        return y, ca.mtimes(ca.DM(self.a), x) + ca.mtimes(ca.DM(self.b), u)

    def rest_state_with_output(self, target: float) -> np.ndarray:
        """A state at rest under zero input (x = A·x) with output C·x = `target` (an integrator's
        direction: the PID carrying a constant load at zero error); least squares."""
        lhs = np.vstack([np.eye(self.n_states) - self.a, self.c])
        rhs = np.concatenate([np.zeros(self.n_states), [target]])
        return np.linalg.lstsq(lhs, rhs, rcond=None)[0]

    def ramp_state(self, y0: float, rate: float, sample_time: float, u: float = 0.0) -> np.ndarray:
        """The state of an observer-like system (inputs [y, u]) that has long seen the ramp y = y0 + rate·t.

        For a stable system under y_k = y0 + rate·T·k the state tends to x_k = a + b·k with
        b = (I − A)⁻¹·B·[rate·T, 0] and a = (I − A)⁻¹·(B·[y0, u] − b): returns a (at k = 0).
        """
        if self.n_states == 0:
            return np.zeros(0)
        lhs = np.eye(self.n_states) - self.a
        b = _solve(lhs, self.b @ np.array([rate * sample_time, 0.0]))
        return _solve(lhs, self.b @ np.array([y0, u]) - b)


def _solve(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """lhs⁻¹·rhs by LU (least squares only if lhs is singular).

    The observer's I − A is badly conditioned (~1e11: rows of 1 and of σ_d·c_v ~ 3e5), and
    the SVD-based least-squares solution left a 2e-7 error along its weak direction: a
    spurious 4e-7 N u_d transient at the start of every run; LU with pivoting gives ~1e-14.
    """
    try:
        return np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(lhs, rhs, rcond=None)[0]


@dataclass(frozen=True)
class AxisController:
    """The discretised PID and disturbance observer of one axis, ready to step."""

    axis: str
    pid: DiscreteLti
    observer: DiscreteLti


@functools.lru_cache(maxsize=32)
def axis_controller(config: Config, axis: str) -> AxisController:
    """PID (input e = r − y, output u_PID) and observer (inputs y, u; output u_d) of `axis`.

    Both from the design package (the same objects the frequency-domain checks analyse).
    The observer must have no feedthrough from u (its estimate uses past inputs only).
    """
    from mlrt_design.design import axis_pid, discrete_observer, discrete_pid

    ts = config.actuation.sample_time
    pid = DiscreteLti.from_statespace(
        discrete_pid(axis_pid(config, axis), ts, config.pid.discretization), ts, "discrete_pid"
    )
    obs = DiscreteLti.from_statespace(discrete_observer(config, axis), ts, "discrete_observer")
    if pid.b.shape[1] != 1 or pid.c.shape[0] != 1:
        raise MlrtInputError(f"`discrete_pid` of axis {axis} must be SISO; got {pid.b.shape[1]} inputs")
    if obs.b.shape[1] != 2 or obs.c.shape[0] != 1:
        raise MlrtInputError(
            f"`discrete_observer` of axis {axis} must have inputs [y, u] and output u_d; "
            f"got {obs.b.shape[1]} inputs, {obs.c.shape[0]} outputs"
        )
    if abs(obs.d[0, 1]) > 0.0:
        raise MlrtInputError(
            f"`discrete_observer` of axis {axis} must have no feedthrough from u; got D_u = {obs.d[0, 1]}"
        )
    return AxisController(axis, pid, obs)
