"""``rnn-analyze BAG --out DIR [--transient S] [--mode auto|lockstep|realtime]``: the report
of a run recorded in a bag.

Reads the run with :func:`experiments.bag.read_bag_run` and writes, with the same code as
``rnn-sim`` (:func:`experiments.cli.report`), ``DIR/metrics.json``, ``DIR/timeseries.npz``
and the figures; prints the metrics table. A real-time run (the config's ``lockstep:
false``, or ``--mode realtime``) adds the ``realtime`` block to metrics.json
(:func:`experiments.realtime.realtime_facts`) and ``DIR/timing.png``; a bag whose recorder
was restarted or counted messages lost (``recording.missing_messages``, also one warning line
on stderr), or a lock-step run with control instants missing from the bag, adds the
``recording`` block. A lock-step run's metrics.json has exactly rnn-sim's keys otherwise.
Exit codes: 0 done, 2 missing/unreadable bag or bad arguments (one error line on stderr).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rnn-analyze", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", help="rosbag2 bag directory (as written by rnn-record)")
    parser.add_argument("--out", required=True, help="output directory (created)")
    parser.add_argument(
        "--transient", type=float, default=None,
        help="transient excluded from the tracking-error metrics [s] (default: the run's)",
    )  # fmt: skip
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument(
        "--namespace", default="",
        help="the suite ran under this namespace (run_scenario.sh --namespace): its topics",
    )  # fmt: skip
    parser.add_argument(
        "--mode", choices=("auto", "lockstep", "realtime"), default="auto",
        help="how the run was made (default: the config's 'lockstep'; absent: lock-step)",
    )  # fmt: skip
    opts = parser.parse_args(None if argv is None else list(argv))

    from .bag import read_bag_run
    from .cli import format_metrics, report
    from .metrics import write_metrics
    from .timeseries import ExperimentError

    if opts.transient is not None and not (math.isfinite(opts.transient) and opts.transient >= 0):
        sys.stderr.write(f"rnn-analyze: error: --transient must be ≥ 0 s, got {opts.transient}\n")
        return 2
    try:
        run = read_bag_run(opts.bag, mode=opts.mode, namespace=opts.namespace)
    except ExperimentError as exc:
        sys.stderr.write(f"rnn-analyze: error: {exc}\n")
        return 2
    ts = run.ts
    if opts.transient is not None:
        ts.meta["transient_s"] = opts.transient
    out = Path(opts.out)
    metrics = report(ts, out, figures=not opts.no_figures)
    rec = dict(run.recording)
    missing = _missing_messages(Path(opts.bag))
    if missing is not None:
        rec["missing_messages"] = missing
    lost = sum((missing or {}).values())
    if rec["restarts"] or rec["missing_instants"] or lost:
        metrics["recording"] = rec
    if run.realtime is not None:
        metrics["realtime"] = run.realtime
    if "recording" in metrics or "realtime" in metrics:
        write_metrics(metrics, out / "metrics.json")
    if run.realtime is not None and not opts.no_figures:
        from .realtime import plot_timing

        plot_timing(out, run.state_stamps_ns, float(ts.meta.get("dt") or 0.0), run.realtime,
                    command_times_ns=run.command_times_ns,
                    title=str(ts.meta.get("scenario", "")))  # fmt: skip
    sys.stdout.write(f"{opts.bag}: {len(ts)} control instants ({run.mode})\n")
    sys.stdout.write(format_metrics(metrics) + "\n")
    if run.realtime is not None:
        sys.stdout.write(_format_realtime(run.realtime) + "\n")
    if "recording" in metrics:
        sys.stdout.write(
            f"  recording: {rec['restarts']} recorder restart(s), {rec['recovered_messages']} "
            f"messages recovered from cut files"
            + ("" if rec["missing_instants"] is None
               else f", {rec['missing_instants']} control instants missing from the bag")
            + "\n"
        )  # fmt: skip
    if lost:
        detail = ", ".join(f"{t}: {n}" for t, n in sorted((missing or {}).items()) if n)
        sys.stderr.write(
            f"rnn-analyze: warning: the bag misses {lost} messages the recorder counted as lost "
            f"({detail}); recording.missing_messages in metrics.json\n"
        )
    return 0


def _missing_messages(bag: Path) -> dict[str, int] | None:
    """The recorder's count of messages missing per stamped topic (metadata.yaml's
    ``custom_data`` ``bag_recorder.missing_messages``); None for a bag without it."""
    import json

    import yaml

    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
        text = info["rosbag2_bagfile_information"]["custom_data"]["bag_recorder.missing_messages"]
        return {str(t): int(n) for t, n in json.loads(text).items()}
    except (OSError, KeyError, TypeError, ValueError, AttributeError, yaml.YAMLError):
        return None


def _format_realtime(r: dict) -> str:
    """The real-time facts as two lines of the metrics table."""
    line = (
        f"  real-time: {r['control_ticks']} ticks on {r['states_acted_on']} states, "
        f"{r['ticks_without_fresh_state']} ticks without a fresh state "
        f"({r['repeated_stamps']} repeated stamps, up to {r['max_ticks_per_state']} ticks), "
        f"{r['late_state_gaps']} state gaps > 1.5 dt (max {r['state_gap_max_s'] * 1e3:.1f} ms)"
    )
    extra = []
    if r["dropped_samples"] is not None:
        extra.append(f"{r['dropped_samples']} joint states never acted on")
    if r["safe_commands"] is not None:
        extra.append(f"{r['safe_commands']} safe commands, command gap max "
                     f"{r['command_gaps_max_s'] * 1e3:.1f} ms")  # fmt: skip
    if r["late_periods"] is not None:
        extra.append(f"controller: {r['late_periods']} of {r['periods']} periods late")
    return line + ("\n  real-time: " + "; ".join(extra) if extra else "")


if __name__ == "__main__":
    sys.exit(main())
