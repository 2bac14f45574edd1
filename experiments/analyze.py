"""``rnn-analyze BAG --out DIR [--transient S]``: the report of a run recorded in a bag.

Reads the run with :func:`experiments.bag.read_run` and writes, with the same code as
``rnn-sim`` (:func:`experiments.cli.report`), ``DIR/metrics.json``, ``DIR/timeseries.npz``
and the figures; prints the metrics table. Exit codes: 0 done, 2 missing/unreadable bag or
bad arguments (one error line on stderr).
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
    opts = parser.parse_args(None if argv is None else list(argv))

    from .bag import read_run
    from .cli import format_metrics, report
    from .timeseries import ExperimentError

    if opts.transient is not None and not (math.isfinite(opts.transient) and opts.transient >= 0):
        sys.stderr.write(f"rnn-analyze: error: --transient must be ≥ 0 s, got {opts.transient}\n")
        return 2
    try:
        ts = read_run(opts.bag)
    except ExperimentError as exc:
        sys.stderr.write(f"rnn-analyze: error: {exc}\n")
        return 2
    if opts.transient is not None:
        ts.meta["transient_s"] = opts.transient
    metrics = report(ts, Path(opts.out), figures=not opts.no_figures)
    sys.stdout.write(f"{opts.bag}: {len(ts)} control instants\n")
    sys.stdout.write(format_metrics(metrics) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
