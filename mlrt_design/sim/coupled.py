"""The coupled 6-DOF closed loop: six axis controllers, the allocation and the true wrench map in the loop.

Used for the circle (BRIEF §4: cross-axis coupling is what it tests) and to check the SISO
reduction (any Track1/Track2 scenario can run here too). Per controller sample:

1. measure all six pose coordinates: oversampled raw samples with noise, median filter;
2. six axis controllers (the same PID, observer and ILC as the SISO runs; M1–M4 switch terms),
   commanding the wrench u (stator frame, torques about the pose origin);
3. allocation at the measured pose (Eq. 6): I = Γ_model(p̂)⁺·(u + m·g·e_z), the gravity hold
   first and the command scaled by s ∈ [0, 1] so every phase stays within ±current_limit;
4. the true mover (`dynamics.rigid_body_function` with the exact rigid-body rotation and the
   true mass properties) driven by Γ_true(p)·I, currents held over the sample, plus the
   scenario's external wrench, integrated by `rk4_substeps` RK4 steps with Γ_true evaluated
   at every stage.

Γ_model and Γ_true enter as `tables.PoseTable` interpolants of the quadrature Γ (Chebyshev in the
coordinates the scenario moves, affine in the regulated ones; checked against Γ when built,
~2e-5 of Γ at the corners of the box, < 1e-6 at the µm/µrad excursions the loops reach) and are *called* from an MX graph,
never inlined: the step is ~25 µs in C instead of the several ms (and GB of SX) of the quadrature
Γ pasted into it. `force_map="exact"` calls the quadrature Γ itself (a check, ~10× slower).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from mlrt_design._codegen import compiled
from mlrt_design.config import Config
from mlrt_design.dynamics import AXES, rigid_body_function
from mlrt_design.errors import SimulationDiverged
from mlrt_design.sim import metrics
from mlrt_design.sim import plant as _plant
from mlrt_design.sim._kernels import (
    limit_currents,
    median,
    new_raw_samples,
    rk4,
    sensor_buffer_next,
    trial_function,
)
from mlrt_design.sim.controllers import ControllerSpec, axis_controller, ilc_next
from mlrt_design.sim.plant import sensor_noise, true_config
from mlrt_design.sim.results import SimulationResult
from mlrt_design.sim.scenarios import (
    CIRCLE_RADIUS,
    Scenario,
    disturbance_weights,
    external_force,
    foam_random_force,
    held_disturbance,
    reference,
    reference_rate,
)
from mlrt_design.sim.tables import pose_table

__all__ = [
    "coupled_step_function",
    "coupled_gamma_functions",
    "coupled_table_info",
    "run_coupled",
    "COUPLED_INPUTS",
]

#: per-sample inputs: reference (6), ILC (6), then these, then the raw-sample noise (6 × n_new);
#: the switches (0/1) select the DC term, the disturbance kinds and the axis they act on
COUPLED_INPUTS: tuple[str, ...] = (
    "time",
    "held",
    "foam_start",
    "foam_end",
    "dc_on",
    "complex_on",
    "foam_on",
    "on_z",
    "on_gamma",
)
_SCENARIO_AXIS = {"z": 2, "gamma": 5}


def coupled_gamma_functions(config: Config, moving: tuple[str, ...], force_map: str = "table"):
    """(Γ_model, Γ_true) Functions for a coupled run whose scenario moves the coordinates `moving`.

    force_map "table": the `tables.PoseTable` interpolants (default; error_estimate in
    `coupled_table_info`); "exact": the quadrature Γ of `magnetics` itself (several ms per sample).
    """
    if force_map == "exact":
        return _plant.model_wrench_function(config), _plant.true_wrench_function(config)
    if force_map != "table":
        raise ValueError(f"force_map must be 'table' or 'exact'; got {force_map!r}")
    return (
        pose_table(config, "model", moving).function("gamma_model"),
        pose_table(config, "true", moving).function("gamma_true"),
    )


def coupled_table_info(config: Config, moving: tuple[str, ...]) -> dict:
    """Degree, range and checked error of the two `PoseTable`s a coupled run uses."""
    return {w: pose_table(config, w, moving).to_dict() for w in ("model", "true")}


def coupled_step_function(
    config: Config,
    *,
    model_gamma: ca.Function | None = None,
    true_gamma: ca.Function | None = None,
    moving: tuple[str, ...] = ("x", "y"),
) -> tuple[ca.Function, dict[str, slice]]:
    """x[k+1], out[k] = F(x[k], w[k]) of the 6-DOF loop; returns the Function and the state layout.

    out (6 + 6 + 6 + 1 + 8): true pose, measured pose, applied command s·u, s, currents [A].
    `model_gamma`/`true_gamma` override Γ_model/Γ_true ("pose" → 6×8 Functions; default: the
    pose tables over the coordinates `moving`). One function serves every controller and
    scenario (the switches of `COUPLED_INPUTS`); the observers always run, dc_on decides
    whether their u_d enter the command.

    The function is an MX graph of SX pieces (measurement and controllers, allocation and
    current limit, external wrench, sensor window) and *calls* of Γ_model (once) and of the
    rigid body with Γ_true (four times per RK4 step): Γ is never inlined into the SX pieces.
    """
    sim = config.simulation
    h = config.actuation.sample_time
    if model_gamma is None or true_gamma is None:
        default_model, default_true = coupled_gamma_functions(config, moving)
        model_gamma = model_gamma or default_model
        true_gamma = true_gamma or default_true
    ctrls = [axis_controller(config, a) for a in AXES]
    n_w = sim.noise.median_window
    n_noise = new_raw_samples(n_w, sim.noise.oversampling)
    n_pid = ctrls[0].pid.n_states
    n_obs = ctrls[0].observer.n_states
    n_delay = config.actuation.computation_delay_samples
    sizes = [
        ("plant", 12),
        ("median", 6 * n_w),
        ("pid", 6 * n_pid),
        ("observer", 6 * n_obs),
        ("delay", 6 * n_delay),
    ]
    layout, start = {}, 0
    for name, n in sizes:
        layout[name] = slice(start, start + n)
        start += n
    n_x = start
    n_in = 12 + len(COUPLED_INPUTS) + 6 * n_noise
    noise0 = 12 + len(COUPLED_INPUTS)

    # --- SX piece 1: measurement (median) and the six axis controllers
    x = ca.SX.sym("state", n_x)
    w = ca.SX.sym("w", n_in)
    r, v_ilc = w[0:6], w[6:12]
    dc_on = w[12 + COUPLED_INPUTS.index("dc_on")]
    buffers = [[x[layout["median"].start + i * n_w + j] for j in range(n_w)] for i in range(6)]
    y = ca.vertcat(*[median(b) if n_w > 1 else b[0] for b in buffers])
    u_net, pid_next = [], []
    for i, c in enumerate(ctrls):
        e = r[i] + v_ilc[i] - y[i]
        xp = x[layout["pid"].start + i * n_pid : layout["pid"].start + (i + 1) * n_pid]
        u_pid, xp_next = c.pid.step(xp, e)
        pid_next.append(xp_next)
        xo = x[layout["observer"].start + i * n_obs : layout["observer"].start + (i + 1) * n_obs]
        u_d = ca.mtimes(ca.DM(c.observer.c), xo) + c.observer.d[0, 0] * y[i]
        u_net.append(u_pid - dc_on * u_d)
    u_net = ca.vertcat(*u_net)
    if n_delay:
        delay = x[layout["delay"]].reshape((6, n_delay))
        u_cmd = delay[:, 0]
        delay_next = ca.horzcat(delay[:, 1:], u_net).reshape((6 * n_delay, 1))
    else:
        u_cmd, delay_next = u_net, ca.SX(0, 1)
    control = ca.Function(
        "coupled_control",
        [x, w],
        [y, u_cmd, ca.vertcat(*pid_next), delay_next],
        ["x", "w"],
        ["y", "u", "pid", "d"],
    )

    # --- SX piece 2: allocation at the measured pose (Eq. 6) with the current limit; observers
    g_a = ca.SX.sym("gamma", 6, 8)
    u_s = ca.SX.sym("u", 6)
    y_s = ca.SX.sym("y", 6)
    hold = ca.DM([0, 0, config.mass.mass * config.mass.gravity if sim.gravity_feedforward else 0.0, 0, 0, 0])
    # Γ⁺ = Γᵀ(ΓΓᵀ)⁻¹, the minimum-norm allocation of Eq. 6 (Γ has full row rank 6)
    gram = ca.mtimes(g_a, g_a.T)
    i_hold = ca.mtimes(g_a.T, ca.solve(gram, hold))
    i_cmd = ca.mtimes(g_a.T, ca.solve(gram, u_s))
    s, currents = limit_currents(i_hold, i_cmd, config.actuation.current_limit)
    u_app = s * u_s
    obs_next = []
    for i, c in enumerate(ctrls):
        xo = x[layout["observer"].start + i * n_obs : layout["observer"].start + (i + 1) * n_obs]
        obs_next.append(
            ca.mtimes(ca.DM(c.observer.a), xo) + ca.mtimes(ca.DM(c.observer.b), ca.vertcat(y_s[i], u_app[i]))
        )
    allocate = ca.Function(
        "coupled_allocation",
        [x, y_s, u_s, g_a],
        [s, currents, u_app, ca.vertcat(*obs_next)],
        ["x", "y", "u", "gamma"],
        ["s", "currents", "u_applied", "observer"],
    )

    # --- SX piece 3: the scenario's external wrench at a stage state and time
    st = ca.SX.sym("plant", 12)
    ti = ca.SX.sym("t")
    t0, held, foam0, foam1, _, complex_on, foam_on, on_z, on_gamma = (
        w[12 + i] for i in range(len(COUPLED_INPUTS))
    )
    foam = foam0 + (foam1 - foam0) * (ti - t0) / h
    ext = ca.vertcat(
        0,
        0,
        on_z * external_force("z", config, st[2], st[8], ti, held, foam, complex_on, foam_on),
        0,
        0,
        on_gamma * external_force("gamma", config, st[5], st[11], ti, held, foam, complex_on, 0.0),
    )
    external = ca.Function("coupled_external", [st, ti, w], [ext], ["plant", "t", "w"], ["wrench"])

    # --- SX piece 4: the sensors' raw-sample windows after the sample
    st_next = ca.SX.sym("plant_next", 12)
    median_next = []
    for i in range(6):
        noise = [w[noise0 + i * n_noise + j] for j in range(n_noise)]
        median_next += sensor_buffer_next(
            buffers[i], x[i], x[6 + i], st_next[i], st_next[6 + i], h, sim.noise.oversampling, noise
        )
    sensors = ca.Function("coupled_sensors", [x, st_next, w], [ca.vertcat(*median_next)])

    # --- MX graph of one sample: Γ and the rigid body are call nodes (never inlined)
    xm = ca.MX.sym("state", n_x)
    wm = ca.MX.sym("w", n_in)
    y_m, u_m, pid_m, delay_m = control(xm, wm)
    s_m, cur_m, u_app_m, obs_m = allocate(xm, y_m, u_m, model_gamma(y_m))
    body = rigid_body_function(true_config(config), true_gamma)
    tm = wm[12]

    def rhs(state, t_stage):
        return body(state, cur_m, external(state, t_stage, wm))

    plant_m = xm[layout["plant"]]
    plant_next = rk4(rhs, plant_m, tm, h, sim.rk4_substeps)
    x_next = ca.vertcat(plant_next, sensors(xm, plant_next, wm), pid_m, obs_m, delay_m)
    out = ca.vertcat(plant_m[0:6], y_m, u_app_m, s_m, cur_m)
    fn = ca.Function("coupled_step", [xm, wm], [x_next, out], ["state", "w"], ["state_next", "out"])
    return fn, layout


def _moving(scenario: Scenario) -> tuple[str, ...]:
    """The coordinates a scenario moves (the Chebyshev coordinates of its pose tables)."""
    return ("x", "y") if scenario.axis == "xy" else (scenario.axis,)


@functools.lru_cache(maxsize=8)
def _coupled_trial_function(config: Config, n: int, moving: tuple[str, ...] = ("x", "y"), force_map="table"):
    model_gamma, true_gamma = coupled_gamma_functions(config, moving, force_map)
    fn, layout = coupled_step_function(config, model_gamma=model_gamma, true_gamma=true_gamma)
    trial = trial_function(fn, n)
    if config.simulation.codegen:
        trial, backend = compiled(trial)
    else:
        backend = "vm"
    return trial, layout, backend


def _initial_state(config: Config, spec: ControllerSpec, layout: dict, pose0: np.ndarray, rate0: np.ndarray):
    x = np.zeros(layout["delay"].stop)
    x[0:6], x[6:12] = pose0, rate0
    n_w = config.simulation.noise.median_window
    dt_raw = config.actuation.sample_time / config.simulation.noise.oversampling
    offsets = dt_raw * np.arange(1 - n_w, 1)  # raw samples up to t = 0, oldest first
    x[layout["median"]] = (pose0[:, None] + rate0[:, None] * offsets[None, :]).reshape(-1)
    u0 = np.zeros(6)
    if not config.simulation.gravity_feedforward:
        u0[2] = config.mass.mass * config.mass.gravity
    for i, a in enumerate(AXES):
        c = axis_controller(config, a)
        if u0[i] and not spec.dc:
            n_pid = c.pid.n_states
            lhs = np.vstack([np.eye(n_pid) - c.pid.a, c.pid.c])
            rest = np.linalg.lstsq(lhs, np.concatenate([np.zeros(n_pid), [u0[i]]]), rcond=None)[0]
            x[layout["pid"].start + i * n_pid : layout["pid"].start + (i + 1) * n_pid] = rest
        n_obs = c.observer.n_states
        sl = slice(layout["observer"].start + i * n_obs, layout["observer"].start + (i + 1) * n_obs)
        x[sl] = c.observer.ramp_state(pose0[i], rate0[i], config.actuation.sample_time, u0[i])
    nd = config.actuation.computation_delay_samples
    if nd:
        x[layout["delay"]] = np.repeat(u0, nd)
    return x


def run_coupled(
    config: Config,
    spec: ControllerSpec,
    scenario: Scenario,
    *,
    raise_on_divergence: bool = True,
    force_map: str = "table",
) -> SimulationResult:
    """Run `spec` on `scenario` on the coupled 6-DOF table (see the module docstring).

    force_map: "table" (Γ_model, Γ_true as `tables.PoseTable` interpolants, checked against Γ)
    or "exact" (the quadrature Γ called at every evaluation; ~10× slower). Indices: the circle's contour error (distance to the desired circle) over its last trial,
    or the tracked axis's error for Track1/Track2 scenarios.
    """
    from mlrt_design.sim.runner import (
        _bound,
        _check_divergence,
        _check_saturation,
        samples_per_trial,
        scenario_rngs,
        trial_config,
    )

    fs = config.actuation.sample_rate
    h = 1.0 / fs
    n = samples_per_trial(config, scenario)
    trials = scenario.n_trials(config)
    total = n * trials
    t = np.arange(total) * h
    ref = reference(scenario, t, config)
    rng_noise, rng_foam = scenario_rngs(config, scenario)
    noise = sensor_noise(config, total, rng_noise, AXES).reshape(-1, total)
    held = held_disturbance(scenario, t, config)
    foam = (
        foam_random_force(total, config, rng_foam)
        if scenario.disturbance == "polyfoam"
        else np.zeros(total + 1)
    )
    trial_fn, layout, backend = _coupled_trial_function(config, n, _moving(scenario), force_map)
    row = _SCENARIO_AXIS.get(scenario.axis)
    complex_on, foam_on = disturbance_weights(scenario)
    flags = [float(spec.dc), complex_on, foam_on, float(row == 2), float(row == 5)]
    switches = np.array(flags)[:, None] * np.ones(n)
    rate0 = reference_rate(scenario, 0.0, config) if config.simulation.start_on_reference else np.zeros(6)
    x = _initial_state(config, spec, layout, ref[:, 0], rate0)
    ilc_config = trial_config(config, scenario.period)
    trans, rot = _bound(config, "m"), _bound(config, "rad")
    bounds = np.array([trans] * 3 + [rot] * 3)[:, None]

    outs, trial_rms = [], []
    max_sat = int(round(config.simulation.divergence.saturation_time * fs))
    sat_run = np.zeros(0)
    u_ilc = np.zeros((6, n))
    for k in range(trials):
        sl = slice(k * n, (k + 1) * n)
        extra = np.vstack(
            [t[sl], held[sl], foam[k * n : (k + 1) * n], foam[k * n + 1 : (k + 1) * n + 1], switches]
        )
        w = np.vstack([ref[:, sl], u_ilc, extra, noise[:, sl]])
        x_end, out = trial_fn(x, w)
        out = out.full()
        err6 = ref[:, sl] - out[0:6]
        t_div = _check_divergence(np.max(np.abs(err6) / bounds, axis=0), t[sl], 1.0)
        t_sat, sat_run = _check_saturation(out[18], t[sl], sat_run, max_sat)
        if t_div is None or (t_sat is not None and t_sat < t_div):
            t_div = t_sat
        if t_div is not None:
            message = f"{spec.name} {scenario.name}: diverged at t = {t_div:.3f} s (coupled 6-DOF run)"
            if raise_on_divergence:
                raise SimulationDiverged(message, time=t_div)
            from mlrt_design.sim.runner import _diverged

            return _diverged(spec, scenario, t_div, False, trial_e_rms=trial_rms, model="coupled-6dof")
        outs.append(out)
        trial_rms.append(metrics.rms(_scenario_error(scenario, ref[:, sl], out[0:6])))
        x = x_end.full().ravel()
        if spec.ilc:
            u_ilc = ilc_next(u_ilc, ref[:, sl] - out[6:12], ilc_config)
    out = np.hstack(outs)
    error = _scenario_error(scenario, ref, out[0:6])
    last = slice((trials - 1) * n, total)
    after = metrics.window(t, 0.5, np.inf, h)
    rows = [0, 1] if scenario.track == "circle" else [_SCENARIO_AXIS[scenario.axis]]
    squeeze = (lambda a: a[rows]) if scenario.track == "circle" else (lambda a: a[rows[0]])
    return SimulationResult(
        controller=spec.name,
        scenario=scenario.name,
        unit=scenario.unit,
        e_rms=metrics.rms(error[last]),
        e_max=metrics.max_abs(error[last]),
        trial_e_rms=tuple(trial_rms),
        e_max_all=metrics.max_abs(error[after]),
        sample_time=h,
        samples_per_trial=n,
        model="coupled-6dof",
        limit_fraction=float(np.mean(out[18] < 1.0 - 1e-12)),
        time=t,
        reference=squeeze(ref),
        position=squeeze(out[0:6]),
        measured=squeeze(out[6:12]),
        u_applied=squeeze(out[12:18]),
        error=error,
        info={
            "max_current": float(np.max(np.abs(out[19:27]))),
            "backend": backend,
            "force_map": (
                coupled_table_info(config, _moving(scenario))
                if force_map == "table"
                else "exact quadrature Γ"
            ),
        },
    )


def _scenario_error(scenario: Scenario, ref: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Contour error [m] for the circle, x_d − x on the tracked axis otherwise."""
    if scenario.track == "circle":
        return metrics.contour_error(pose[0], pose[1], CIRCLE_RADIUS)
    row = _SCENARIO_AXIS[scenario.axis]
    return ref[row] - pose[row]
