"""The labelled record the controller publishes per instant (msgs_conventions.md,
``/rnn_controller/state``): a std_msgs/Float64MultiArray whose ``layout.dim`` lists
``(label, size)`` fields and whose ``data`` is their concatenation. Plain numpy; the one
implementation of the layout, for the writer (the controller node) and the readers (bags).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["STATE_FIELDS", "state_record", "parse_state_record", "StateRecordError"]

#: Field labels in record order, with their size as a function of (n joints, m task dims).
STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ("stamp_ns", "1"), ("q", "n"), ("qd", "n"), ("qdd", "n"), ("tau", "n"), ("r", "m"), ("r_d", "m"),
    ("e", "m"), ("omega", "m"), ("lam1", "m"), ("lam2", "n"), ("lam3", "n"), ("residual", "1"),
    ("iterations", "1"), ("solve_time_us", "1"), ("status", "1"), ("box_adjusted", "1"),
    ("active_box", "n"), ("active_torque", "n"),
)


class StateRecordError(ValueError):
    """A record whose labels, sizes or data do not fit together."""


def state_record(fields: Mapping[str, ArrayLike]) -> tuple[list[tuple[str, int]], NDArray[np.float64]]:
    """Layout ``[(label, size), …]`` and flat data of a record; every label of STATE_FIELDS required."""
    layout: list[tuple[str, int]] = []
    parts = []
    for label, _kind in STATE_FIELDS:
        if label not in fields:
            raise StateRecordError(f"state record: field {label!r} missing")
        a = np.atleast_1d(np.asarray(fields[label], dtype=np.float64)).reshape(-1)
        layout.append((label, int(a.size)))
        parts.append(a)
    return layout, np.concatenate(parts)


def parse_state_record(layout: Sequence[tuple[str, int]], data: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Fields of a record by label (unknown labels kept, so new fields may be appended)."""
    d = np.asarray(data, dtype=np.float64).reshape(-1)
    total = sum(int(s) for _l, s in layout)
    if total != d.size:
        raise StateRecordError(f"state record: layout sizes add up to {total}, data has {d.size} values")
    out: dict[str, NDArray[np.float64]] = {}
    i = 0
    for label, size in layout:
        out[label] = d[i:i + int(size)]
        i += int(size)
    missing = [lbl for lbl, _k in STATE_FIELDS if lbl not in out]
    if missing:
        raise StateRecordError(f"state record: fields {missing} missing")
    return out
