#!/usr/bin/env python3
"""Scheme (10) solved by the RNN against TSID on the same PUMA runs (prints a table).

    .venv/bin/python benchmarks/compare_tsid.py [--duration 20] [--env out/tsid-venv]

TSID (stack-of-tasks, PyPI ``tsid``) solves an acceleration-level QP too: it minimises the
weighted task residuals subject to the bounds, per instant, with a hierarchical QP solver
(eiquadprog). Both controllers run here on the same cases, in one run:

- PUMA 560 butterfly and triangle (``scenarios/puma_{butterfly,triangle}[_constant|_linear].yaml``),
  undisturbed, and with the constant and the linear ω of the paper added into the task;
- the same plant (``plant_sim.Plant``: RK4, torque held over the 1 ms step, the PUMA with rotor
  inertia), the same path, start posture and 1 kHz period;
- the same bounds: θ ∈ [θ⁻, θ⁺], θ̇, θ̈ boxes and τ ∈ [τ⁻, τ⁺] of the scenario;
- the gains where they correspond: TSID's task acceleration is r̈_d + ω − Kp e − Kd ė with
  Kp = α = 21, Kd = β = 7 (scheme (10) also has γ∫e, which TSID's task has not).

TSID's problem, as TSID is meant to be used: the tool position (``TaskSE3Equality``, mask
x, y, z, world axes) as a cost of weight 1, ‖θ̈‖² (``TaskJointPosture`` with Kp = Kd = 0) as a
cost of weight 1e-5, and as constraints ``TaskJointPosVelAccBounds`` (angle, velocity and
acceleration bounds, with TSID's viability rule for the angles) and ``TaskActuationBounds``;
``RobotWrapper(model, FIXED_BASE_SYSTEM, False)`` on the project's own Pinocchio model.

Measured per case and controller: ‖e‖ max over t ≥ 5 s and final [m], the largest excess over
each bound (θ and θ̇ of the robot, the commanded θ̈, τ before any clip) and the wall-clock time
of one control instant (ours: ``Controller.step``; TSID: reference update + problem data +
solve + τ), medians and p99 in µs. Both apply τ clipped into [τ⁻, τ⁺] to the plant.

TSID runs in its own environment (``--env``, created on first use from
``benchmarks/requirements-tsid.txt``; a few minutes plus ≈ 10 minutes of C++ build), because its
wheel does not work beside the project's Pinocchio; this script calls that environment's Python
on itself (``--worker``) and prints both sides' numbers together.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import venv
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CASES = (
    "puma_butterfly",
    "puma_triangle",
    "puma_butterfly_constant",
    "puma_triangle_constant",
    "puma_butterfly_linear",
    "puma_triangle_linear",
)
TSID_VERSION = "1.10.0"


# -- the benchmark-only environment -----------------------------------------------------------
def _run(cmd: list[str], env: dict[str, str] | None = None) -> None:
    print("  $ " + " ".join(cmd[:6]) + (" ..." if len(cmd) > 6 else ""), flush=True)
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        tail = (r.stdout + r.stderr).strip().splitlines()[-15:]
        raise SystemExit(
            "compare_tsid: error: setting up the TSID environment failed:\n" + "\n".join(tail)
        )


def ensure_env(env_dir: Path) -> Path:
    """The TSID environment's Python; built on first use (see requirements-tsid.txt)."""
    py = env_dir / "bin" / "python"
    if py.is_file():
        probe = subprocess.run(
            [str(py), "-c", "import tsid, pinocchio, yaml, scipy"],
            capture_output=True,
            text=True,
            check=False,
        )
        if probe.returncode == 0:
            return py
    print(f"creating the TSID environment in {env_dir} (once) ...", flush=True)
    venv.create(env_dir, with_pip=True, clear=True)
    pip = [str(py), "-m", "pip", "install", "--quiet"]
    _run(pip + ["-r", str(ROOT / "benchmarks" / "requirements-tsid.txt")])
    wheels = env_dir / "wheels"
    build_env = dict(
        os.environ,
        CMEEL_RUN_TESTS="OFF",  # its C++ tests run for CPU-minutes
        PATH=f"{env_dir / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
    )
    build_env.setdefault("CMEEL_JOBS", "2")
    _run(
        [
            str(py),
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-build-isolation",
            "--no-deps",
            "--no-binary",
            "libtsid",
            "-w",
            str(wheels),
            f"libtsid=={TSID_VERSION}",
        ],
        env=build_env,
    )
    _run(pip + ["--no-deps", *map(str, sorted(wheels.glob("libtsid-*.whl")))])
    _run(pip + ["--no-deps", f"tsid=={TSID_VERSION}"])
    return py


