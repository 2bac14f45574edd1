"""Changing the controller's parameters while it runs: one rule set for the node (a
``~/set_parameters`` request) and the in-process simulator (a scenario's scheduled change).

A change is accepted only if the whole new parameter set passes the start-up validation
(:meth:`ControllerConfig.from_params`) and no joint, velocity or torque limit becomes wider
than the robot file's — or than the limit it started with, where that was wider; the
acceleration limits (the robot file has none) may not become wider than at start-up.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .config import PARAMETERS, PER_JOINT, ControllerConfig
from .errors import ConfigError

__all__ = ["urdf_limits", "widest_limits", "retune"]


def urdf_limits(model: Any) -> dict[str, np.ndarray]:
    """The robot file's limits under the controller's parameter names (a URDF has no
    acceleration limits)."""
    lim = model.limits
    return {
        "position_lower": lim.position_lower,
        "position_upper": lim.position_upper,
        "velocity_lower": -lim.velocity,
        "velocity_upper": lim.velocity,
        "torque_lower": -lim.effort,
        "torque_upper": lim.effort,
    }


def widest_limits(model: Any, start: Mapping[str, Any]) -> dict[str, tuple[str, np.ndarray]]:
    """Per limit parameter: ("lower"|"upper", the widest value a change may give), from the
    robot file's limits and the start-up values ``start`` (per-joint lists)."""
    urdf = urdf_limits(model)
    out: dict[str, tuple[str, np.ndarray]] = {}
    for name in PER_JOINT:
        side = "lower" if name.endswith("_lower") else "upper"
        s = np.broadcast_to(np.asarray(start[name], dtype=float), (model.n,))
        u = np.asarray(urdf.get(name, s), dtype=float)
        out[name] = (side, np.minimum(s, u) if side == "lower" else np.maximum(s, u))
    return out


def retune(
    model: Any,
    values: Mapping[str, Any],
    changes: Mapping[str, Any],
    widest: Mapping[str, tuple[str, np.ndarray]],
) -> tuple[ControllerConfig, dict]:
    """The configuration after ``changes`` (name → value) on top of ``values`` (every
    controller parameter in force), and the new values; :class:`ConfigError` says why not."""
    unknown = sorted(set(changes) - set(PARAMETERS))
    if unknown:
        raise ConfigError(f"not a controller parameter: {unknown}")
    merged = dict(values)
    merged.update(changes)
    for name, value in changes.items():
        if name in widest:
            side, bound = widest[name]
            v = np.asarray(value, dtype=float)
            wider = v < bound - 1e-12 if side == "lower" else v > bound + 1e-12
            if np.any(wider):
                raise ConfigError(
                    f"{name} may not be wider than the robot file's limits {bound.tolist()}"
                )
    cfg = ControllerConfig.from_params(model, {k: merged[k] for k in PARAMETERS if k in merged})
    return cfg, merged
