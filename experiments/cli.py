"""``rnn-sim SCENARIO.yaml --out DIR``: run a scenario in-process and write its report.

Writes ``DIR/metrics.json`` (keys: :data:`experiments.metrics.METRIC_KEYS`),
``DIR/timeseries.npz`` (:class:`experiments.timeseries.TimeSeries`) and the PNG figures of
:func:`experiments.figures.plot_run`. Exit codes: 0 done, 2 bad scenario or arguments.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["format_timing", "main", "report"]


def report(ts, out: Path, *, figures: bool = True) -> dict:
    """Write metrics.json, timeseries.npz and figures of a run into ``out``; return the metrics."""
    from .figures import plot_run
    from .metrics import compute_metrics, write_metrics

    out.mkdir(parents=True, exist_ok=True)
    metrics = compute_metrics(ts)
    write_metrics(metrics, out / "metrics.json")
    ts.save(out / "timeseries.npz")
    if figures:
        plot_run(ts, out)
    return metrics


def format_metrics(m: dict) -> str:
    """A short human-readable table of the main metrics."""
    v = m["max_violation"]
    s = m["solver"]
    rows = [
        ("scenario", m["scenario"]),
        ("scheme", m["scheme"]),
        ("duration / steps", f"{m['duration_s']:.3f} s / {m['steps']}"),
        (f"tracking error max (t ≥ {m['transient_s']:g} s)", f"{m['tracking_error_max']:.3e} m"),
        (
            "tracking error rms / final",
            f"{m['tracking_error_rms']:.3e} / {m['tracking_error_final']:.3e} m",
        ),
        ("peak |θ̇| [rad/s]", " ".join(f"{x:.3g}" for x in m["peak_abs_velocity"])),
        ("peak |θ̈| [rad/s²]", " ".join(f"{x:.3g}" for x in m["peak_abs_acceleration"])),
        ("peak |θ̈| actual [rad/s²]", " ".join(f"{x:.3g}" for x in m["peak_actual_acceleration"])),
        ("peak |τ| [Nm]", " ".join(f"{x:.3g}" for x in m["peak_abs_torque"])),
        (
            "max violation θ/θ̇/θ̈/τ",
            f"{v['position']:.2e} / {v['velocity']:.2e} / "
            f"{v['acceleration']:.2e} / {v['torque']:.2e}",
        ),
        ("max violation θ̈ actual", f"{v['actual_acceleration']:.2e}"),
        ("infeasible steps", str(m["infeasible_steps"])),
        (
            "solver",
            f"{s['name']} ({s['mode']}): iterations median {s['iterations_median']:g}, "
            f"max {s['iterations_max']}; residual max {s['residual_max']:.1e}; "
            f"solve {s['solve_time_us_median']:.1f} µs median, {s['solve_time_us_p99']:.1f} µs p99",
        ),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{w}}  {val}" for k, val in rows)


def format_timing(timing: dict[str, float], steps: int, cpu: float, dt: float) -> str:
    """The loop's time split of :func:`experiments.sim.run` as µs per simulated step of ``dt``
    [s], and the CPU time [s] the process used over the run: on a machine shared with other
    jobs the wall figures include their share, the CPU time (and the speed it alone allows,
    simulated time / CPU time) does not."""
    per = {k: v / max(steps, 1) * 1e6 for k, v in timing.items()}
    rest = per["total"] - sum(per[k] for k in ("controller", "plant", "reference", "record"))
    cpu_step = cpu / max(steps, 1) * 1e6
    return (
        f"  time per step [µs]: controller {per['controller']:.1f}, plant {per['plant']:.1f}, "
        f"path + ω {per['reference']:.1f}, recording {per['record']:.1f}, loop {rest:.1f}; "
        f"total {per['total']:.1f} wall, {cpu_step:.1f} CPU "
        f"(CPU-bound speed {dt * 1e6 / max(cpu_step, 1e-9):.1f}×)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rnn-sim", description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", help="scenario YAML (ROS 2 parameter file)")
    parser.add_argument("--out", required=True, help="output directory (created)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated time [s] instead of the scenario's duration",
    )
    parser.add_argument(
        "--timing",
        action="store_true",
        help="also print where the run's time went, per simulated step (controller, plant, "
        "path and disturbance, recording, the loop itself) and the CPU time",
    )
    args = parser.parse_args(argv)

    from rnn_controller.errors import ControllerError
    from robot_model import RobotModelError

    from .scenario import load_scenario
    from .sim import build_setup, run
    from .timeseries import ExperimentError

    try:
        sc = load_scenario(args.scenario)
        if args.duration is not None:
            if not (args.duration > 0 and args.duration < float("inf")):
                raise ValueError(f"--duration must be a positive number of seconds, got "
                                 f"{args.duration:g}")  # fmt: skip
            sc = type(sc)(sc.file, {**sc.common, "duration": args.duration}, sc.sections)
        setup = build_setup(sc)
    except (ExperimentError, RobotModelError, ControllerError, ValueError) as exc:
        print(f"rnn-sim: error: {exc}", file=sys.stderr)
        return 2
    timing: dict[str, float] | None = {} if args.timing else None
    t0 = time.monotonic()
    cpu0 = time.process_time()
    progress = None if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    if progress:
        progress(
            f"[rnn-sim] {sc.name}: {setup.steps} steps of {setup.dt * 1e3:g} ms "
            f"({sc.duration:g} s), robot {setup.model.urdf_path.stem}, "
            f"scheme {setup.controller.config.scheme}"
        )
    ts = run(setup, progress=progress, timing=timing)
    wall = time.monotonic() - t0
    cpu = time.process_time() - cpu0
    out = Path(args.out)
    metrics = report(ts, out, figures=not args.no_figures)
    print(format_metrics(metrics))
    if timing is not None:
        print(format_timing(timing, setup.steps, cpu, setup.dt))
    print(
        f"  run time {wall:.1f} s ({sc.duration / max(wall, 1e-9):.2f}x real time); "
        f"written to {out}/ "
        f"(metrics.json, timeseries.npz{', *.png' if not args.no_figures else ''})"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
