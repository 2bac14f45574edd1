"""The in-process closed loop: trajectory → controller → plant, one scenario, no middleware.

This is the composition root of the core: it builds the robot model, the path, the
disturbance, the controller and the plant from a scenario's sections (exactly as the nodes
build theirs) and steps them at the control rate. Per instant k at t_k = k·Δt:

    ref = path(t_k);  ω = disturbance(t_k)
    τ_k = controller.step(t_k, θ_k, θ̇_k, ref, ω if ω enters b0)
    (θ_{k+1}, θ̇_{k+1}) = plant.step(τ_k, Δt, ω if ω acts on the robot)
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from disturbance_injector.disturbances import Disturbance, make_disturbance
from plant_sim.plant import Plant
from rnn_controller.config import PARAMETERS as CONTROLLER_PARAMETERS
from rnn_controller.config import ControllerConfig
from rnn_controller.controller import Controller, Reference
from robot_model import RobotModel
from trajectory_publisher.paths import Path as TaskPath
from trajectory_publisher.paths import make_path

from .scenario import Scenario, ScenarioError
from .timeseries import TimeSeries, TimeSeriesBuilder

__all__ = ["Setup", "build_setup", "run", "run_scenario", "make_model", "make_task_path",
           "make_scenario_disturbance", "controller_params"]


def make_model(params: dict[str, Any], scenario: Scenario | None = None) -> RobotModel:
    """The robot of a node's parameters: ``robot`` (packaged) or ``robot_description_file``."""
    kw: dict[str, Any] = {}
    if params.get("tip_frame"):
        kw["tip_frame"] = params["tip_frame"]
    if params.get("task"):
        kw["task"] = params["task"]
    if params.get("joints"):
        kw["joint_names"] = list(params["joints"])
    urdf = params.get("robot_description_file")
    if urdf:
        path = scenario.resolve_file(urdf) if scenario is not None else urdf
        if "tip_frame" not in kw:
            raise ScenarioError("robot_description_file needs tip_frame")
        return RobotModel(path, **kw)
    return RobotModel.from_name(str(params.get("robot", "puma560")), **kw)


def make_task_path(params: dict[str, Any], scenario: Scenario | None = None) -> TaskPath:
    name = str(params.get("path", "butterfly"))
    kw: dict[str, Any] = {}
    if name == "sampled":
        f = params.get("path_file")
        kw["file"] = scenario.resolve_file(f) if (scenario is not None and f) else f
    elif "path_time_scale" in params:
        kw["time_scale"] = float(params["path_time_scale"])
    return make_path(name, **kw)


def make_scenario_disturbance(params: dict[str, Any], dim: int) -> Disturbance:
    kind = str(params.get("kind", "none"))
    kw: dict[str, Any] = {}
    for key in ("amplitude", "frequency", "rate", "phase", "low", "high"):
        v = params.get(key)
        if v is not None and not (isinstance(v, (list, tuple)) and len(v) == 0):
            kw[key] = v
    if kind == "random":
        kw["seed"] = int(params.get("seed", 0))
        if "period" in params:
            kw["period"] = float(params["period"])
    if kind != "none" and "start_time" in params:
        kw["start_time"] = float(params["start_time"])
    return make_disturbance(kind, dim, **kw)


def controller_params(params: dict[str, Any]) -> dict[str, Any]:
    """The subset of a node's merged parameters that configures the controller."""
    return {k: v for k, v in params.items() if k in CONTROLLER_PARAMETERS}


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

    @property
    def omega_on_plant(self) -> bool:
        return self.controller.config.omega_placement == "plant"


