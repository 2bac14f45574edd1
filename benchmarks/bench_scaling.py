#!/usr/bin/env python3
"""How the cost of a control instant grows with the number of joints (prints a table).

    .venv/bin/python benchmarks/bench_scaling.py [--duration 3] [--repeat 2] [--sizes 12 20 30]

Robots: the PUMA 560 (n = 6, ``scenarios/puma_butterfly.yaml``), the Franka Panda (n = 7,
``scenarios/panda_butterfly.yaml``) and generated serial chains of n revolute joints (URDFs
written into a temporary folder): 1.2 m long in total, joint axes alternating between y and x,
each link a solid aluminium-like cylinder (radius 4 cm, 0.5 kg + 10 kg/m of length, its own
inertia tensor), torque limits 1.5× the gravity torque of the arm stretched out horizontally
plus 10 Nm, ±3 rad/s and ±10 rad/s², angles ±3 rad; start bent (0.25 rad at every joint); the
paper's butterfly path (eq. (20)) centred so that it starts at the tip. Every robot runs the
closed loop (scheme (10), paper's gains, 1 kHz, RK4 plant) for ``--duration`` seconds.

Columns, medians over the instants in µs (p99 in brackets): ``Controller.step`` (one whole
control instant: model terms + QP assembly + solve + τ, as the loop calls it); the RNN
(``converge`` + polish, warm-started from the previous instant) and daqp (cold) through
``rnn_controller.solve`` on the very QP instances of that run, replayed in order. The last row is
the growth exponent p of a least-squares fit median ∝ n^p over all robots (log-log). Wall-clock
times of whatever machine runs it: compare within one run.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LENGTH = 1.2  # total chain length [m]
RADIUS = 0.04  # link cylinder radius [m]
G = 9.81  # [m/s^2]


def chain_urdf(n: int) -> tuple[str, list[float]]:
    """URDF text of an n-joint revolute chain and its torque limits [Nm] (see module doc)."""
    lk = LENGTH / n
    mass = 0.5 + 10.0 * lk
    ixx = iyy = mass * (3 * RADIUS**2 + lk**2) / 12.0
    izz = mass * RADIUS**2 / 2.0
    # Gravity torque at joint i with the arm stretched horizontally: links i..n-1 at arm's
    # length (link j's centre (j - i + 0.5) lk from joint i).
    effort = [
        1.5 * G * sum(mass * (j - i + 0.5) * lk for j in range(i, n)) + 10.0 for i in range(n)
    ]
    parts = [f'<?xml version="1.0"?>\n<robot name="chain{n}">', '  <link name="base"/>']
    for i in range(n):
        parts.append(
            f'  <link name="link{i + 1}"><inertial><origin xyz="0 0 {lk / 2:.6f}"/>'
            f'<mass value="{mass:.6f}"/><inertia ixx="{ixx:.8f}" ixy="0" ixz="0" '
            f'iyy="{iyy:.8f}" iyz="0" izz="{izz:.8f}"/></inertial></link>'
        )
    parts.append('  <link name="tip"/>')
    for i in range(n):
        parent = "base" if i == 0 else f"link{i}"
        z = 0.0 if i == 0 else lk
        axis = "0 1 0" if i % 2 == 0 else "1 0 0"
        parts.append(
            f'  <joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i + 1}"/><origin xyz="0 0 {z:.6f}"/><axis xyz="{axis}"/>'
            f'<limit lower="-3" upper="3" effort="{effort[i]:.3f}" velocity="3"/></joint>'
        )
    parts.append(
        f'  <joint name="tip_joint" type="fixed"><parent link="link{n}"/><child link="tip"/>'
        f'<origin xyz="0 0 {lk:.6f}"/></joint>'
    )
    parts.append("</robot>\n")
    return "\n".join(parts), effort


def _list(xs: list[float]) -> str:
    return "[" + ", ".join(repr(float(x)) for x in xs) + "]"


def chain_scenario(folder: Path, n: int) -> Path:
    """Write chain<n>.urdf and its scenario file into ``folder``; return the scenario's path."""
    text, effort = chain_urdf(n)
    (folder / f"chain{n}.urdf").write_text(text, encoding="utf-8")
    base = (ROOT / "scenarios" / "puma_butterfly.yaml").read_text(encoding="utf-8")
    head, _, _ = base.partition("    position_lower:")
    head = head.replace(
        "robot: puma560", f"robot_description_file: chain{n}.urdf\n    tip_frame: tip"
    ).replace("scenario: puma_butterfly", f"scenario: chain{n}_butterfly")
    body = [
        f"    position_lower: {_list([-2.9] * n)}",
        f"    position_upper: {_list([2.9] * n)}",
        f"    velocity_lower: {_list([-3.0] * n)}",
        f"    velocity_upper: {_list([3.0] * n)}",
        f"    acceleration_lower: {_list([-10.0] * n)}",
        f"    acceleration_upper: {_list([10.0] * n)}",
        f"    torque_lower: {_list([-e for e in effort])}",
        f"    torque_upper: {_list(effort)}",
        "/**/plant_sim:",
        "  ros__parameters:",
        f"    initial_position: {_list([0.25] * n)}",
        f"    initial_velocity: {_list([0.0] * n)}",
    ]
    f = folder / f"chain{n}_butterfly.yaml"
    f.write_text(head + "\n".join(body) + "\n", encoding="utf-8")
    return f


