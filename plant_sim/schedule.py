"""Parameter changes scheduled by a scenario, at given times of the run.

A scenario's ``plant_sim`` section may hold ``parameter_changes``: a list of strings
``"T NODE NAME VALUE"`` (a ROS 2 parameter file cannot hold a list of maps), e.g.
``"8.0 rnn_controller alpha 40.0"``: at the first control instant t_k ≥ T [s], NODE's
parameter NAME becomes VALUE (a YAML scalar or list: ``40.0`` is a double, ``40`` an
integer, ``[1.0, 2.0]`` a double array). The in-process simulator applies them to its
controller before the instant t_k; in a lock-step run the plant sets them over NODE's
``~/set_parameters`` service before it publishes the state of t_k, so both runs see the
change at the same instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import yaml

__all__ = ["ParameterChange", "parse_parameter_changes"]


@dataclass(frozen=True)
class ParameterChange:
    """One scheduled change: at instant ``k`` (t_k = k·step, the first ≥ the given time)."""

    k: int
    node: str
    name: str
    value: Any

    def describe(self) -> str:
        return f"{self.node}.{self.name} = {self.value!r}"


def parse_parameter_changes(items: Sequence[str], step_ns: int) -> list[ParameterChange]:
    """Parse ``"T NODE NAME VALUE"`` strings (see the module doc), in time order; a malformed
    one raises ValueError naming it."""
    out = []
    for text in items:
        parts = str(text).split(None, 3)
        if len(parts) != 4:
            raise ValueError(f"parameter_changes: {text!r}: expected 'T NODE NAME VALUE'")
        t_text, node, name, value_text = parts
        try:
            t = float(t_text)
        except ValueError:
            raise ValueError(
                f"parameter_changes: {text!r}: time {t_text!r} is not a number"
            ) from None
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"parameter_changes: {text!r}: time must be ≥ 0")
        try:
            value = yaml.safe_load(value_text)
        except yaml.YAMLError as exc:
            raise ValueError(f"parameter_changes: {text!r}: value is not YAML ({exc})") from None
        k = math.ceil(round(t * 1e9) / step_ns)
        out.append(ParameterChange(int(k), node.strip("/"), name, value))
    return sorted(out, key=lambda c: c.k)
