"""Topic name expansion and remapping as rcl does it; DDS names as rmw makes them."""

import pytest

from ros2_runtime.errors import NameError_
from ros2_runtime.msgs import dds_type_name, ros_type_name
from ros2_runtime.names import (
    RemapRule,
    dds_topic_name,
    expand_topic_name,
    normalize_namespace,
    remap_topic_name,
    ros_topic_name,
)

EXPAND = [
    ("joint_states", "ctrl", "", "/joint_states"),
    ("joint_states", "ctrl", "/arm", "/arm/joint_states"),
    ("/joint_states", "ctrl", "/arm", "/joint_states"),
    ("~/commands", "effort_controller", "", "/effort_controller/commands"),
    ("~/commands", "ctrl", "/arm/left", "/arm/left/ctrl/commands"),
    ("~", "ctrl", "/arm", "/arm/ctrl"),
    ("{node}/state", "ctrl", "/arm", "/arm/ctrl/state"),
    ("a/b", "n", "ns", "/ns/a/b"),
]


@pytest.mark.parametrize(("name", "node", "ns", "expected"), EXPAND)
def test_expand(name: str, node: str, ns: str, expected: str) -> None:
    assert expand_topic_name(name, node, ns) == expected


@pytest.mark.parametrize("name", ["", "a//b", "1abc", "a/", "~x", "a b", "/"])
def test_invalid(name: str) -> None:
    with pytest.raises(NameError_):
        expand_topic_name(name, "n", "/")


def test_remap_rules() -> None:
    rules = [
        RemapRule("joint_states", "/robot/joint_states"),
        RemapRule("~/commands", "/cmd", node="ctrl"),
        RemapRule("/clock", "/sim_clock", node="other"),
    ]
    assert remap_topic_name("joint_states", "ctrl", "/", rules) == "/robot/joint_states"
    assert remap_topic_name("/joint_states", "ctrl", "/", rules) == "/robot/joint_states"
    assert remap_topic_name("~/commands", "ctrl", "/", rules) == "/cmd"
    assert remap_topic_name("~/commands", "plant", "/", rules) == "/plant/commands"
    assert remap_topic_name("/clock", "ctrl", "/", rules) == "/clock"


def test_dds_names() -> None:
    assert dds_topic_name("/joint_states") == "rt/joint_states"
    assert dds_topic_name("/ns/x") == "rt/ns/x"
    assert ros_topic_name("rt/ns/x") == "/ns/x"
    assert ros_topic_name("ros_discovery_info") is None
    assert dds_type_name("sensor_msgs/msg/JointState") == "sensor_msgs::msg::dds_::JointState_"
    assert ros_type_name("sensor_msgs::msg::dds_::JointState_") == "sensor_msgs/msg/JointState"
    assert ros_type_name("JointState") is None
    assert normalize_namespace("") == "/" and normalize_namespace("arm") == "/arm"
