"""Synthetic run bags for the analysis tests: a TimeSeries → state records + config in a bag.

Messages are serialized with rosbags' typestore (independent of ros2_runtime) and written
with the recorder's core, as the controller node + recorder would leave them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from bag_recorder import CONVENTION_TOPICS, BagRecorder
from experiments.bag import config_json, state_record
from experiments.timeseries import TimeSeries

TS = get_typestore(Stores.ROS2_JAZZY)
F64 = TS.types["std_msgs/msg/Float64MultiArray"]
LAYOUT = TS.types["std_msgs/msg/MultiArrayLayout"]
DIM = TS.types["std_msgs/msg/MultiArrayDimension"]
STRING = TS.types["std_msgs/msg/String"]


def synthetic_run(n_rows: int = 50, n: int = 3, m: int = 2, seed: int = 7) -> TimeSeries:
    """A seeded random run with stamps on an integer-ns grid (dt = 1 ms, start at 2 s)."""
    rng = np.random.default_rng(seed)
    stamps = 2_000_000_000 + 1_000_000 * np.arange(n_rows, dtype=np.int64)
    lim = {k: ([-1.0] * n if k.endswith("lower") else [1.0] * n) for k in (
        "position_lower", "position_upper", "velocity_lower", "velocity_upper",
        "acceleration_lower", "acceleration_upper", "torque_lower", "torque_upper")}  # fmt: skip
    meta = {"scenario": "synthetic", "scheme": "rnn", "robot": "planar3", "dt": 1e-3,
            "transient_s": 0.01, "joint_names": [f"j{i}" for i in range(n)],
            "solver": {"name": "rnn", "mode": "fixed"}, "limits": lim}  # fmt: skip
    return TimeSeries(
        t=stamps.astype(np.float64) * 1e-9,
        q=rng.normal(size=(n_rows, n)), qd=rng.normal(size=(n_rows, n)),
        qdd=rng.normal(size=(n_rows, n)), tau=rng.normal(size=(n_rows, n)),
        r=rng.normal(size=(n_rows, m)), r_d=rng.normal(size=(n_rows, m)),
        omega=rng.normal(size=(n_rows, m)), lam1=rng.normal(size=(n_rows, m)),
        lam2=rng.random(size=(n_rows, n)), lam3=rng.random(size=(n_rows, n)),
        status=rng.integers(0, 3, size=n_rows).astype(np.int8),
        iterations=rng.integers(1, 200, size=n_rows).astype(np.int32),
        residual=10.0 ** rng.uniform(-12, -3, size=n_rows),
        solve_time_us=rng.uniform(5, 80, size=n_rows), meta=meta,
    )  # fmt: skip


def record_fields(ts: TimeSeries, k: int) -> dict[str, Any]:
    """Row k of ``ts`` as the controller would put it into a state record."""
    n = ts.n_joints
    return {
        "stamp_ns": round(float(ts.t[k]) * 1e9), "q": ts.q[k], "qd": ts.qd[k], "qdd": ts.qdd[k],
        "tau": ts.tau[k], "r": ts.r[k], "r_d": ts.r_d[k], "e": ts.r[k] - ts.r_d[k],
        "omega": ts.omega[k], "lam1": ts.lam1[k], "lam2": ts.lam2[k], "lam3": ts.lam3[k],
        "residual": ts.residual[k], "iterations": int(ts.iterations[k]),
        "solve_time_us": ts.solve_time_us[k], "status": int(ts.status[k]), "box_adjusted": 0,
        "active_box": np.zeros(n), "active_torque": np.zeros(n),
    }  # fmt: skip


def state_message_cdr(labels_sizes: list[tuple[str, int]], data: np.ndarray) -> bytes:
    msg = F64(
        layout=LAYOUT(
            dim=[DIM(label=lab, size=s, stride=s) for lab, s in labels_sizes], data_offset=0
        ),
        data=np.asarray(data, dtype=np.float64),
    )
    return bytes(TS.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


def write_run_bag(
    path: Path,
    ts: TimeSeries,
    *,
    order: list[int] | None = None,
    extra_rows: list[int] = (),  # type: ignore[assignment]
    config: bool = True,
    state: bool = True,
) -> Path:
    """Write ``ts`` as a recorder bag: config first, then one record per row in ``order``
    (default 0…N−1) followed by repeats of ``extra_rows``; receive times increase by 1 µs."""
    topics = {"/rnn_controller/state": CONVENTION_TOPICS["/rnn_controller/state"],
              "/rnn_controller/config": CONVENTION_TOPICS["/rnn_controller/config"],
              "/joint_states": CONVENTION_TOPICS["/joint_states"]}  # fmt: skip
    t_ns = 5_000_000_000
    with BagRecorder(path, topics, split_duration=None) as rec:
        if config:
            text = config_json(ts.meta)
            rec.write(
                "/rnn_controller/config",
                bytes(TS.serialize_cdr(STRING(data=text), "std_msgs/msg/String")),
                t_ns,
            )
        if state:
            for k in [*(range(len(ts)) if order is None else order), *extra_rows]:
                t_ns += 1000
                rec.write(
                    "/rnn_controller/state",
                    state_message_cdr(*state_record(record_fields(ts, k))),
                    t_ns,
                )
    return path
