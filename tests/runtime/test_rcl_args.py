"""The rest of rcl's command line, checked against rcl 9.2 (Jazzy) and rmw_cyclonedds 2.2.

Facts relied on (upstream file and line at those tags):

- rcl/include/rcl/arguments.h:72 ``RCL_EXTERNAL_LOG_FILE_NAME_PREFIX "--log-file-name"``;
  rcl/src/rcl/arguments.c:456-489 takes the next argument as the name (any string,
  ``_rcl_parse_external_log_file_name`` at :2029 only copies it), a later one overrides.
- arguments.c:577-590: ``--enable-rosout-logs`` / ``--disable-rosout-logs`` set one flag
  (``_rcl_parse_disabling_flag``), so the last one wins; rcl/src/rcl/logging.c:72 makes
  /rosout a property of the context's global arguments (``g_rcl_logging_rosout_enabled``),
  and rclpy 7.1.3 src/rclpy/node.cpp:473/520 creates a node's /rosout publisher only if
  ``rcl_logging_rosout_enabled() && enable_rosout``.
- rcl_yaml_param_parser/src/parse.c:96-99: a scalar tagged ``YAML_STR_TAG`` (``!!str``) is a
  string before any other typing; :101-103 only the single/double quoted styles are kept
  from bool/int/double typing (block scalars are typed like plain ones).
- arguments.c:1928-1990 ``_rcl_parse_param_rule``: a node prefix is taken only when the rule
  starts with RCL_LEXEME_TOKEN followed by RCL_LEXEME_COLON; otherwise the text is parsed as a
  parameter name (tokens, '/' and '.', :1305-1335 and :1350-1395), which fails at the ':'
  ("Expected lexeme type 22, got 5 at index N", lexer_lookahead.c:244; a leading '*' is
  "Wildcard '*' is not implemented"); arguments.c:352 wraps it as "Couldn't parse parameter
  override rule: '-p RULE'. Error: ...".
- rmw_cyclonedds_cpp/src/rmw_node.cpp:2153-2240 create_readwrite_qos: SYSTEM_DEFAULT history
  is KEEP_LAST with the profile's depth (KEEP_LAST 1 for depth 0); SYSTEM_DEFAULT reliability
  is RELIABLE with DDS_INFINITY max blocking time; SYSTEM_DEFAULT durability VOLATILE;
  SYSTEM_DEFAULT liveliness AUTOMATIC with the given lease (DDS_INFINITY when unspecified).
"""

import pytest
from cyclonedds.core import Policy
from cyclonedds.util import duration

import ros2_runtime as rt
from ros2_runtime.arguments import parse_ros_args
from ros2_runtime.dds.qos import reader_qos, writer_qos
from ros2_runtime.errors import ArgumentError
from ros2_runtime.params import ParameterType, parse_yaml_value
from ros2_runtime.qos import LivelinessPolicy, qos_profile_default, qos_profile_system_default


def _ros(*args: str) -> list[str]:
    return ["prog", "--ros-args", *args]


# -- --log-file-name and the logging switches -------------------------------------------
def test_log_file_name_is_accepted_and_the_last_one_kept() -> None:
    a = parse_ros_args(_ros("--log-file-name", "run1", "-p", "x:=1", "--log-file-name", "run2"))
    assert a.log_file_name == "run2"
    assert [(p.name, p.value) for p in a.params] == [("x", "1")]
    assert a.user_args == ["prog"]
    with pytest.raises(ArgumentError, match="--log-file-name expects a value"):
        parse_ros_args(_ros("--log-file-name"))


def test_rosout_switch_last_one_wins() -> None:
    assert parse_ros_args(_ros()).rosout_enabled
    assert not parse_ros_args(_ros("--disable-rosout-logs")).rosout_enabled
    assert parse_ros_args(_ros("--disable-rosout-logs", "--enable-rosout-logs")).rosout_enabled
    both = parse_ros_args(_ros("--disable-stdout-logs", "--enable-external-lib-logs"))
    assert both.rosout_enabled
    assert both.log_disabled == {"stdout-logs": True, "external-lib-logs": False}
    with pytest.raises(ArgumentError, match="unknown ROS argument '--disable-rosout'"):
        parse_ros_args(_ros("--disable-rosout"))


@pytest.mark.parametrize(("flags", "has_rosout"), [((), True), (("--disable-rosout-logs",), False)])
def test_disable_rosout_logs_leaves_no_rosout_publisher(flags: tuple, has_rosout: bool) -> None:
    rt.init(_ros(*flags), backend="dds", install_signal_handlers=False)
    try:
        node = rt.create_node("no_rosout", args=_ros(*flags), start_parameter_services=False)
        topics = [p.topic_name for p in node.publishers]
        assert ("/rosout" in topics) is has_rosout, topics
        node.get_logger().info("a line that reaches /rosout only when enabled")
    finally:
        rt.shutdown()


