"""QP instances of a real run, for replay by tests and benchmarks.

:func:`record_instances` runs a scenario in-process and keeps the QP (10) of every k-th
control instant as :class:`rnn_controller.QP10` values, together with the state it came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rnn_controller.controller import Reference
from rnn_controller.qp import QP10
from rnn_controller.scheme import build_qp

from .scenario import load_scenario
from .sim import build_setup, step_ns

__all__ = ["RecordedInstant", "record_instances"]


@dataclass(frozen=True)
class RecordedInstant:
    t: float
    q: np.ndarray
    v: np.ndarray
    qp: QP10


def record_instances(
    scenario_file, *, duration: float | None = None, every: int = 1
) -> list[RecordedInstant]:
    """Run ``scenario_file`` (for ``duration`` s, default the scenario's) and keep every
    ``every``-th QP."""
    setup = build_setup(load_scenario(scenario_file))
    ctrl, plant, model = setup.controller, setup.plant, setup.model
    cfg = ctrl.config
    steps = setup.steps if duration is None else int(round(duration / setup.dt))
    out: list[RecordedInstant] = []
    for k in range(steps):
        t = (k * step_ns(setup.dt)) * 1e-9
        ps = setup.path(t)
        w = setup.disturbance(t)
        q, v = plant.q.copy(), plant.v.copy()
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), w)
        if k % every == 0 and cfg.scheme != "scheme11":
            # Rebuild the instant's QP with the integral the controller used for it.
            terms = model.terms(q, v)
            qp, _ = build_qp(
                cfg.scheme,
                terms,
                v,
                q,
                ps.r,
                ps.rd,
                ps.rdd,
                ctrl.e_int,
                w if cfg.omega_placement == "b0" else np.zeros(model.m),
                cfg.gains,
                cfg.bounds,
                cfg.tau_lower,
                cfg.tau_upper,
            )
            out.append(RecordedInstant(t, q, v, qp))
        plant.step(o.tau, setup.dt, w if setup.omega_on_plant else None)
    return out
