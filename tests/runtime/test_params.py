"""Parameters from command lines and YAML files give the values rcl would give; bad values
give errors naming the parameter and the expected type."""

import math

import pytest

from ros2_runtime.arguments import parse_ros_args
from ros2_runtime.errors import (
    ArgumentError,
    ParametersFileError,
    ParameterTypeError,
    ParameterValueError,
)
from ros2_runtime.params import (
    ParameterStore,
    ParameterType,
    in_range,
    parse_yaml_value,
    positive,
    resolve_overrides,
)

# (text after name:=, value rcl gives) -- rcl_yaml_param_parser parse.c get_value()
VALUE_TABLE = [
    ("1000", 1000),
    ("1000.0", 1000.0),
    ("-5", -5),
    ("+3", 3),
    ("1e3", 1000.0),  # strtod, where YAML 1.1 would say string
    ("1.5e-3", 0.0015),
    ("0x1A", 26),  # strtol base 0
    ("010", 8),  # ... which reads a leading 0 as octal
    ("9223372036854775808", 9.223372036854775808e18),  # strtol ERANGE -> strtod
    (".inf", math.inf),
    ("-.inf", -math.inf),
    ("true", True),
    ("True", True),
    ("yes", True),
    ("on", True),
    ("Y", True),
    ("off", False),
    ("NO", False),
    ("'true'", "true"),  # quoted: always a string
    ('"42"', "42"),
    ("!!str 7", "7"),
    ("hello", "hello"),
    ("null", "null"),
    ("1_000", "1_000"),
    ("[1, 2, 3]", [1, 2, 3]),
    ("[1.0, 2.5]", [1.0, 2.5]),
    ("[a, 'b c']", ["a", "b c"]),
    ("[true, off]", [True, False]),
]


@pytest.mark.parametrize(("text", "expected"), VALUE_TABLE)
def test_yaml_value_typing_as_rcl(text: str, expected: object) -> None:
    value = parse_yaml_value(text, "p")
    assert value == expected
    assert type(value) is type(expected)


def test_nan_is_double() -> None:
    assert math.isnan(parse_yaml_value(".nan"))
    assert math.isnan(parse_yaml_value("nan"))


@pytest.mark.parametrize("text", ["[1, 2.0]", "[1, a]", "{a: 1}", "[[1]]"])
def test_bad_values_rejected_naming_parameter(text: str) -> None:
    with pytest.raises(ParametersFileError, match="'gains'"):
        parse_yaml_value(text, "gains")


PARAMS_FILE = """
/**:
  ros__parameters:
    rate_hz: 500.0
    robot: panda
    limits:
      tau_max: [87.0, 87.0, 12.0]
      strict: true
rnn_controller:
  ros__parameters:
    rate_hz: 1000.0
    gains: {kp: 10, kd: 2.0}
/arm/plant_sim:
  ros__parameters:
    dt: 0.001
/*/rnn_controller:
  ros__parameters:
    in_ns: yes
"""


@pytest.fixture
def params_file(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(PARAMS_FILE)
    return str(path)


# (argv after --ros-args, node FQN, expected overrides subset)
OVERRIDE_TABLE = [
    (["--params-file", "{f}"], "/rnn_controller",
     {"rate_hz": 1000.0, "robot": "panda", "limits.tau_max": [87.0, 87.0, 12.0],
      "limits.strict": True, "gains.kp": 10, "gains.kd": 2.0}),
    (["--params-file", "{f}"], "/other", {"rate_hz": 500.0, "robot": "panda"}),
    (["--params-file", "{f}"], "/arm/plant_sim", {"dt": 0.001, "rate_hz": 500.0}),
    (["--params-file", "{f}"], "/arm/rnn_controller", {"in_ns": True, "rate_hz": 500.0}),
    (["--params-file", "{f}", "-p", "rate_hz:=250.0"], "/other", {"rate_hz": 250.0}),
    # -p (key /**) was first seen in the file: the node-specific key comes later and wins
    (["--params-file", "{f}", "-p", "rate_hz:=250.0"], "/rnn_controller", {"rate_hz": 1000.0}),
    (["--params-file", "{f}", "-p", "rnn_controller:rate_hz:=250.0"], "/rnn_controller",
     {"rate_hz": 250.0}),
    (["-p", "rate_hz:=1", "-p", "rate_hz:=2"], "/n", {"rate_hz": 2}),
    (["-p", "names:=[a, b]", "--param", "x:=-1.5"], "/n", {"names": ["a", "b"], "x": -1.5}),
    (["-p", "other_node:x:=1"], "/n", {}),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "fqn", "expected"), OVERRIDE_TABLE)