def build_setup(scenario: Scenario) -> Setup:
    cparams = scenario.params("rnn_controller")
    model = make_model(cparams, scenario)
    config = ControllerConfig.from_params(model, controller_params(cparams))
    tparams = scenario.params("trajectory_publisher")
    path = make_task_path(tparams, scenario)
    if path.dim != model.m:
        raise ScenarioError(f"scenario {scenario.name}: path {path.name!r} is {path.dim}-D but the "
                            f"robot's task ({model.task}) is {model.m}-D")
    dist = make_scenario_disturbance(scenario.params("disturbance_injector"), model.m)
    pparams = scenario.params("plant_sim")
    pmodel = make_model(pparams, scenario)
    q0 = pparams.get("initial_position", [0.0] * pmodel.n)
    plant = Plant(pmodel, q0, pparams.get("initial_velocity"), substeps=int(pparams.get("substeps", 1)))
    dt = config.dt
    steps = int(round(scenario.duration / dt))
    return Setup(scenario, model, path, dist, Controller(model, config), plant, dt, steps)


def run(setup: Setup, *, progress: Callable[[str], None] | None = None) -> TimeSeries:
    """Run the closed loop for the scenario's duration; one row per control instant."""
    sc, model, ctrl, plant = setup.scenario, setup.model, setup.controller, setup.plant
    cfg = ctrl.config
    b = cfg.bounds
    meta = {
        "scenario": sc.name, "scheme": cfg.scheme, "robot": model.urdf_path.stem,
        "joint_names": list(model.joint_names), "dt": setup.dt, "transient_s": sc.transient,
        "omega_placement": cfg.omega_placement, "disturbance": setup.disturbance.kind,
        "path": setup.path.name,
        "solver": {"name": "daqp (velocity QP)" if cfg.scheme == "scheme11" else
                   ("rnn" if cfg.solver == "rnn" else cfg.exact_backend),
                   "mode": cfg.rnn.mode if cfg.solver == "rnn" and cfg.scheme != "scheme11" else "exact"},
        "limits": {
            "position_lower": b.position_lower.tolist(), "position_upper": b.position_upper.tolist(),
            "velocity_lower": b.velocity_lower.tolist(), "velocity_upper": b.velocity_upper.tolist(),
            "acceleration_lower": b.acceleration_lower.tolist(),
            "acceleration_upper": b.acceleration_upper.tolist(),
            "torque_lower": cfg.tau_lower.tolist(), "torque_upper": cfg.tau_upper.tolist(),
        },
    }
    out = TimeSeriesBuilder(setup.steps, model.n, model.m, meta)
    dt = setup.dt
    t_wall = time.monotonic()
    next_report = t_wall + 2.0
    for k in range(setup.steps):
        t = k * dt
        q, v = plant.q, plant.v
        ps = setup.path(t)
        w = setup.disturbance(t)
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), w)
        l1, l2, l3 = o.lambdas
        out.set_row(k, t=t, q=q, qd=v, qdd=o.qdd, tau=o.tau, r=o.r, r_d=ps.r, omega=w, lam1=l1, lam2=l2,
                    lam3=l3, status=int(o.status), iterations=o.result.iterations if o.result else 0,
                    residual=o.result.residual if o.result else np.nan, solve_time_us=o.solve_time_us)
        plant.step(o.tau, dt, w if setup.omega_on_plant else None)
        if progress is not None and time.monotonic() >= next_report:
            now = time.monotonic()
            rate = (k + 1) / max(now - t_wall, 1e-9)
            eta = (setup.steps - k - 1) / max(rate, 1e-9)
            progress(f"[rnn-sim] {sc.name}: t = {t:6.2f} / {sc.duration:.2f} s  |e| = "
                     f"{np.linalg.norm(o.e):.2e} m  {rate * dt:5.1f}x real time  ~{eta:4.0f} s left")
            next_report = now + 2.0
    return out.build()


def run_scenario(path_or_scenario, *, progress: bool = False) -> TimeSeries:  # noqa: ANN001
    """Load (if a path) and run a scenario in-process."""
    from .scenario import load_scenario  # noqa: PLC0415

    sc = path_or_scenario if isinstance(path_or_scenario, Scenario) else load_scenario(path_or_scenario)
    report = (lambda s: print(s, file=sys.stderr, flush=True)) if progress else None
    return run(build_setup(sc), progress=report)
