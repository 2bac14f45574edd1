"""Recovery from far-off states: one closed-loop run from a given start, and seeded sweeps.

A run is a scenario's closed loop (:mod:`.sim`) with the plant started at (θ0, θ̇0) instead
of the scenario's initial state. Per instant it checks the *commanded* values against the
hard bounds before the controller's final clip of τ: θ̈ against [θ̈⁻, θ̈⁺] and
τ = M θ̈ + c + g against [τ⁻, τ⁺]; and it measures when the joints are back inside
[θ⁻, θ⁺] for good and when the tip reaches the path (‖e‖ < ``on_path``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from plant_sim.plant import Plant
from rnn_controller.controller import Reference

from .scenario import load_scenario
from .sim import build_setup, step_ns

__all__ = ["RecoveryRun", "run_from", "random_starts", "REPORTED_START"]

FloatArray = NDArray[np.float64]

#: The far-off PUMA start of the recovery report (at rest; also run with θ̇2 = 5.08 rad/s).
REPORTED_START = (1.584, -1.484, 3.154, 0.744, -2.529, 0.0005)


@dataclass
class RecoveryRun:
    """What one run from a far-off start did. Times in s from the start, ∞ if never."""

    q0: FloatArray
    v0: FloatArray
    time_inside: float
    """First instant from which every joint stays inside [θ⁻, θ⁺] to the end of the run."""
    time_on_path: float
    """First instant with ‖e‖ < on_path."""
    time_on_path_for_good: float
    """First instant from which ‖e‖ < on_path holds to the end of the run."""
    final_error: float
    """‖e‖ at the last instant [m]."""
    acceleration_excess: float
    """Largest excess of a commanded θ̈ over [θ̈⁻, θ̈⁺] [rad/s²] (0 when inside)."""
    acceleration_excess_possible: float
    """The same over the instants where some θ̈ in [θ̈⁻, θ̈⁺] had its torque in [τ⁻, τ⁺]."""
    impossible_instants: int
    """Instants where none had (the ``pd`` fallback: no command can respect both)."""
    torque_excess: float
    """Largest excess of the commanded τ, before the clip, over [τ⁻, τ⁺] [Nm]."""
    position_excess: float
    """Largest excursion of θ beyond [θ⁻, θ⁺] [rad] (from the start's own overshoot on)."""
    e_int_max: float
    """Largest ‖∫e‖ over the run [m·s]."""
    e_int_on_path_max: float
    """Largest ‖∫e‖ once the tip has reached the path for good [m·s] (0 if never)."""
    recovery_instants: int
    steps: int


def _last_violation_end(bad: NDArray[np.bool_], t: FloatArray) -> float:
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return 0.0
    return float(t[idx[-1] + 1]) if idx[-1] + 1 < t.size else float("inf")


def run_from(
    scenario: str | Path,
    q0,
    v0,
    duration: float,
    *,
    on_path: float = 1e-3,
    params: dict | None = None,
) -> RecoveryRun:
    """Run ``scenario`` for ``duration`` [s] from θ0 = ``q0`` [rad], θ̇0 = ``v0`` [rad/s].

    ``params`` overrides controller parameters (names of ``rnn_controller.config.PARAMETERS``).
    """
    sc = load_scenario(scenario)
    if params:
        sections = dict(sc.sections)
        sections["rnn_controller"] = {**sections.get("rnn_controller", {}), **params}
        sc = type(sc)(sc.file, sc.common, sections)
    setup = build_setup(sc)
    ctrl, model = setup.controller, setup.model
    plant = Plant(setup.plant.model, q0, v0)
    cfg = ctrl.config
    b = cfg.bounds
    dt_ns = step_ns(setup.dt)
    steps = int(round(duration / setup.dt))
    t = np.asarray(np.arange(steps) * dt_ns * 1e-9, dtype=np.float64)
    err = np.empty(steps)
    outside = np.empty(steps, dtype=bool)
    e_int = np.empty(steps)
    acc_x = acc_possible = tau_x = pos_x = 0.0
    rec = impossible = 0
    for k in range(steps):
        q, v = plant.q, plant.v
        ps = setup.path(t[k])
        o = ctrl.step(t[k], q, v, Reference(ps.r, ps.rd, ps.rdd))
        err[k] = np.linalg.norm(o.e)
        pos = np.maximum(q - b.position_upper, b.position_lower - q)
        outside[k] = bool(np.any(pos > 0.0))
        pos_x = max(pos_x, float(np.max(pos)))
        e_int[k] = np.linalg.norm(ctrl.e_int)
        beyond = float(
            np.max(np.maximum(o.qdd - b.acceleration_upper, b.acceleration_lower - o.qdd))
        )
        acc_x = max(acc_x, beyond)
        if getattr(o.result, "fallback", None) == "pd":
            impossible += 1
        else:
            acc_possible = max(acc_possible, beyond)
        pre = o.tau_preclip if o.tau_preclip is not None else o.tau
        tau_x = max(tau_x, float(np.max(np.maximum(pre - cfg.tau_upper, cfg.tau_lower - pre))))
        rec += int(o.recovering)
        plant.step(o.tau, setup.dt)
    del model
    near = err < on_path
    first = np.flatnonzero(near)
    t_path = float(t[first[0]]) if first.size else float("inf")
    t_good = _last_violation_end(~near, t)
    good = t >= t_good
    return RecoveryRun(
        q0=np.asarray(q0, dtype=np.float64),
        v0=np.asarray(v0, dtype=np.float64),
        time_inside=_last_violation_end(outside, t),
        time_on_path=t_path,
        time_on_path_for_good=t_good,
        final_error=float(err[-1]),
        acceleration_excess=max(acc_x, 0.0),
        acceleration_excess_possible=max(acc_possible, 0.0),
        impossible_instants=impossible,
        torque_excess=max(tau_x, 0.0),
        position_excess=max(pos_x, 0.0),
        e_int_max=float(np.max(e_int)),
        e_int_on_path_max=float(np.max(e_int[good])) if np.any(good) else 0.0,
        recovery_instants=rec,
        steps=steps,
    )


def random_starts(
    scenario: str | Path,
    count: int,
    seed: int,
    *,
    outside: int = 0,
    overshoot: float = 0.5,
    speed: float = 1.0,
) -> list[tuple[FloatArray, FloatArray]]:
    """``count`` seeded starts: θ0 uniform in [θ⁻, θ⁺], θ̇0 uniform in ``speed``·[θ̇⁻, θ̇⁺];
    then ``outside`` more with one joint up to ``overshoot`` [rad] beyond one of its angle
    limits and the velocity drawn the same way (the state after an overshoot)."""
    setup = build_setup(load_scenario(scenario))
    b = setup.controller.config.bounds
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count + outside):
        q = rng.uniform(b.position_lower, b.position_upper)
        v = speed * rng.uniform(b.velocity_lower, b.velocity_upper)
        if i >= count:
            j = int(rng.integers(q.size))
            d = rng.uniform(0.01, overshoot)
            q[j] = b.position_upper[j] + d if rng.random() < 0.5 else b.position_lower[j] - d
        out.append((q, v))
    return out
