"""benchmarks/excursions.py: the posture drift per period and the excursions off the path, on
a time series whose answers are known (the README's drift and excursion figures come from it)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("excursions", ROOT / "benchmarks" / "excursions.py")
assert _spec is not None and _spec.loader is not None
ex = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ex)


def test_drift_and_excursions_of_a_known_series(tmp_path: Path, capsys) -> None:
    t = np.arange(0, 60.0, 0.001)
    q = np.zeros((t.size, 2))
    q[:, 0] = 0.01 * t  # drifts 0.1 rad per 10 s period
    e = np.full(t.size, 1e-4)
    e[(t > 20) & (t < 22)] = 0.3  # one excursion ...
    e[(t > 22.5) & (t < 23)] = 0.02  # ... joined with this one (less than 1 s apart)
    e[(t > 40) & (t < 40.1)] = 0.05  # a second one
    e[(t > 2) & (t < 3)] = 0.9  # inside the transient: not counted
    status = np.where(e > 0.1, 2, 0).astype(np.int8)
    r_d = np.zeros((t.size, 3))
    r = np.column_stack([e, np.zeros(t.size), np.zeros(t.size)])
    np.savez(
        tmp_path / "timeseries.npz", t=t, q=q, r=r, r_d=r_d, status=status,
        meta=json.dumps({"transient_s": 5.0}),
    )  # fmt: skip
    d = ex.drift(t, q, 10.0)
    assert len(d) == 4 and np.allclose(d, 0.1, atol=1e-6)
    got = ex.excursions(t, e, status, 5.0, 0.01)
    assert [(round(a, 1), round(b, 1), m) for a, b, m, _ in got] == [
        (20.0, 23.0, 0.3), (40.0, 40.1, 0.05)
    ]  # fmt: skip
    assert got[0][3] == np.sum((t > 20) & (t < 22)) and got[1][3] == 0
    assert ex.main([str(tmp_path), "--period", "10"]) == 0
    out = capsys.readouterr().out
    assert "excursions above 0.01 m: 2" in out and "0.1–0.1 rad" in out
    assert ex.main([str(tmp_path / "missing")]) == 2
