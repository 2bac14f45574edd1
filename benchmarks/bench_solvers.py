#!/usr/bin/env python3
"""Solve-time benchmark on the QP instances of a PUMA butterfly run (prints a table).

    .venv/bin/python benchmarks/bench_solvers.py [--duration 20] [--every 1] [--repeat 3]

Replays, in order and side by side in one run, the QP (10) of every control instant of
``scenarios/puma_butterfly.yaml`` (so warm starts see what they see in the loop) with:

- the RNN in ``converge`` mode (tol 1e-8), warm-started, with and without the active-set polish;
- the RNN in ``realtime`` mode (one control period of the network per instant);
- the exact solvers daqp, quadprog, proxsuite (cold: they have no warm start here);

each through the public entry point :func:`rnn_controller.solve` (instance checks, fallbacks and
result objects included) and, for the RNN and daqp, as the bare compiled call; and the time of
one whole control instant (model terms + QP assembly + solve + τ) of ``Controller.step``, with
a bare daqp call on each of the same instants' QP beside it and the ratio instant / bare daqp.
Times are wall-clock medians/p99 over instants, in µs, on whatever machine runs it; compare the
ratios within one run, not the absolute figures across machines.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _stats(us: np.ndarray) -> tuple[float, float]:
    return float(np.median(us)), float(np.percentile(us, 99))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "puma_butterfly.yaml"))
    ap.add_argument("--duration", type=float, default=20.0, help="seconds of the run to record")
    ap.add_argument("--every", type=int, default=1, help="keep every k-th instant")
    ap.add_argument(
        "--repeat", type=int, default=3, help="passes over the instances (best pass kept)"
    )
    args = ap.parse_args()

    import daqp

    from experiments.instances import record_instances
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup
    from rnn_controller import RNNSettings, Status, solve
    from rnn_controller import _kernels as K
    from rnn_controller.controller import Reference
    from rnn_controller.scheme import build_qp

    print(
        f"recording the QP instances of {Path(args.scenario).name} ({args.duration:g} s) ...",
        flush=True,
    )
    inst = record_instances(args.scenario, duration=args.duration, every=args.every)
    qps = [i.qp for i in inst]
    print(f"{len(qps)} instances (n = {qps[0].n}, m = {qps[0].m})\n")

    variants = {
        "rnn converge + polish (default)": ("rnn", RNNSettings()),
        "rnn converge, network only": ("rnn", RNNSettings(polish=False)),
        "rnn realtime (ε = 2 ms, Δt = 1 ms)": ("rnn", RNNSettings(mode="realtime")),
        "exact: daqp": ("exact", "daqp"),
        "exact: quadprog": ("exact", "quadprog"),
        "exact: proxsuite": ("exact", "proxsuite"),
    }
    rows = {}
    for label, (solver, opt) in variants.items():
        best = None
        for _ in range(args.repeat):
            us = np.empty(len(qps))
            iters = np.empty(len(qps))
            warm = None
            nsolved = 0
            for k, qp in enumerate(qps):
                t0 = time.perf_counter_ns()
                if solver == "rnn":
                    r = solve(qp, "rnn", warm, settings=opt)
                else:
                    r = solve(qp, "exact", exact_backend=opt)
                us[k] = (time.perf_counter_ns() - t0) / 1e3
                iters[k] = r.iterations
                nsolved += r.status == Status.SOLVED
                warm = r
            if best is None or np.median(us) < np.median(best[0]):
                best = (us, iters, nsolved)
        rows[label] = best

    # Bare compiled calls on the feasible instances: the network's kernel vs daqp's C call.
    feas = [qp for qp in qps if solve(qp, "exact").status == Status.SOLVED]
    bare = {}
    for label in ("bare rnn kernel (warm, polish)", "bare daqp.solve"):
        best = None
        for _ in range(args.repeat):
            us = np.empty(len(feas))
            x = np.zeros(feas[0].n)
            y = np.zeros(feas[0].m)
            z = np.zeros(feas[0].n)
            w = np.zeros(feas[0].n)
            for k, qp in enumerate(feas):
                if label.startswith("bare rnn"):
                    t0 = time.perf_counter_ns()
                    K.converge(
                        qp.J,
                        qp.b0,
                        qp.M,
                        qp.b1,
                        qp.b2,
                        qp.lower,
                        qp.upper,
                        x,
                        y,
                        z,
                        w,
                        1e-8,
                        20000,
                        True,
                        10,
                    )
                else:
                    n, m = qp.n, qp.m
                    A = np.vstack((qp.J, qp.M))
                    bu = np.concatenate((qp.upper, qp.b0, qp.b1))
                    bl = np.concatenate((qp.lower, qp.b0, -qp.b2))
                    sense = np.zeros(2 * n + m, dtype=np.int32)
                    sense[n : n + m] = 5
                    H = np.eye(n)
                    f = np.zeros(n)
                    t0 = time.perf_counter_ns()
                    daqp.solve(H, f, A, bu, bl, sense)
                us[k] = (time.perf_counter_ns() - t0) / 1e3
            if best is None or np.median(us) < np.median(best):
                best = us
        bare[label] = best

    # One whole control instant of the controller (the loop's real cost), and beside it, on
    # the same instants, a bare daqp call on that instant's QP (10): the ratio of the two is
    # what the model terms, the assembly and the Python around them add to a bare solve.
    setup = build_setup(load_scenario(args.scenario))
    ctrl, plant, model, cfg = setup.controller, setup.plant, setup.model, setup.controller.config
    ctrl.warm_up()  # as the node does: compiled code loads before the first instant
    steps = min(setup.steps, int(args.duration / setup.dt))
    step_us = np.empty(steps)
    seen = []  # (k, θ, θ̇, reference, ∫e dt) of each instant that sent (10)'s solution
    for k in range(steps):
        t = k * setup.dt
        ps = setup.path(t)
        q, v = plant.q.copy(), plant.v.copy()
        t0 = time.perf_counter_ns()
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd))
        step_us[k] = (time.perf_counter_ns() - t0) / 1e3
        plant.step(o.tau, setup.dt)
        if not o.recovering:
            seen.append((k, q, v, ps, ctrl.e_int.copy()))  # the integral this (10) used
    same_us = np.full(steps, np.nan)  # bare daqp on instant k's QP (NaN: recovery instant)
    for k, q, v, ps, e_int in seen:
        qp, _ = build_qp(
            cfg.scheme,
            model.terms(q, v),
            v,
            q,
            ps.r,
            ps.rd,
            ps.rdd,
            e_int,
            np.zeros(model.m),
            cfg.gains,
            cfg.bounds,
            cfg.tau_lower,
            cfg.tau_upper,
        )
        n, m = qp.n, qp.m
        A = np.vstack((qp.J, qp.M))
        bu = np.concatenate((qp.upper, qp.b0, qp.b1))
        bl = np.concatenate((qp.lower, qp.b0, -qp.b2))
        sense = np.zeros(2 * n + m, dtype=np.int32)
        sense[n : n + m] = 5
        H, f = np.eye(n), np.zeros(n)
        t0 = time.perf_counter_ns()
        daqp.solve(H, f, A, bu, bl, sense)
        same_us[k] = (time.perf_counter_ns() - t0) / 1e3

    daqp_med = _stats(rows["exact: daqp"][0])[0]
    print(
        f"{'solver (through rnn_controller.solve)':40s} {'median µs':>10s} {'p99 µs':>9s} "
        f"{'× daqp':>7s} {'iter med':>8s} {'iter max':>8s} {'solved':>7s}"
    )
    for label, (us, iters, nsolved) in rows.items():
        med, p99 = _stats(us)
        print(
            f"{label:40s} {med:10.1f} {p99:9.1f} {med / daqp_med:7.2f} {np.median(iters):8.0f} "
            f"{iters.max():8.0f} {nsolved:7d}"
        )
    print()
    bd = _stats(bare["bare daqp.solve"])[0]
    for label, us in bare.items():
        med, p99 = _stats(us)
        print(
            f"{label:40s} {med:10.1f} {p99:9.1f} {med / bd:7.2f}   ({len(feas)} feasible instances)"
        )
    print()
    med, p99 = _stats(step_us)
    print(
        f"{'whole control instant (Controller.step)':40s} {med:10.1f} {p99:9.1f}   "
        f"(terms + QP + solve + τ; {steps} instants)"
    )
    done = np.isfinite(same_us)
    dmed, dp99 = _stats(same_us[done])
    print(
        f"{'bare daqp.solve on the same instants':40s} {dmed:10.1f} {dp99:9.1f}   "
        f"({int(done.sum())} instants that sent (10)'s solution)"
    )
    smed, sp99 = _stats(step_us[done])
    print(
        f"{'instant / bare daqp (same instants)':40s} {smed / dmed:10.2f} {sp99 / dp99:9.2f}   "
        f"(ratio of the medians and of the p99s)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
