"""Scenario files: one ROS 2 parameter YAML per experiment, shared by the simulator and the nodes.

A scenario has a ``/**: ros__parameters:`` section read by every node, and one
``<node_name>: ros__parameters:`` section per node (``trajectory_publisher``,
``disturbance_injector``, ``rnn_controller``, ``plant_sim``). The in-process simulator reads
the same sections, each merged over ``/**`` as the node would see it.

Keys (defaults in brackets):

``/**``: ``scenario`` [file stem], ``robot`` [puma560] (a packaged name) or
``robot_description_file`` (a URDF path, relative to the scenario file), ``tip_frame`` and
``task`` [the robot's defaults], ``joints`` [all], ``duration`` [s, 20], ``transient`` [s, 5],
``control_rate_hz`` [1000], ``task_dim`` [from the robot], ``omega_placement`` [b0 | plant].

``trajectory_publisher``: ``path`` [butterfly | triangle | circle | sampled], ``path_file``
(CSV t,x,y[,z] for sampled), ``path_time_scale`` [1], ``publish_rate_hz``.

``disturbance_injector``: ``kind`` [none | constant | random | sine | exponential | linear],
``amplitude``, ``frequency``, ``rate``, ``phase``, ``low``, ``high`` (lists; empty = the
paper's defaults), ``seed`` [0], ``period`` [s, 0.001], ``start_time`` [s, 0],
``publish_rate_hz``.

``rnn_controller``: every key of :data:`rnn_controller.config.PARAMETERS`.

``plant_sim``: ``initial_position`` [0], ``initial_velocity`` [0], ``substeps`` [1],
``integrator`` [rk4 | euler], ``publish_rate_hz``, ``lockstep`` [true], ``command_timeout`` [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from disturbance_injector.node import PARAMETERS as DISTURBANCE_NODE_PARAMETERS
from plant_sim.node import PARAMETERS as PLANT_NODE_PARAMETERS
from rnn_controller.config import PARAMETERS as CONTROLLER_PARAMETERS
from rnn_controller.node import NODE_PARAMETERS as CONTROLLER_NODE_PARAMETERS
from trajectory_publisher.node import PARAMETERS as TRAJECTORY_NODE_PARAMETERS

from .timeseries import ExperimentError

__all__ = ["Scenario", "ScenarioError", "load_scenario", "NODES", "COMMON_KEYS", "NODE_KEYS"]

NODES = ("trajectory_publisher", "disturbance_injector", "rnn_controller", "plant_sim")

COMMON_KEYS = frozenset({
    "scenario", "robot", "robot_description_file", "tip_frame", "task", "joints", "duration",
    "transient", "control_rate_hz", "task_dim", "omega_placement", "use_sim_time",
})

NODE_KEYS: dict[str, frozenset[str]] = {
    "trajectory_publisher": frozenset({"path", "path_file", "path_time_scale", "publish_rate_hz"}),
    "disturbance_injector": frozenset({"kind", "amplitude", "frequency", "rate", "phase", "low", "high",
                                       "seed", "period", "start_time", "publish_rate_hz"}),
    "rnn_controller": frozenset(CONTROLLER_PARAMETERS) | {"state_timeout", "lockstep"},
    "plant_sim": frozenset({"initial_position", "initial_velocity", "substeps", "integrator",
                            "publish_rate_hz", "lockstep", "command_timeout", "stale_command"}),
}

# Keys the node shells declare for their ROS side only (timeouts, topics, matching, clock):
# accepted in a scenario, without effect in-process.
_NODE_ONLY = {"match_timeout", "base_dir", "sched_fifo_priority", "use_sim_time"}
NODE_KEYS["rnn_controller"] |= frozenset(CONTROLLER_NODE_PARAMETERS) | _NODE_ONLY | {
    "disturbance_required", "diagnostics_window"}
NODE_KEYS["plant_sim"] |= frozenset(PLANT_NODE_PARAMETERS) | _NODE_ONLY
NODE_KEYS["trajectory_publisher"] |= frozenset(TRAJECTORY_NODE_PARAMETERS) | _NODE_ONLY
NODE_KEYS["disturbance_injector"] |= frozenset(DISTURBANCE_NODE_PARAMETERS) | _NODE_ONLY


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
    """Read and check a scenario file (sections and key names; values are checked by their users)."""
    file = Path(path)
    if not file.is_file():
        raise ScenarioError(f"scenario file {str(file)!r} does not exist")
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ScenarioError(f"scenario file {str(file)!r} is not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file {str(file)!r}: expected a mapping of node sections")
    common: dict[str, Any] = {}
    sections: dict[str, dict[str, Any]] = {}
    for key, body in data.items():
        node = str(key).lstrip("/")
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ScenarioError(f"scenario {file.name}: section {key!r} needs a 'ros__parameters:' mapping")
        params = dict(body["ros__parameters"])
        if node in ("**", "*"):
            unknown = sorted(set(params) - COMMON_KEYS)
            if unknown:
                raise ScenarioError(f"scenario {file.name}: unknown key(s) {unknown} in section '/**'; "
                                    f"known: {sorted(COMMON_KEYS)}")
            common.update(params)
        elif node in NODE_KEYS:
            unknown = sorted(set(params) - NODE_KEYS[node] - COMMON_KEYS)
            if unknown:
                raise ScenarioError(f"scenario {file.name}: unknown key(s) {unknown} in section {node!r}; "
                                    f"known: {sorted(NODE_KEYS[node] | COMMON_KEYS)}")
            sections[node] = params
        else:
            raise ScenarioError(f"scenario {file.name}: unknown section {key!r}; known: '/**', "
                                f"{', '.join(NODES)}")
    return Scenario(file=file.resolve(), common=common, sections=sections)