def measure(scenario_file: Path, duration: float, repeat: int, recenter: bool) -> dict:
    """Run the closed loop, timing Controller.step; replay its QPs through the RNN and daqp."""
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, step_ns
    from rnn_controller import Status, solve
    from rnn_controller.controller import Reference
    from rnn_controller.scheme import build_qp
    from trajectory_publisher.paths import make_path

    setup = build_setup(load_scenario(scenario_file))
    ctrl, plant, model, cfg = setup.controller, setup.plant, setup.model, setup.controller.config
    if recenter:  # the butterfly, starting at the tip's start position
        shape0 = make_path("butterfly", center=np.zeros(3))(0.0).r
        setup.path = make_path("butterfly", center=model.forward_kinematics(plant.q) - shape0)
    steps = round(duration / setup.dt)
    step_us = np.empty(steps)
    qps = []
    err = np.empty(steps)
    zero_w = np.zeros(model.m)
    for k in range(steps):
        t = (k * step_ns(setup.dt)) * 1e-9
        ps = setup.path(t)
        q, v = plant.q.copy(), plant.v.copy()
        t0 = time.perf_counter_ns()
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), None)
        step_us[k] = (time.perf_counter_ns() - t0) / 1e3
        err[k] = float(np.linalg.norm(o.e))
        terms = model.terms(q, v)
        qp, _ = build_qp(
            cfg.scheme,
            terms,
            v,
            q,
            ps.r,
            ps.rd,
            ps.rdd,
            ctrl.e_int,
            zero_w,
            cfg.gains,
            cfg.bounds,
            cfg.tau_lower,
            cfg.tau_upper,
        )
        qps.append(qp)
        plant.step(o.tau, setup.dt)
    times: dict[str, np.ndarray] = {}
    agree = 0.0
    for label in ("rnn", "daqp"):
        best = None
        for _ in range(repeat):
            us = np.empty(len(qps))
            warm = None
            for k, qp in enumerate(qps):
                t0 = time.perf_counter_ns()
                r = solve(qp, "rnn", warm) if label == "rnn" else solve(qp, "exact")
                us[k] = (time.perf_counter_ns() - t0) / 1e3
                warm = r
            if best is None or np.median(us) < np.median(best):
                best = us
        times[label] = best
    for qp in qps[:: max(1, len(qps) // 50)]:  # the two answers agree (a sanity check)
        a, b = solve(qp, "rnn"), solve(qp, "exact")
        if a.status == b.status == Status.SOLVED:
            agree = max(agree, float(np.max(np.abs(a.qdd - b.qdd))))
    return {
        "n": model.n,
        "step": step_us,
        "rnn": times["rnn"],
        "daqp": times["daqp"],
        "err_final": err[-1],
        "agree": agree,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3.0, help="seconds of closed loop per robot")
    ap.add_argument("--repeat", type=int, default=2, help="replays of the QPs (best kept)")
    ap.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=[12, 20, 30],
        help="joint counts of the generated chains",
    )
    args = ap.parse_args()
    if args.duration <= 0 or args.repeat < 1 or any(s < 3 for s in args.sizes):
        ap.error("--duration must be > 0, --repeat >= 1, every --sizes >= 3")

    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        robots = [
            ("PUMA 560", ROOT / "scenarios" / "puma_butterfly.yaml", False),
            ("Panda", ROOT / "scenarios" / "panda_butterfly.yaml", False),
        ]
        robots += [(f"chain {n}", chain_scenario(Path(tmp), n), True) for n in args.sizes]
        for label, f, recenter in robots:
            print(f"{label}: {args.duration:g} s of closed loop ...", flush=True)
            rows.append((label, measure(f, args.duration, args.repeat, recenter)))

    def cell(us: np.ndarray) -> str:
        return f"{np.median(us):8.1f} ({np.percentile(us, 99):7.1f})"

    print()
    print(
        f"| {'robot':10s} | {'n':>3s} | {'Controller.step µs':>20s} | {'RNN solve µs':>20s} | "
        f"{'daqp solve µs':>20s} | {'‖e‖ final m':>11s} | {'|RNN − daqp| θ̈':>15s} |"
    )
    print("|" + "|".join("-" * w for w in (12, 5, 22, 22, 22, 13, 17)) + "|")
    for label, m in rows:
        print(
            f"| {label:10s} | {m['n']:3d} | {cell(m['step']):>20s} | {cell(m['rnn']):>20s} | "
            f"{cell(m['daqp']):>20s} | {m['err_final']:11.1e} | {m['agree']:15.1e} |"
        )
    ns = np.array([m["n"] for _, m in rows], dtype=float)
    exps = []
    for key in ("step", "rnn", "daqp"):
        med = np.array([np.median(m[key]) for _, m in rows])
        exps.append(float(np.polyfit(np.log(ns), np.log(med), 1)[0]))
    print(
        f"| {'growth p':10s} | {'':3s} | {'n^' + format(exps[0], '.2f'):>20s} | "
        f"{'n^' + format(exps[1], '.2f'):>20s} | {'n^' + format(exps[2], '.2f'):>20s} | "
        f"{'':11s} | {'':15s} |"
    )
    worst = max(exps)
    print(
        f"\nworst growth exponent {worst:.2f} "
        f"({'within' if worst <= 2.0 else 'beyond'} the quadratic target)"
    )
    return 0 if math.isfinite(worst) else 1


if __name__ == "__main__":
    raise SystemExit(main())