# -- !!str and scalar styles -------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("!!str 1e3", "1e3"),  # PyYAML alone would call this str too, yet plain 1e3 is a double
        ("!!str y", "y"),  # plain y is a bool for rcl, str for PyYAML
        ("!!str 0x1A", "0x1A"),
        ("!!str true", "true"),
        ("[!!str 1, !!str 2]", ["1", "2"]),
        ("1e3", 1000.0),
        ("y", True),
        ("! 5", 5),  # the non-specific tag is no YAML_STR_TAG
        (">-\n  42", 42),  # a folded block scalar is typed as a plain one
    ],
)
def test_str_tag_keeps_a_string(text: str, expected: object) -> None:
    value = parse_yaml_value(text, "p")
    assert value == expected and type(value) is type(expected)


def test_str_tag_in_a_params_file(tmp_path) -> None:
    from ros2_runtime.params import ParameterStore, resolve_overrides

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    label: !!str 1e3\n    flag: !!str y\n")
    rules = parse_ros_args(_ros("--params-file", str(f))).params
    overrides = resolve_overrides(rules, "/n")
    assert overrides == {"label": "1e3", "flag": "y"}
    store = ParameterStore(overrides)
    assert store.declare("label", "x").type_ is ParameterType.STRING
    with pytest.raises(rt.ParameterTypeError):
        store.declare("flag", False)  # a string, not the bool plain y would have been


# -- node prefix of -p ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("rule", "error"),
    [
        ("ns/node:x:=1", "Expected lexeme type 22, got 5 at index 7"),
        ("/node:x:=1", "Expected lexeme type 22, got 5 at index 5"),
        ("a.b:x:=1", "Expected lexeme type 22, got 5 at index 3"),
        ("*:x:=1", "Wildcard '*' is not implemented"),
        ("**:x:=1", "Wildcard '**' is not implemented"),
        ("1node:x:=1", "Expecting token or wildcard"),
    ],
)
def test_param_node_prefix_must_be_one_token(rule: str, error: str) -> None:
    with pytest.raises(ArgumentError) as info:
        parse_ros_args(_ros("-p", rule))
    assert str(info.value) == f"Couldn't parse parameter override rule: '-p {rule}'. Error: {error}"


def test_param_single_token_prefix_accepted() -> None:
    (p,) = parse_ros_args(_ros("--param", "_ctrl2:gain:=2.0")).params
    assert (p.node, p.name, p.value) == ("_ctrl2", "gain", "2.0")
    (q,) = parse_ros_args(_ros("-p", "a.b:=1")).params  # dots in the name, no prefix
    assert (q.node, q.name) == (None, "a.b")


def test_bad_param_prefix_is_one_error_line_from_a_node() -> None:
    """run_node's start-up: the rule is refused before any DDS entity exists (exit 2)."""
    import subprocess
    import sys

    code = "import sys; from node_suite import run_node; sys.exit(run_node('n', print))"
    proc = subprocess.run([sys.executable, "-c", code, "--ros-args", "-p", "/n:x:=1"],
                          capture_output=True, text=True, timeout=60, check=False)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    line = ("n: error: Couldn't parse parameter override rule: '-p /n:x:=1'. "
            "Error: Expected lexeme type 22, got 5 at index 2")  # fmt: skip
    assert proc.stderr.strip().splitlines() == [line]


# -- SYSTEM_DEFAULT QoS as rmw_cyclonedds ---------------------------------------------------
def test_system_default_qos_as_rmw_cyclonedds() -> None:
    infinite = duration(infinite=True)
    for make in (reader_qos, writer_qos):
        q = make(qos_profile_system_default)
        assert q[Policy.Reliability] == Policy.Reliability.Reliable(max_blocking_time=infinite)
        assert q[Policy.History] == Policy.History.KeepLast(1)  # depth 0 -> KEEP_LAST 1
        assert q[Policy.Durability] == Policy.Durability.Volatile
        assert q[Policy.Liveliness] == Policy.Liveliness.Automatic(lease_duration=infinite)
    deep = writer_qos(qos_profile_system_default.with_(depth=7))
    assert deep[Policy.History] == Policy.History.KeepLast(7)  # the depth is honoured
    lease = writer_qos(qos_profile_default.with_(liveliness_lease_duration_ns=2_000_000_000))
    assert qos_profile_default.liveliness is LivelinessPolicy.SYSTEM_DEFAULT
    assert lease[Policy.Liveliness] == Policy.Liveliness.Automatic(lease_duration=2_000_000_000)
