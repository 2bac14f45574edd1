"""Scenario files: one ROS 2 parameter YAML per experiment, shared by the simulator and the nodes.

A scenario has a ``/**: ros__parameters:`` section read by every node, and one
``<node_name>: ros__parameters:`` section per node (``trajectory_publisher``,
``disturbance_injector``, ``rnn_controller``, ``plant_sim``). The in-process simulator reads
the same sections, each merged over ``/**`` as the node would see it.

Keys (defaults in brackets):

``/**``: ``scenario`` [file stem], ``robot`` [puma560] (a packaged name),
``robot_description`` (URDF XML) or ``robot_description_file`` (a URDF path, relative to the
scenario file), ``tip_frame`` and
``task`` [the robot's defaults], ``joints`` [all], ``duration`` [s, 20], ``transient`` [s, 5],
``control_rate_hz`` [1000], ``task_dim`` [from the robot], ``omega_placement`` [b0 | plant].

Each node section takes every parameter of that node's schema (``NODE --help`` lists them with
type, default, unit and range; msgs_conventions.md has the tables): ``SCHEMA`` of
``trajectory_publisher.node``, ``disturbance_injector.node``, ``rnn_controller.node`` and
``plant_sim.node``. Keys that only matter on the ROS side (timeouts, topics, matching) are
accepted and have no effect in-process. Anything else is an error naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from disturbance_injector.node import SCHEMA as DISTURBANCE_SCHEMA
from plant_sim.node import SCHEMA as PLANT_SCHEMA
from rnn_controller.node import SCHEMA as CONTROLLER_SCHEMA
from trajectory_publisher.node import SCHEMA as TRAJECTORY_SCHEMA

from .timeseries import ExperimentError

__all__ = ["Scenario", "ScenarioError", "load_scenario", "NODES", "COMMON_KEYS", "NODE_KEYS"]

NODES = ("trajectory_publisher", "disturbance_injector", "rnn_controller", "plant_sim")

COMMON_KEYS = frozenset(
    {
        "scenario",
        "robot",
        "robot_description",
        "robot_description_file",
        "tip_frame",
        "task",
        "joints",
        "duration",
        "transient",
        "control_rate_hz",
        "task_dim",
        "omega_placement",
        "use_sim_time",
    }
)

# Every key a node's parameter schema declares is a key of that node's section (keys that only
# matter on the ROS side, e.g. timeouts and topics, have no effect in-process).
NODE_KEYS: dict[str, frozenset[str]] = {
    "trajectory_publisher": TRAJECTORY_SCHEMA.names(),
    "disturbance_injector": DISTURBANCE_SCHEMA.names(),
    "rnn_controller": CONTROLLER_SCHEMA.names(),
    "plant_sim": PLANT_SCHEMA.names(),
}
NODE_KEYS = {k: v | {"sched_fifo_priority", "use_sim_time"} for k, v in NODE_KEYS.items()}


class ScenarioError(ExperimentError):
    """A scenario file is missing, unreadable or has unknown/invalid keys."""


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file."""

    file: Path
    common: dict[str, Any]
    sections: dict[str, dict[str, Any]]

    @property
    def name(self) -> str:
        return str(self.common.get("scenario", self.file.stem))

    @property
    def duration(self) -> float:
        return float(self.common.get("duration", 20.0))

    @property
    def transient(self) -> float:
        return float(self.common.get("transient", 5.0))

    @property
    def control_rate_hz(self) -> float:
        return float(self.common.get("control_rate_hz", 1000.0))

    def params(self, node: str) -> dict[str, Any]:
        """Parameters ``node`` sees: ``/**`` overlaid by its own section."""
        out = dict(self.common)
        out.update(self.sections.get(node, {}))
        return out

    def resolve_file(self, value: str) -> Path:
        p = Path(value)
        return p if p.is_absolute() else (self.file.parent / p)


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file (sections and key names; values are checked by their
    users)."""
    file = Path(path)
    if not file.is_file():
        raise ScenarioError(f"scenario file {str(file)!r} does not exist")
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ScenarioError(
            f"scenario file {str(file)!r} is not valid YAML{where}: {problem}"
        ) from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file {str(file)!r}: expected a mapping of node sections")
    common: dict[str, Any] = {}
    sections: dict[str, dict[str, Any]] = {}
    for key, body in data.items():
        node = str(key).lstrip("/")
        if node.startswith("**/"):  # /**/NODE: that node in any namespace (-r __ns:=/left)
            node = node[3:]
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ScenarioError(
                f"scenario {file.name}: section {key!r} needs a 'ros__parameters:' mapping"
            )
        params = dict(body["ros__parameters"])
        if node in ("**", "*"):
            unknown = sorted(set(params) - COMMON_KEYS)
            if unknown:
                raise ScenarioError(
                    f"scenario {file.name}: unknown key(s) {unknown} in section '/**'; "
                    f"known: {sorted(COMMON_KEYS)}"
                )
            common.update(params)
        elif node in NODE_KEYS:
            unknown = sorted(set(params) - NODE_KEYS[node] - COMMON_KEYS)
            if unknown:
                raise ScenarioError(
                    f"scenario {file.name}: unknown key(s) {unknown} in section {node!r}; "
                    f"known: {sorted(NODE_KEYS[node] | COMMON_KEYS)}"
                )
            sections[node] = params
        else:
            raise ScenarioError(
                f"scenario {file.name}: unknown section {key!r}; known: '/**', {', '.join(NODES)}"
            )
    return Scenario(file=file.resolve(), common=common, sections=sections)
