"""The labelled record the controller publishes per instant (msgs_conventions.md,
``/rnn_controller/state``): a std_msgs/Float64MultiArray whose ``layout.dim`` lists the fields
in order, each as ``{label, size, stride=size}`` with ``data_offset = 0``, and whose ``data`` is
their concatenation. Readers look fields up by label, so fields appended later do not break them.

Plain numpy: the one implementation of the layout, for the writer (the controller node) and the
readers (:mod:`experiments.bag`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["STATE_FIELDS", "StatePacker", "StateRecordError", "parse_state_record", "state_record"]

FloatArray = npt.NDArray[np.float64]

STATE_FIELDS: tuple[str, ...] = (
    "stamp_ns",
    "q",
    "qd",
    "qdd",
    "tau",
    "r",
    "r_d",
    "e",
    "omega",
    "lam1",
    "lam2",
    "lam3",
    "residual",
    "iterations",
    "solve_time_us",
    "status",
    "box_adjusted",
    "active_box",
    "active_torque",
)
"""Labels of the state record, in the order of msgs_conventions.md."""

# label → width kind: "1" scalar, "n" joints, "m" task dimensions.
_STATE_KIND: dict[str, str] = {
    "stamp_ns": "1",
    "q": "n",
    "qd": "n",
    "qdd": "n",
    "tau": "n",
    "r": "m",
    "r_d": "m",
    "e": "m",
    "omega": "m",
    "lam1": "m",
    "lam2": "n",
    "lam3": "n",
    "residual": "1",
    "iterations": "1",
    "solve_time_us": "1",
    "status": "1",
    "box_adjusted": "1",
    "active_box": "n",
    "active_torque": "n",
}

# stamp_ns travels as a float64: integers above 2**53 ns (≈ 104 days) are no longer exact.
_MAX_EXACT_NS = 2**53


class StateRecordError(ValueError):
    """A state record (or its fields) that does not follow the conventions' layout."""


def state_record(fields: Mapping[str, Any]) -> tuple[list[tuple[str, int]], FloatArray]:
    """Build one labelled ``/rnn_controller/state`` record.

    Args:
        fields: Every label of :data:`STATE_FIELDS` (scalars as numbers or 1-element
            arrays; ``stamp_ns`` an integer number of ns, |stamp_ns| ≤ 2**53), plus any
            extra labels, which are appended after the conventions' fields in the mapping's
            order. Units as in msgs_conventions.md.

    Returns:
        ``(labels_sizes, data)``: the ``(label, size)`` pairs for ``layout.dim`` (stride =
        size) and the flat float64 ``data`` of length ``sum(size)``.

    Raises:
        StateRecordError: A conventions field is missing, a size disagrees with n (from
            ``q``) or m (from ``r``), a scalar has more than one element, or ``stamp_ns``
            is not an exactly representable integer.
    """
    missing = [name for name in STATE_FIELDS if name not in fields]
    if missing:
        msg = f"state_record: missing fields {missing}; required: {list(STATE_FIELDS)}"
        raise StateRecordError(msg)
    stamp = fields["stamp_ns"]
    stamp_arr = np.asarray(stamp).reshape(-1)
    if stamp_arr.size != 1:
        msg = f"state_record: stamp_ns must be one number, got {stamp_arr.size} values"
        raise StateRecordError(msg)
    stamp_val = stamp_arr[0]
    if isinstance(stamp_val, (float, np.floating)) and not float(stamp_val).is_integer():
        msg = f"state_record: stamp_ns must be an integer number of ns, got {stamp_val!r}"
        raise StateRecordError(msg)
    if abs(int(stamp_val)) > _MAX_EXACT_NS:
        msg = f"state_record: stamp_ns {int(stamp_val)} is not exact as a float64 (> 2**53)"
        raise StateRecordError(msg)

    arrays: dict[str, FloatArray] = {
        name: np.asarray(value, dtype=np.float64).reshape(-1) for name, value in fields.items()
    }
    widths = {"1": 1, "n": arrays["q"].size, "m": arrays["r"].size}
    for name in STATE_FIELDS:
        expected = widths[_STATE_KIND[name]]
        if arrays[name].size != expected:
            kind = _STATE_KIND[name]
            what = "a scalar" if kind == "1" else f"{kind} = {expected} values"
            msg = f"state_record: {name} must be {what}, got {arrays[name].size}"
            raise StateRecordError(msg)
    order = list(STATE_FIELDS) + [name for name in fields if name not in _STATE_KIND]
    labels_sizes = [(name, int(arrays[name].size)) for name in order]
    data = np.concatenate([arrays[name] for name in order])
    return labels_sizes, data


def parse_state_record(
    labels_sizes: Iterable[tuple[str, int]], data: Sequence[float] | npt.ArrayLike
) -> dict[str, FloatArray]:
    """Split a labelled record into its fields, by label.

    Args:
        labels_sizes: ``(label, size)`` for each ``layout.dim`` entry, in order.
        data: The record's flat ``data`` (``data_offset`` = 0).

    Returns:
        label → 1-D float64 array of that field (size-1 fields have shape (1,)), in record
        order. Unknown labels are kept; callers pick what they need.

    Raises:
        StateRecordError: A label repeats, a size is negative, or the sizes do not add up
            to ``len(data)``.
    """
    flat = np.asarray(data, dtype=np.float64).reshape(-1)
    out: dict[str, FloatArray] = {}
    offset = 0
    for label, size in labels_sizes:
        if label in out:
            msg = f"parse_state_record: label {label!r} appears twice"
            raise StateRecordError(msg)
        if size < 0:
            msg = f"parse_state_record: label {label!r} has negative size {size}"
            raise StateRecordError(msg)
        out[label] = flat[offset : offset + size].copy()
        offset += size
    if offset != flat.size:
        msg = (
            f"parse_state_record: the dims' sizes add up to {offset}, "
            f"but data has {flat.size} values"
        )
        raise StateRecordError(msg)
    return out


_SCALARS = (float, int, bool, np.float64)


class StatePacker:
    """The hot-path twin of :func:`state_record` for a fixed (n, m): the layout is computed once
    and each record is written into preallocated slices (a wrong-size field still raises)."""

    def __init__(self, n: int, m: int) -> None:
        sizes = {"1": 1, "n": int(n), "m": int(m)}
        self.layout: list[tuple[str, int]] = [
            (label, sizes[_STATE_KIND[label]]) for label in STATE_FIELDS
        ]
        self.slices: dict[str, slice] = {}
        i = 0
        for label, size in self.layout:
            self.slices[label] = slice(i, i + size)
            i += size
        self.size = i
        # (label, slice, size, index of a one-value field or -1)
        self._fields = [
            (label, self.slices[label], size, self.slices[label].start if size == 1 else -1)
            for label, size in self.layout
        ]

    def pack(self, fields: Mapping[str, Any]) -> FloatArray:
        """A new flat record (the caller may keep it) from every field of STATE_FIELDS."""
        out = np.empty(self.size)
        for label, sl, size, at in self._fields:
            value = fields[label]
            if at >= 0 and type(value) in _SCALARS:  # the hot path's scalars
                out[at] = value
                continue
            if type(value) is not np.ndarray or value.shape != (size,):
                value = np.asarray(value, dtype=np.float64).reshape(-1)
                if value.size != size:  # no silent broadcast of a scalar
                    raise StateRecordError(
                        f"state record field {label!r}: expected {size} value(s), got {value.size}"
                    )
            out[sl] = value
        return out