# -- shared: the scenario's numbers and the summary -----------------------------------------
def read_scenario(name: str) -> dict[str, Any]:
    """The sections of a scenario file as plain dicts (no project imports: runs in both envs)."""
    import yaml

    data = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text(encoding="utf-8"))
    out: dict[str, Any] = {}
    for key, body in data.items():
        node = str(key).lstrip("/").removeprefix("**/")
        out[node] = body["ros__parameters"]
    return out


def summarise(
    t: np.ndarray,
    err: np.ndarray,
    viol: dict[str, float],
    us: np.ndarray,
    transient: float,
    failures: int,
) -> dict[str, Any]:
    after = t >= transient
    return {
        "err_max_after": float(err[after].max()),
        "err_final": float(err[-1]),
        "viol": viol,
        "us_median": float(np.median(us)),
        "us_p99": float(np.percentile(us, 99)),
        "failures": failures,
    }


def _excess(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return float(max(0.0, np.max(x - hi), np.max(lo - x)))


class _Bounds:
    def __init__(self, c: dict[str, Any]) -> None:
        self.q = (np.array(c["position_lower"]), np.array(c["position_upper"]))
        self.v = (np.array(c["velocity_lower"]), np.array(c["velocity_upper"]))
        self.a = (np.array(c["acceleration_lower"]), np.array(c["acceleration_upper"]))
        self.tau = (np.array(c["torque_lower"]), np.array(c["torque_upper"]))
        self.worst = {"q": 0.0, "qd": 0.0, "qdd": 0.0, "tau": 0.0}

    def check(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau: np.ndarray) -> None:
        w = self.worst
        w["q"] = max(w["q"], _excess(q, *self.q))
        w["qd"] = max(w["qd"], _excess(v, *self.v))
        w["qdd"] = max(w["qdd"], _excess(a, *self.a))
        w["tau"] = max(w["tau"], _excess(tau, *self.tau))


# -- ours ------------------------------------------------------------------------------------
def run_ours(name: str, duration: float) -> dict[str, Any]:
    import dataclasses

    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, step_ns
    from rnn_controller.controller import Reference

    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    sc = dataclasses.replace(sc, common={**sc.common, "duration": duration})
    setup = build_setup(sc)
    bounds = _Bounds(sc.params("rnn_controller"))
    ctrl, plant, dt = setup.controller, setup.plant, setup.dt
    n = setup.steps
    t_all, err, us = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        t = (k * step_ns(dt)) * 1e-9
        q, v = plant.q, plant.v
        ps = setup.path(t)
        w = setup.disturbance(t)
        t0 = time.perf_counter_ns()
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), w)
        us[k] = (time.perf_counter_ns() - t0) / 1e3
        pre = o.tau if o.tau_preclip is None else o.tau_preclip
        bounds.check(q, v, o.qdd, pre)
        t_all[k], err[k] = t, float(np.linalg.norm(o.e))
        plant.step(o.tau, dt, None)
    return summarise(t_all, err, bounds.worst, us, sc.transient, 0)


