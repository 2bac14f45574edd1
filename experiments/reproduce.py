"""``rnn-reproduce [--out DIR] [--jobs N] [PATTERN ...]``: run every scenario in-process.

Each scenario's report goes to ``DIR/<scenario>/`` (as ``rnn-sim`` writes it); the summary of
all runs to ``DIR/summary.md`` (the README's table) and ``DIR/summary.json``, and comparison
figures (scheme (10) vs (22), (10) vs (11)) to ``DIR/compare/``.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

__all__ = ["main", "summary_table"]

ROOT = Path(__file__).resolve().parent.parent


def _run_one(scenario_file: str, out_dir: str) -> dict:
    from .cli import report
    from .sim import run_scenario

    t0 = time.monotonic()
    ts = run_scenario(scenario_file)
    m = report(ts, Path(out_dir))
    m["wall_s"] = time.monotonic() - t0
    return m


def _fmt(x: float) -> str:
    return f"{x:.2e}"


def summary_table(results: list[dict]) -> str:
    head = (
        "| scenario | scheme | ‖e‖ max (t ≥ 5 s) [m] | ‖e‖ final [m] | peak \\|θ̈\\| [rad/s²] | "
        "peak \\|τ\\| [Nm] | violation θ / θ̇ / θ̈ / τ | infeasible steps | "
        "RNN iterations median/max |"
    )
    sep = "|" + "---|" * 9
    rows = [head, sep]
    for m in sorted(results, key=lambda r: r["scenario"]):
        v = m["max_violation"]
        rows.append(
            f"| {m['scenario']} | {m['scheme']} | {_fmt(m['tracking_error_max'])} | "
            f"{_fmt(m['tracking_error_final'])} | {max(m['peak_abs_acceleration']):.3g} | "
            f"{max(m['peak_abs_torque']):.3g} | {v['position']:.1e} / {v['velocity']:.1e} / "
            f"{v['acceleration']:.1e} / {v['torque']:.1e} | {m['infeasible_steps']} | "
            f"{m['solver']['iterations_median']:g} / {m['solver']['iterations_max']} |"
        )
    return "\n".join(rows) + "\n"


def _compare(out: Path, names: list[str]) -> None:
    from .figures import plot_compare
    from .timeseries import TimeSeries

    have = {n for n in names if (out / n / "timeseries.npz").is_file()}
    pairs = []
    for n in sorted(have):
        if n.endswith("_scheme22") and n[: -len("_scheme22")] in have:
            pairs.append((n[: -len("_scheme22")], n, "scheme (10)", "scheme (22)"))
        if n.endswith("_scheme11") and n[: -len("_scheme11")] in have:
            pairs.append((n[: -len("_scheme11")], n, "scheme (10)", "scheme (11)"))
    for a, b, la, lb in pairs:
        runs = {
            la: TimeSeries.load(out / a / "timeseries.npz"),
            lb: TimeSeries.load(out / b / "timeseries.npz"),
        }
        plot_compare(
            runs, out / "compare" / f"{a}_vs_{b.rsplit('_', 1)[1]}.png", title=f"{a}: {la} vs {lb}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="rnn-reproduce", description=__doc__.split("\n\n")[0])
    ap.add_argument("patterns", nargs="*", default=["*"], help="scenario name patterns (fnmatch)")
    ap.add_argument("--scenarios", default=str(ROOT / "scenarios"), help="folder of scenario files")
    ap.add_argument("--out", default="out/reproduce", help="output folder")
    ap.add_argument("--jobs", type=int, default=2, help="parallel processes")
    args = ap.parse_args(argv)
    files = sorted(
        f
        for f in Path(args.scenarios).glob("*.yaml")
        if any(fnmatch.fnmatch(f.stem, p) for p in args.patterns)
    )
    if not files:
        print(
            f"rnn-reproduce: no scenario matches {args.patterns} in {args.scenarios}",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, t0 = [], time.monotonic()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futs = {pool.submit(_run_one, str(f), str(out / f.stem)): f.stem for f in files}
        for i, fut in enumerate(as_completed(futs), 1):
            name = futs[fut]
            try:
                m = fut.result()
            except Exception as exc:  # report and go on with the others
                print(f"[{i}/{len(files)}] {name}: FAILED: {exc}", file=sys.stderr, flush=True)
                continue
            results.append(m)
            print(
                f"[{i}/{len(files)}] {name}: ‖e‖max {m['tracking_error_max']:.2e} m, "
                f"{m['wall_s']:.1f} s ({time.monotonic() - t0:.0f} s elapsed)",
                file=sys.stderr,
                flush=True,
            )
    (out / "summary.json").write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    (out / "summary.md").write_text(summary_table(results), encoding="utf-8")
    _compare(out, [f.stem for f in files])
    print(summary_table(results))
    return 0 if len(results) == len(files) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
