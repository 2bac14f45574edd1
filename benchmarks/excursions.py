#!/usr/bin/env python3
"""Where a run left its path, and how far its redundant joints drift per period of the path.

    .venv/bin/python benchmarks/excursions.py DIR [DIR ...] [--period 12.566] [--above 0.01]

Each DIR is an output folder of ``rnn-sim``, ``run_scenario.sh`` or ``benchmarks/soak.py``
(its ``timeseries.npz``). Printed per run:

- the posture drift ‖θ(t + P) − θ(t)‖ [rad] at t = P, 2P, ... (the first ten periods; P =
  ``--period``, default 4π s, the butterfly's): near 0 when the joints repeat with the path,
  large when the self-motion wanders (README, "Posture term");
- every excursion after the transient (the run's ``transient_s``, default 5 s): a stretch where
  ‖e‖ > ``--above`` [m] (default 1 cm; stretches less than 1 s apart are one excursion), with
  its start, end, largest ‖e‖ and the infeasible instants in it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np


def drift(t: np.ndarray, q: np.ndarray, period: float, count: int = 10) -> list[float]:
    at = [int(np.searchsorted(t, k * period)) for k in range(1, count + 2)]
    at = [i for i in at if i < t.size]
    return [float(np.linalg.norm(q[b] - q[a])) for a, b in zip(at, at[1:])]


def excursions(
    t: np.ndarray, e: np.ndarray, status: np.ndarray, after: float, above: float
) -> list[tuple[float, float, float, int]]:
    big = np.flatnonzero((e > above) & (t > after))
    if big.size == 0:
        return []
    cut = np.flatnonzero(np.diff(t[big]) > 1.0)
    starts, ends = np.r_[big[0], big[cut + 1]], np.r_[big[cut], big[-1]]
    return [
        (float(t[a]), float(t[b]), float(e[a : b + 1].max()), int((status[a : b + 1] == 2).sum()))
        for a, b in zip(starts, ends)
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="output folders holding timeseries.npz")
    ap.add_argument("--period", type=float, default=4 * math.pi, help="path period P [s]")
    ap.add_argument("--above", type=float, default=0.01, help="excursion threshold [m]")
    a = ap.parse_args(argv)
    for d in a.dirs:
        f = Path(d) / "timeseries.npz"
        if not f.is_file():
            print(f"excursions: no {f}", file=sys.stderr)
            return 2
        ts = np.load(f)
        t, q, status = ts["t"], ts["q"], ts["status"]
        e = np.linalg.norm(ts["r"] - ts["r_d"], axis=1)
        meta = json.loads(str(ts["meta"])) if "meta" in ts else {}
        after = float(meta.get("transient_s", 5.0))
        dr = drift(t, q, a.period)
        ex = excursions(t, e, status, after, a.above)
        print(f"{d}: {t[-1] - t[0]:.1f} s, ‖e‖ max after {after:g} s {e[t > after].max():.3g} m")
        if dr:
            print(
                f"  posture drift per {a.period:.4g} s period (first {len(dr)}): "
                f"{min(dr):.2g}–{max(dr):.2g} rad"
            )
        print(f"  excursions above {a.above:g} m: {len(ex)}")
        for s, end, peak, inf in ex:
            print(f"    {s:8.2f} – {end:8.2f} s   max {peak:.3f} m   {inf} infeasible instants")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
