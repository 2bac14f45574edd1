"""``--ros-args`` command-line parsing, as rcl arguments.c does it.

Everything outside ``--ros-args ... [--]`` sections is left for the program (``user_args``).
Inside: ``-p|--param [node:]name:=value``, ``--params-file FILE``,
``-r|--remap [node:]from:=to`` (``__node``/``__name``/``__ns`` rename the node),
``-e|--enclave NAME``, ``--log-level [logger:=]LEVEL``, and rcl's logging switches.
"""

from dataclasses import dataclass, field
from typing import Sequence

from .errors import ArgumentError
from .names import RemapRule

__all__ = ["ParamRule", "RosArguments", "parse_ros_args"]

_FLAGS_WITHOUT_VALUE = {
    "--enable-rosout-logs",
    "--disable-rosout-logs",
    "--enable-stdout-logs",
    "--disable-stdout-logs",
    "--enable-external-lib-logs",
    "--disable-external-lib-logs",
}


@dataclass(frozen=True)
class ParamRule:
    """One source of parameter overrides, in command-line order: a ``-p`` rule (``name`` and
    ``value`` text, ``node`` or None for ``/**``) or a ``--params-file`` (``file``)."""

    name: str = ""
    value: str = ""
    node: str | None = None
    file: str | None = None


@dataclass
class RosArguments:
    params: list[ParamRule] = field(default_factory=list)
    remaps: list[RemapRule] = field(default_factory=list)
    enclave: str | None = None
    log_levels: dict[str, str] = field(default_factory=dict)
    user_args: list[str] = field(default_factory=list)

    def node_name(self, default: str) -> str:
        """The node's name after ``-r __node:=`` (first matching rule wins, as in rcl)."""
        return self._node_rule(("__node", "__name"), default, default)

    def namespace(self, node_name: str, default: str) -> str:
        return self._node_rule(("__ns",), node_name, default)

    def _node_rule(self, keys: tuple[str, ...], node_name: str, default: str) -> str:
        for rule in self.remaps:
            if rule.from_ in keys and (rule.node is None or rule.node == node_name):
                return rule.to
        return default


def _split_assignment(text: str, flag: str) -> tuple[str | None, str, str]:
    """``[node:]lhs:=rhs`` -> (node, lhs, rhs)."""
    if ":=" not in text:
        raise ArgumentError(f"{flag} expects [node:]name:=value, got {text!r}")
    lhs, rhs = text.split(":=", 1)
    node = None
    if ":" in lhs:
        node, lhs = lhs.split(":", 1)
        if not node:
            raise ArgumentError(f"{flag} {text!r}: empty node name before ':'")
    if not lhs:
        raise ArgumentError(f"{flag} {text!r}: empty name before ':='")
    return node, lhs, rhs


def parse_ros_args(argv: Sequence[str] | None) -> RosArguments:
    """Parse a full ``sys.argv``-like list (``argv[0]`` is kept in ``user_args``).

    Raises:
        ArgumentError: a flag without its value, a malformed rule, or an unknown ROS argument
            (rclpy refuses those too).
    """
    out = RosArguments()
    if not argv:
        return out
    args = list(argv)
    in_ros = False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            in_ros = True
            i += 1
            continue
        if not in_ros:
            out.user_args.append(arg)
            i += 1
            continue
        if arg == "--":
            in_ros = False
            i += 1
            continue

        def value() -> str:
            if i + 1 >= len(args) or args[i + 1] in ("--", "--ros-args"):
                raise ArgumentError(f"ROS argument {arg} expects a value")
            return args[i + 1]

        if arg in ("-p", "--param"):
            node, name, text = _split_assignment(value(), arg)
            out.params.append(ParamRule(name=name, value=text, node=node))
            i += 2
        elif arg == "--params-file":
            out.params.append(ParamRule(file=value()))
            i += 2
        elif arg in ("-r", "--remap"):
            node, from_, to = _split_assignment(value(), arg)
            out.remaps.append(RemapRule(from_=from_, to=to, node=node))
            i += 2
        elif arg in ("-e", "--enclave"):
            out.enclave = value()
            i += 2
        elif arg == "--log-level":
            text = value()
            if ":=" in text:
                logger, level = text.split(":=", 1)
            else:
                logger, level = "", text
            out.log_levels[logger] = level.upper()
            i += 2
        elif arg == "--log-config-file":
            value()
            i += 2
        elif arg in _FLAGS_WITHOUT_VALUE:
            i += 1
        else:
            raise ArgumentError(f"unknown ROS argument {arg!r} (after --ros-args)")
    return out
