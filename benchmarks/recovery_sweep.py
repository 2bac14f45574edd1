"""Recovery from far-off starts: a seeded sweep, printed as the README's table.

    .venv/bin/python benchmarks/recovery_sweep.py --runs 20 --outside 5 --duration 30 \
        [--param null_space_rate=1.0]

Per robot (PUMA butterfly, planar circle): ``--runs`` starts uniform inside the angle and
velocity limits plus ``--outside`` starts with one joint beyond an angle limit, each run in
process for ``--duration`` s of simulated time. Columns: runs, time until every joint is
inside [θ⁻, θ⁺] for good (p50 / max), time until ‖e‖ < 1 mm (first, p50 / max; and for
good, max), runs that did not get there, the largest commanded θ̈ beyond its box (over all
instants / over those where some θ̈ inside the box had its torque inside [τ⁻, τ⁺]), the
instants where none had (no command can respect both), and τ (before the clip) beyond
[τ⁻, τ⁺].
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from experiments.recovery import REPORTED_START, random_starts, run_from  # noqa: E402

SCENARIOS = {
    "puma": ROOT / "scenarios" / "puma_butterfly.yaml",
    "planar": ROOT / "scenarios" / "planar_circle.yaml",
}


def _one(job: tuple) -> tuple:
    robot, q0, v0, duration, params = job
    return robot, run_from(SCENARIOS[robot], q0, v0, duration, params=params)


def _param(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` (VALUE read as YAML, as a scenario file would have it)."""
    import yaml

    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    from rnn_controller.config import PARAMETERS

    if name not in PARAMETERS:
        raise argparse.ArgumentTypeError(
            f"unknown controller parameter {name!r}; known: {', '.join(sorted(PARAMETERS))}"
        )
    return name, yaml.safe_load(value)


def _p(x: list[float], q: float) -> str:
    a = np.asarray(x)
    v = (
        float(np.percentile(a, q))
        if np.all(np.isfinite(a))
        else (float("inf") if q == 100 else float(np.percentile(a, q)))
    )
    return "∞" if not np.isfinite(v) else f"{v:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20, help="starts inside the limits per robot")
    ap.add_argument("--outside", type=int, default=5, help="starts beyond an angle limit per robot")
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per run [s]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1, help="runs in parallel")
    ap.add_argument("--robots", default="puma,planar")
    ap.add_argument(
        "--planar-speed",
        type=float,
        default=0.1,
        help="planar starts: velocities uniform in this fraction of θ̇± (see README)",
    )
    ap.add_argument(
        "--param",
        type=_param,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a controller parameter over the scenario's, e.g. null_space_rate=1.0 (repeatable)",
    )
    a = ap.parse_args(argv)
    params = dict(a.param)
    if params:
        print("controller parameters over the scenarios': " + ", ".join(
            f"{k} = {v}" for k, v in params.items()))  # fmt: skip
    jobs = []
    for robot in a.robots.split(","):
        if robot not in SCENARIOS:
            print(
                f"recovery_sweep: unknown robot {robot!r}; known: {', '.join(SCENARIOS)}",
                file=sys.stderr,
            )
            return 2
        if robot == "puma":
            v_fast = np.zeros(6)
            v_fast[1] = 5.08
            jobs += [
                (robot, np.array(REPORTED_START), np.zeros(6), a.duration, params),
                (robot, np.array(REPORTED_START), v_fast, a.duration, params),
            ]
        speed = a.planar_speed if robot == "planar" else 1.0
        starts = random_starts(SCENARIOS[robot], a.runs, a.seed, outside=a.outside, speed=speed)
        jobs += [(robot, q, v, a.duration, params) for q, v in starts]
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        results = list(pool.map(_one, jobs))
    print(
        "| robot | runs | inside limits p50 / max [s] | on path (< 1 mm) p50 / max [s] "
        "| on path for good, max [s] | not on path at the end "
        "| θ̈ beyond box [rad/s²]: all / where box and τ limits meet "
        "| instants where they do not | τ beyond limits [Nm] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for robot in a.robots.split(","):
        rs = [r for name, r in results if name == robot]
        ti = [r.time_inside for r in rs]
        tp = [r.time_on_path for r in rs]
        tg = [r.time_on_path_for_good for r in rs]
        miss = sum(not np.isfinite(x) for x in tg)
        print(
            f"| {robot} | {len(rs)} | {_p(ti, 50)} / {_p(ti, 100)} "
            f"| {_p(tp, 50)} / {_p(tp, 100)} "
            f"| {_p(tg, 100)} | {miss} | {max(r.acceleration_excess for r in rs):.1e} / "
            f"{max(r.acceleration_excess_possible for r in rs):.1e} "
            f"| {sum(r.impossible_instants for r in rs)} "
            f"| {max(r.torque_excess for r in rs):.1e} |"
        )
    for name, r in results:
        if not (np.isfinite(r.time_inside) and np.isfinite(r.time_on_path_for_good)):
            print(
                f"not recovered ({name}): q0 = {np.round(r.q0, 4).tolist()}, "
                f"v0 = {np.round(r.v0, 4).tolist()}, final ‖e‖ = {r.final_error:.2e} m",
                file=sys.stderr,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
