"""ROS 2 names: validation, expansion (``~``, relative names, ``{node}``), remapping, and
the DDS topic names rmw derives from them (``rt/`` prefix).

Rules from rcl expand_topic_name.c, rcl remap.c and rmw validate_*; see
docs.ros.org/en/jazzy/How-To-Guides/Node-arguments.html.
"""

import re
from dataclasses import dataclass

from .errors import NameError_

__all__ = [
    "RemapRule",
    "dds_topic_name",
    "expand_topic_name",
    "node_fqn",
    "normalize_namespace",
    "remap_topic_name",
    "ros_topic_name",
    "validate_node_name",
]

_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

TOPIC_PREFIX = "rt"


@dataclass(frozen=True)
class RemapRule:
    """``[node:]from:=to`` of ``--ros-args -r``; ``node`` None applies to every node."""

    from_: str
    to: str
    node: str | None = None


def validate_node_name(name: str) -> str:
    if not _NODE_NAME.match(name):
        message = (
            f"invalid node name {name!r}: must be non-empty, of [A-Za-z0-9_], "
            "not starting with a digit"
        )
        raise NameError_(message)
    return name


def normalize_namespace(namespace: str) -> str:
    """ "" -> "/", "ns" -> "/ns" (rclpy and rclcpp add the leading slash)."""
    if namespace in ("", "/"):
        return "/"
    if not namespace.startswith("/"):
        namespace = "/" + namespace
    namespace = namespace.rstrip("/") or "/"
    _validate_absolute(namespace, what="namespace")
    return namespace


def node_fqn(name: str, namespace: str) -> str:
    """Fully qualified node name: ``/ns/name`` (``/name`` in the root namespace)."""
    namespace = normalize_namespace(namespace)
    return f"/{name}" if namespace == "/" else f"{namespace}/{name}"


def _validate_absolute(name: str, what: str = "topic name") -> None:
    if name == "/":
        return
    tokens = name[1:].split("/")
    for token in tokens:
        if not _TOKEN.match(token):
            message = (
                f"invalid {what} {name!r}: each '/'-separated token must be of "
                "[A-Za-z0-9_] and not start with a digit, no empty tokens"
            )
            raise NameError_(message)


def expand_topic_name(name: str, node_name: str, namespace: str) -> str:
    """Fully qualified topic name, as rcl_expand_topic_name computes it.

    ``~`` -> the node's FQN, ``{node}`` -> node name, ``{ns}``/``{namespace}`` -> namespace,
    relative names are put under the namespace.

    Raises:
        NameError_: the name is not a valid ROS 2 topic name.
    """
    if not name:
        raise NameError_("invalid topic name '': must not be empty")
    namespace = normalize_namespace(namespace)
    fqn = node_fqn(node_name, namespace)
    ns_sub = "" if namespace == "/" else namespace
    expanded = name.replace("{node}", node_name).replace("{ns}", ns_sub)
    expanded = expanded.replace("{namespace}", ns_sub)
    if expanded.startswith("~"):
        if expanded != "~" and not expanded.startswith("~/"):
            raise NameError_(f"invalid topic name {name!r}: '~' must be followed by '/'")
        expanded = fqn + expanded[1:]
    elif not expanded.startswith("/"):
        expanded = (namespace.rstrip("/") + "/" + expanded) if namespace != "/" else "/" + expanded
    if expanded.endswith("/") and expanded != "/":
        raise NameError_(f"invalid topic name {name!r}: must not end with '/'")
    if expanded == "/":
        raise NameError_(f"invalid topic name {name!r}: '/' is not a topic")
    _validate_absolute(expanded)
    return expanded


def remap_topic_name(
    name: str, node_name: str, namespace: str, rules: "list[RemapRule] | tuple[RemapRule, ...]"
) -> str:
    """Expanded and remapped topic name: the first rule (in command-line order) whose
    expanded ``from`` equals the expanded ``name`` wins, as in rcl_remap_topic_name."""
    expanded = expand_topic_name(name, node_name, namespace)
    for rule in rules:
        if rule.node is not None and rule.node != node_name:
            continue
        if rule.from_.startswith("__"):
            continue  # __node, __ns: node-name rules, not topic rules
        if expand_topic_name(rule.from_, node_name, namespace) == expanded:
            return expand_topic_name(rule.to, node_name, namespace)
    return expanded


def dds_topic_name(ros_name: str) -> str:
    """``/joint_states`` -> ``rt/joint_states`` (rmw make_fqtopic)."""
    return TOPIC_PREFIX + ros_name


def ros_topic_name(dds_name: str) -> str | None:
    """``rt/joint_states`` -> ``/joint_states``; None for DDS topics that are not ROS topics."""
    if dds_name.startswith(TOPIC_PREFIX + "/"):
        return dds_name[len(TOPIC_PREFIX) :]
    return None