def test_overrides_table(params_file: str, argv: list, fqn: str, expected: dict) -> None:
    args = parse_ros_args(["prog", "--ros-args", *[a.format(f=params_file) for a in argv]])
    got = resolve_overrides(args.params, fqn)
    for key, value in expected.items():
        assert got[key] == value, key
    if not expected:
        assert got == {}


def test_ros_args_sections_and_remaps() -> None:
    args = parse_ros_args(
        ["prog", "user", "--ros-args", "-r", "__node:=ctrl", "-r", "__ns:=/arm",
         "-r", "joint_states:=/robot/joint_states", "-r", "ctrl:~/commands:=/cmd",
         "-e", "/enc", "--log-level", "DEBUG", "--", "tail"]
    )  # fmt: skip
    assert args.user_args == ["prog", "user", "tail"]
    assert args.node_name("rnn_controller") == "ctrl"
    assert args.namespace("rnn_controller", "") == "/arm"
    assert args.enclave == "/enc"
    assert args.log_levels == {"": "DEBUG"}
    assert [(r.node, r.from_, r.to) for r in args.remaps][2:] == [
        (None, "joint_states", "/robot/joint_states"),
        ("ctrl", "~/commands", "/cmd"),
    ]


@pytest.mark.parametrize(
    "argv",
    [["--ros-args", "-p"], ["--ros-args", "-p", "novalue"], ["--ros-args", "--bogus"],
     ["--ros-args", "-r", ":=x"]],
)  # fmt: skip
def test_bad_ros_args(argv: list) -> None:
    with pytest.raises(ArgumentError):
        parse_ros_args(["prog", *argv])


def test_declare_typed_and_overridden() -> None:
    store = ParameterStore({"rate_hz": 250.0, "names": ["a", "b"], "empty": []})
    assert store.declare("rate_hz", 1000.0).value == 250.0
    assert store.declare("n", 7).type_ is ParameterType.INTEGER
    assert store.declare("names", ["x"]).value == ["a", "b"]
    assert store.declare("empty", [1.0]).value == []
    p = store.declare("limits", type_=ParameterType.DOUBLE_ARRAY)
    assert p.value is None and p.type_ is ParameterType.DOUBLE_ARRAY


def test_type_error_names_parameter_and_expected_type() -> None:
    store = ParameterStore({"rate_hz": 1000})  # -p rate_hz:=1000 is an INTEGER
    with pytest.raises(ParameterTypeError, match=r"'rate_hz' expects type DOUBLE, got INTEGER"):
        store.declare("rate_hz", 1000.0)
    store.declare("robot", "panda")
    with pytest.raises(ParameterTypeError, match=r"'robot' expects type STRING, got BOOL"):
        store.set("robot", True)


def test_validators_name_parameter() -> None:
    store = ParameterStore({"rate_hz": -1.0, "alpha": 2.0})
    with pytest.raises(ParameterValueError, match=r"'rate_hz' must be > 0"):
        store.declare("rate_hz", 1000.0, validators=[positive])
    with pytest.raises(ParameterValueError, match=r"'alpha' must be within \[0, 1\]"):
        store.declare("alpha", 0.5, validators=[in_range(0, 1)])
    store.declare("ro", 1, read_only=True)
    with pytest.raises(ParameterValueError, match="read-only"):
        store.set("ro", 2)


def test_params_file_errors(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("n:\n  ros__parameters:\n    v: [1, 2.5]\n")
    with pytest.raises(ParametersFileError, match="'v'"):
        resolve_overrides(
            parse_ros_args(["p", "--ros-args", "--params-file", str(bad)]).params, "/n"
        )
    with pytest.raises(ParametersFileError, match="cannot read"):
        resolve_overrides(
            parse_ros_args(["p", "--ros-args", "--params-file", str(tmp_path / "no")]).params, "/n"
        )
