"""The in-process closed loop: trajectory → controller → plant, one scenario, no middleware.

This is the composition root of the core: it builds the robot model, the path, the
disturbance, the controller and the plant from a scenario's sections (exactly as the nodes
build theirs) and steps them at the control rate. Per instant k at t_k = k·Δt:

    ref = path(t_k);  ω = disturbance(t_k)
    τ_k = controller.step(t_k, θ_k, θ̇_k, ref, ω if ω enters b0)
    (θ_{k+1}, θ̇_{k+1}) = plant.step(τ_k, Δt, ω if ω acts on the robot)

Row k records the state at t_k, the commanded θ̈_k and τ_k, and the acceleration the robot
actually had over the step, (θ̇_{k+1} − θ̇_k)/Δt (``qdd_actual``).

The path and ω are pure functions of t: the loop samples them :data:`CHUNK` instants at a time
(one vectorised call each, every row equal to the call at that instant alone) and writes each
row straight into the record's preallocated arrays; the controller and the plant remain one
call per instant. ``rnn-sim --timing`` prints where the time goes.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from disturbance_injector.disturbances import Disturbance, disturbance_from_params
from plant_sim.plant import Plant
from plant_sim.schedule import ParameterChange, parse_parameter_changes
from rnn_controller.config import PARAMETERS as CONTROLLER_PARAMETERS
from rnn_controller.config import ControllerConfig, controller_params, run_meta
from rnn_controller.controller import Controller, Reference
from rnn_controller.tuning import retune, widest_limits
from robot_model import RobotModel, model_from_params
from trajectory_publisher.paths import Path as TaskPath
from trajectory_publisher.paths import path_from_params

from .scenario import Scenario, ScenarioError
from .timeseries import TimeSeries, TimeSeriesBuilder

__all__ = ["CHUNK", "TIMING_PARTS", "Setup", "build_setup", "run", "run_scenario", "step_ns"]


@dataclass
class Setup:
    """Everything one run needs, built from a scenario."""

    scenario: Scenario
    model: RobotModel
    path: TaskPath
    disturbance: Disturbance
    controller: Controller
    plant: Plant
    dt: float
    steps: int
    changes: list[ParameterChange] = field(default_factory=list)
    """Scheduled parameter changes (``plant_sim: parameter_changes``), applied in :func:`run`."""

    @property
    def omega_on_plant(self) -> bool:
        return self.controller.config.omega_placement == "plant"


def build_setup(scenario: Scenario) -> Setup:
    base = scenario.file.parent
    cparams = scenario.params("rnn_controller")
    model = model_from_params(cparams, base)
    config = ControllerConfig.from_params(model, controller_params(cparams))
    tparams = scenario.params("trajectory_publisher")
    path = path_from_params(tparams, base)
    if path.dim != model.m:
        raise ScenarioError(
            f"scenario {scenario.name}: path {path.name!r} is {path.dim}-D but the "
            f"robot's task ({model.task}) is {model.m}-D"
        )
    dist = disturbance_from_params(scenario.params("disturbance_injector"), model.m)
    pparams = scenario.params("plant_sim")
    pmodel = model_from_params(pparams, base)
    q0 = pparams.get("initial_position", [0.0] * pmodel.n)
    plant = Plant(
        pmodel,
        q0,
        pparams.get("initial_velocity"),
        substeps=int(pparams.get("substeps", 1)),
        integrator=str(pparams.get("integrator", "rk4")),
    )
    dt = step_ns(config.dt) / 1e9
    steps = int(round(scenario.duration / dt))
    try:
        changes = parse_parameter_changes(pparams.get("parameter_changes", []), step_ns(config.dt))
    except ValueError as exc:
        raise ScenarioError(f"scenario {scenario.name}: {exc}") from None
    other = sorted({c.node for c in changes} - {"rnn_controller"})
    if other:
        raise ScenarioError(
            f"scenario {scenario.name}: parameter_changes for {other}: the "
            f"in-process run changes rnn_controller's parameters only"
        )
    return Setup(scenario, model, path, dist, Controller(model, config), plant, dt, steps, changes)


def _retuner(setup: Setup) -> Callable[[ParameterChange], None]:
    """Applies a scheduled change to the controller with the node's rules
    (:func:`rnn_controller.tuning.retune`); an invalid one ends the run with its reason."""
    model, ctrl = setup.model, setup.controller
    cparams = setup.scenario.params("rnn_controller")
    values = {k: cparams.get(k, d) for k, (d, _doc) in CONTROLLER_PARAMETERS.items()}
    cfg, b = ctrl.config, ctrl.config.bounds
    start = {
        "position_lower": b.position_lower,
        "position_upper": b.position_upper,
        "velocity_lower": b.velocity_lower,
        "velocity_upper": b.velocity_upper,
        "acceleration_lower": b.acceleration_lower,
        "acceleration_upper": b.acceleration_upper,
        "torque_lower": cfg.tau_lower,
        "torque_upper": cfg.tau_upper,
    }
    wide = widest_limits(model, start)

    def apply(change: ParameterChange) -> None:
        nonlocal values
        try:
            new, values = retune(model, values, {change.name: change.value}, wide)
        except Exception as exc:  # ConfigError and friends: one clear line
            raise ScenarioError(
                f"scenario {setup.scenario.name}: parameter change "
                f"{change.describe()} refused: {exc}"
            ) from None
        ctrl.config = new

    return apply


def step_ns(dt: float) -> int:
    """The control period as integer nanoseconds: instants are t_k = k·step_ns·1e-9 s, the same
    stamps a node on ROS time sees, so in-process and node runs evaluate everything at
    bit-identical times."""
    return int(round(dt * 1e9))


#: Instants whose path and disturbance samples are evaluated together (one vectorised call
#: each; :meth:`~trajectory_publisher.paths.Path.sample` gives every row the numbers a call
#: at that instant alone gives, as a node evaluates them).
CHUNK = 2048

#: Parts of a run's wall time that :func:`run` reports in ``timing`` [s].
TIMING_PARTS: tuple[str, ...] = ("reference", "controller", "plant", "record")


def run(
    setup: Setup,
    *,
    progress: Callable[[str], None] | None = None,
    timing: dict[str, float] | None = None,
) -> TimeSeries:
    """Run the closed loop for the scenario's duration; one row per control instant.

    ``timing``, if given, receives the wall time [s] spent in each of :data:`TIMING_PARTS`
    (path and disturbance sampling, ``Controller.step``, ``Plant.step``, writing the rows)
    and ``"total"``, the whole loop; the rest is the loop itself (and scheduled retuning).
    """
    sc, model, ctrl, plant = setup.scenario, setup.model, setup.controller, setup.plant
    cfg = ctrl.config
    meta = run_meta(
        cfg,
        model,
        scenario=sc.name,
        transient_s=sc.transient,
        disturbance=setup.disturbance.kind,
        path=setup.path.name,
    )
    if setup.changes:
        meta["parameter_changes"] = [
            f"t = {c.k * step_ns(setup.dt) * 1e-9:g} s: {c.describe()}" for c in setup.changes
        ]
    retune_now = _retuner(setup)
    pending = list(setup.changes)
    out = TimeSeriesBuilder(setup.steps, model.n, model.m, meta)
    col = out.columns()
    c_t, c_q, c_qd, c_qdd, c_tau = col["t"], col["q"], col["qd"], col["qdd"], col["tau"]
    c_r, c_rd, c_w, c_l1, c_l2, c_l3 = (
        col[k] for k in ("r", "r_d", "omega", "lam1", "lam2", "lam3")
    )
    c_status, c_iter, c_res, c_us, c_qdda = (
        col[k] for k in ("status", "iterations", "residual", "solve_time_us", "qdd_actual")
    )
    path, disturbance, plant_step, ctrl_step = setup.path, setup.disturbance, plant.step, ctrl.step
    omega_on_plant = setup.omega_on_plant
    dt = setup.dt
    dt_ns = step_ns(dt)
    clock = time.perf_counter
    t_ref = t_ctrl = t_plant = t_rec = 0.0
    rr = rrd = rrdd = ww = c_t  # the current chunk's samples (set at k = 0)
    t_wall = time.monotonic()
    t_start = clock()
    next_report = t_wall + 2.0
    for k in range(setup.steps):
        if pending and pending[0].k <= k:
            while pending and pending[0].k <= k:  # before instant k, as the node suite does
                retune_now(pending.pop(0))
            omega_on_plant = setup.omega_on_plant
        c0 = clock()
        j = k % CHUNK
        if j == 0:  # the next CHUNK instants t = k·Δt, as integer ns (the nodes' stamps)
            ts = (np.arange(k, min(k + CHUNK, setup.steps), dtype=np.int64) * dt_ns) * 1e-9
            rr, rrd, rrdd = path.sample(ts)
            ww = disturbance.sample(ts)
            c_t[k : k + ts.size] = ts
            c_rd[k : k + ts.size] = rr
            c_w[k : k + ts.size] = ww
        t = (k * dt_ns) * 1e-9
        q, v = plant.q, plant.v
        w = ww[j]
        ref = Reference(rr[j], rrd[j], rrdd[j])
        c1 = clock()
        o = ctrl_step(t, q, v, ref, w)
        c2 = clock()
        l1, l2, l3 = o.lambdas
        c_q[k] = q
        c_qd[k] = v
        c_qdd[k] = o.qdd
        c_tau[k] = o.tau
        c_r[k] = o.r
        c_l1[k] = l1
        c_l2[k] = l2
        c_l3[k] = l3
        c_status[k] = int(o.status)
        res = o.result
        if res is not None:
            c_iter[k] = res.iterations
            c_res[k] = res.residual
        c_us[k] = o.solve_time_us
        c3 = clock()
        plant_step(o.tau, dt, w if omega_on_plant else None)
        c4 = clock()
        c_qdda[k] = plant.mean_acceleration  # (θ̇_{k+1} − θ̇_k)/Δt
        t_ref += c1 - c0
        t_ctrl += c2 - c1
        t_plant += c4 - c3
        t_rec += (c3 - c2) + (clock() - c4)
        if progress is not None and time.monotonic() >= next_report:
            now = time.monotonic()
            rate = (k + 1) / max(now - t_wall, 1e-9)
            eta = (setup.steps - k - 1) / max(rate, 1e-9)
            progress(
                f"[rnn-sim] {sc.name}: t = {t:6.2f} / {sc.duration:.2f} s  |e| = "
                f"{np.linalg.norm(o.e):.2e} m  {rate * dt:5.1f}x real time  ~{eta:4.0f} s left"
            )
            next_report = now + 2.0
    out.mark_filled(setup.steps)
    if timing is not None:
        timing.update(
            reference=t_ref, controller=t_ctrl, plant=t_plant, record=t_rec, total=clock() - t_start
        )
    return out.build()


def run_scenario(path_or_scenario, *, progress: bool = False) -> TimeSeries:
    """Load (if a path) and run a scenario in-process."""
    from .scenario import load_scenario

    sc = (
        path_or_scenario
        if isinstance(path_or_scenario, Scenario)
        else load_scenario(path_or_scenario)
    )
    report = (lambda s: print(s, file=sys.stderr, flush=True)) if progress else None
    return run(build_setup(sc), progress=report)