# -- TSID (runs inside the TSID environment) ----------------------------------------------------
def run_tsid(name: str, duration: float) -> dict[str, Any]:
    sys.path.insert(0, str(ROOT))
    import pinocchio as pin
    import tsid

    from disturbance_injector.disturbances import disturbance_from_params
    from plant_sim.plant import Plant
    from robot_model import RobotModel
    from trajectory_publisher.paths import path_from_params

    sections = read_scenario(name)
    common = sections["**"]
    c = {**common, **sections["rnn_controller"]}
    model = RobotModel.from_name(str(common["robot"]))
    path = path_from_params({**common, **sections["trajectory_publisher"]})
    dist = disturbance_from_params({**common, **sections["disturbance_injector"]}, model.m)
    pp = {**common, **sections["plant_sim"]}
    plant = Plant(model, pp["initial_position"], pp.get("initial_velocity"))
    bounds = _Bounds(c)
    dt = 1.0 / float(common.get("control_rate_hz", 1000.0))
    n_j = model.n

    robot = tsid.RobotWrapper(model.pin_model, tsid.FIXED_BASE_SYSTEM, False)
    assert robot.nq == robot.nv == robot.na == n_j, "TSID did not build a fixed-base robot"
    form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    q0, v0 = plant.q.copy(), plant.v.copy()
    form.computeProblemData(0.0, q0, v0)
    # TSID's M against the project's (rotor inertia included on both sides).
    m_diff = float(np.max(np.abs(robot.mass(form.data()) - model.dynamics(q0, v0)[0])))

    ee = tsid.TaskSE3Equality("tool-position", robot, model.tip_frame)
    ee.setKp(float(c["alpha"]) * np.ones(6))
    ee.setKd(float(c["beta"]) * np.ones(6))
    ee.setMask(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))
    ee.useLocalFrame(False)
    form.addMotionTask(ee, 1.0, 1, 0.0)
    reg = tsid.TaskJointPosture("min-acceleration", robot)
    reg.setKp(np.zeros(n_j))
    reg.setKd(np.zeros(n_j))
    zero = tsid.TrajectorySample(n_j)
    reg.setReference(zero)
    form.addMotionTask(reg, 1e-5, 1, 0.0)
    jb = tsid.TaskJointPosVelAccBounds("joint-bounds", robot, dt, False)
    jb.setPositionBounds(bounds.q[0], bounds.q[1])
    jb.setVelocityBounds(bounds.v[1])
    jb.setAccelerationBounds(bounds.a[1])
    form.addMotionTask(jb, 1.0, 0, 0.0)
    ab = tsid.TaskActuationBounds("torque-bounds", robot)
    ab.setBounds(bounds.tau[0], bounds.tau[1])
    form.addActuationTask(ab, 1.0, 0, 0.0)
    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(form.nVar, form.nEq, form.nIn)

    rot = np.eye(3).reshape(-1, order="F")
    sample = tsid.TrajectorySample(12, 6)
    steps = round(duration / dt)
    t_all, err, us = np.empty(steps), np.empty(steps), np.empty(steps)
    failures = 0
    tau = np.zeros(n_j)
    lo_tau, hi_tau = bounds.tau
    for k in range(steps):
        t = k * dt
        q, v = plant.q, plant.v
        ps = path(t)
        w = dist(t)
        t0 = time.perf_counter_ns()
        sample.value(np.concatenate((ps.r, rot)))
        sample.derivative(np.concatenate((ps.rd, np.zeros(3))))
        sample.second_derivative(np.concatenate((ps.rdd + w, np.zeros(3))))
        ee.setReference(sample)
        hqp = form.computeProblemData(t, q, v)
        sol = solver.solve(hqp)
        if sol.status == 0:
            a = form.getAccelerations(sol)
            tau = form.getActuatorForces(sol)
        else:
            failures += 1
            a = np.zeros(n_j)
        us[k] = (time.perf_counter_ns() - t0) / 1e3
        bounds.check(q, v, a, tau)
        t_all[k] = t
        err[k] = float(np.linalg.norm(model.forward_kinematics(q) - ps.r))
        plant.step(np.clip(tau, lo_tau, hi_tau), dt, None)
    out = summarise(t_all, err, bounds.worst, us, float(common.get("transient", 5.0)), failures)
    out["mass_matrix_vs_project"] = m_diff
    out["pinocchio"] = pin.__version__
    return out


def _fmt_viol(v: dict[str, float]) -> str:
    return " / ".join(f"{v[k]:.1e}" if v[k] > 0 else "0" for k in ("q", "qd", "qdd", "tau"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=20.0, help="seconds per case")
    ap.add_argument(
        "--env",
        type=Path,
        default=ROOT / "out" / "tsid-venv",
        help="TSID's environment (created if missing)",
    )
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if not args.duration > 5.0:
        ap.error("--duration must be > 5 s (the error is measured after the 5 s transient)")
    if args.worker:
        print(json.dumps(run_tsid(args.worker, args.duration)))
        return 0

    py = ensure_env(args.env)
    rows = []
    for name in args.cases:
        print(f"{name}: ours ...", flush=True)
        ours = run_ours(name, args.duration)
        print(f"{name}: TSID ...", flush=True)
        r = subprocess.run(
            [
                str(py),
                str(Path(__file__).resolve()),
                "--worker",
                name,
                "--duration",
                str(args.duration),
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        if r.returncode != 0:
            print(
                f"compare_tsid: error: the TSID run of {name} failed: "
                f"{(r.stderr.strip().splitlines() or ['?'])[-1]}",
                file=sys.stderr,
            )
            return 1
        theirs = json.loads(r.stdout.strip().splitlines()[-1])
        rows.append((name, ours, theirs))
    print(
        f"\nTSID {TSID_VERSION} on Pinocchio {rows[0][2]['pinocchio']}; TSID's M vs the "
        f"project's: {max(x[2]['mass_matrix_vs_project'] for x in rows):.1e} kg m^2\n"
    )
    print(
        "| case | controller | ‖e‖ max t ≥ 5 s [m] | ‖e‖ final [m] | "
        "excess θ / θ̇ / θ̈ / τ | µs per instant median (p99) | QP failures |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, ours, theirs in rows:
        for label, m in (("(10), RNN", ours), ("TSID", theirs)):
            print(
                f"| {name} | {label} | {m['err_max_after']:.2e} | {m['err_final']:.2e} | "
                f"{_fmt_viol(m['viol'])} | {m['us_median']:.0f} ({m['us_p99']:.0f}) | "
                f"{m['failures']} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
