"""The standard parameter services of every node, with rclpy's semantics: a client written with
plain cyclonedds and its own types (sharing none of the project's code) against a node
process, bytes as rmw_cyclonedds would send them; ``ros2-dds param`` as a subprocess;
rejected sets (wrong type, read-only, out of range, vetoed) change nothing; atomic sets are
all or nothing; /parameter_events carries declarations and changes; descriptors report
ranges; list_parameters' prefix/depth rules."""

import math
import os
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field

import pytest
import yaml
from cyclonedds.core import (
    InstanceState,
    Policy,
    Qos,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import annotations as annotate
from cyclonedds.idl import types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import ros2_runtime as rt

from .helpers import NodeProcess

NODE = "/robot/param_node"


# -- a plain-cyclonedds client: its own IDL types --------------------------------------------
# The member names follow the .msg files (and rmw_cyclonedds's header struct): between two
# cyclonedds-python participants Cyclone also checks XTypes assignability, names included
# (ROS 2's rmw sends no type information, so against it the type name alone decides).


@dataclass
@annotate.final
class Hdr(IdlStruct, typename="cdds_request_header_t"):
    guid: t.uint64 = 0
    seq: t.int64 = 0


@dataclass
@annotate.final
class PValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: t.uint8 = 0
    bool_value: bool = False
    integer_value: t.int64 = 0
    double_value: t.float64 = 0.0
    string_value: str = ""
    byte_array_value: t.sequence[t.uint8] = field(default_factory=list)
    bool_array_value: t.sequence[bool] = field(default_factory=list)
    integer_array_value: t.sequence[t.int64] = field(default_factory=list)
    double_array_value: t.sequence[t.float64] = field(default_factory=list)
    string_array_value: t.sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class Param(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: PValue = field(default_factory=PValue)


@dataclass
@annotate.final
class SetResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
@annotate.final
class GetReq(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    cdds_request_header: Hdr = field(default_factory=Hdr)
    names: t.sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class GetRep(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    cdds_request_header: Hdr = field(default_factory=Hdr)
    values: t.sequence[PValue] = field(default_factory=list)


@dataclass
@annotate.final
class SetReq(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    cdds_request_header: Hdr = field(default_factory=Hdr)
    parameters: t.sequence[Param] = field(default_factory=list)


@dataclass
@annotate.final
class SetRep(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    cdds_request_header: Hdr = field(default_factory=Hdr)
    results: t.sequence[SetResult] = field(default_factory=list)


def _rmw_qos(user_data: bytes) -> Qos:
    """rmw_qos_profile_parameters as rmw_cyclonedds's create_readwrite_qos makes it."""
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(infinite=True)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(1000),
        Policy.WriterDataLifecycle(autodispose=False),
        Policy.DataRepresentation(use_cdrv0_representation=True),
        Policy.Userdata(data=user_data),
    )


def _cdr_strings(items: list[str], offset: int) -> bytes:
    """string[] in XCDR1 (offset = position after the 4-byte encapsulation header)."""
    out = struct.pack("<I", len(items))
    pos = offset + 4
    for s in items:
        pad = -pos % 4
        raw = s.encode() + b"\0"
        out += b"\0" * pad + struct.pack("<I", len(raw)) + raw
        pos += pad + 4 + len(raw)
    return out


class PlainClient:
    """One service client the way rmw_cyclonedds builds it, with plain cyclonedds."""

    def __init__(self, dp: DomainParticipant, service: str, req: type, rep: type, n: int) -> None:
        ud = "clientid=" + ".".join(f"{b:x}" for b in dp.guid.bytes[:12]) + f".0.0.0.{n:x};"
        qos = _rmw_qos(ud.encode())
        self.writer = DataWriter(dp, Topic(dp, f"rq{service}Request", req), qos)
        self.reader = DataReader(dp, Topic(dp, f"rr{service}Reply", rep), qos)
        self.guid = self.writer.get_instance_handle() & (2**64 - 1)
        self.waitset = WaitSet(dp)
        self.waitset.attach(
            ReadCondition(self.reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        )

    def wait_matched(self, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (self.writer.get_publication_matched_status().current_count
                    and self.reader.get_subscription_matched_status().current_count):  # fmt: skip
                return True
            time.sleep(0.01)
        return False

    def call(self, request: IdlStruct, seq: int, timeout: float = 10.0) -> IdlStruct:
        self.writer.write(request)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.waitset.wait(duration(milliseconds=100))
            for sample in self.reader.take(N=16):
                hdr = getattr(sample, "cdds_request_header", None)
                if hdr is not None and (hdr.guid, hdr.seq) == (self.guid, seq):
                    return sample
        raise AssertionError(f"no reply to seq {seq}")


TS = get_typestore(Stores.ROS2_JAZZY)
TS.register(
    get_types_from_msg(
        "rcl_interfaces/ParameterValue[] values", "rcl_interfaces/msg/GetParameters_Response"
    )  # fmt: skip
)


def test_plain_cyclonedds_client_gets_and_sets_parameters_of_a_node_process() -> None:
    with NodeProcess() as peer:
        dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
        get = PlainClient(dp, f"/{NODE.strip('/')}/get_parameters", GetReq, GetRep, 1)
        put = PlainClient(dp, f"/{NODE.strip('/')}/set_parameters", SetReq, SetRep, 2)
        assert get.wait_matched() and put.wait_matched()

        names = ["gain", "mode", "joints", "limits.upper", "ids", "enabled"]
        request = GetReq(Hdr(get.guid, 1), names)
        wire = request.serialize()
        # what rmw_cyclonedds sends: CDR_LE header, uint64 guid, int64 seq, then string[] names
        assert wire == b"\x00\x01\x00\x00" + struct.pack("<Qq", get.guid, 1) + _cdr_strings(
            names, 16
        )
        reply = get.call(request, 1)
        raw = reply.serialize()
        assert raw[4:20] == struct.pack("<Qq", get.guid, 1)  # the header comes back as sent
        theirs = TS.deserialize_cdr(raw[:4] + raw[20:], "rcl_interfaces/msg/GetParameters_Response")
        v = theirs.values
        assert [x.type for x in v] == [3, 4, 9, 8, 7, 1]
        assert v[0].double_value == 2.5 and v[1].string_value == "paper"
        assert v[2].string_array_value == ["j1", "j2"]
        assert list(v[3].double_array_value) == [1.0, 2.0]
        assert list(v[4].integer_array_value) == [1, 2, 3] and v[5].bool_value is True

        params = [
            Param("gain", PValue(type=3, double_value=4.0)),
            Param("rate_hz", PValue(type=3, double_value=1.0)),  # read-only
            Param("steps", PValue(type=3, double_value=7.0)),  # INTEGER, not DOUBLE
            Param("steps", PValue(type=2, integer_value=101)),  # outside [1, 100]
            Param("nope", PValue(type=2, integer_value=1)),  # undeclared
        ]
        results = put.call(SetReq(Hdr(put.guid, 2), params), 2).results
        assert [r.successful for r in results] == [True, False, False, False, False]
        assert results[1].reason == "Trying to set a read-only parameter: rate_hz."
        assert "expects type INTEGER, got DOUBLE" in results[2].reason
        assert "within [1, 100]" in results[3].reason
        assert "undeclared" in results[4].reason
        after = get.call(GetReq(Hdr(get.guid, 3), ["gain", "rate_hz", "steps"]), 3).values
        assert [after[0].double_value, after[1].double_value, after[2].integer_value] == [
            4.0, 1000.0, 5,
        ]  # fmt: skip
        # an undeclared name empties the whole answer (rclpy's ParameterService)
        assert get.call(GetReq(Hdr(get.guid, 4), ["gain", "nope"]), 4).values == []
        lines, _ = peer.close()
    assert [x for x in lines if x.startswith("APPLIED")] == ["APPLIED gain=4.0"]


def cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ros2_runtime.cli", *args],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


@pytest.fixture(scope="module")
def node_process():
    with NodeProcess() as peer:
        yield peer
        peer.close()


@pytest.mark.slow  # > 10 s on a loaded 2-core machine (one process per call)
def test_cli_param_list_get(node_process) -> None:
    out = cli("param", "list", NODE, "--timeout", "20")
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "  enabled", "  gain", "  gain_limit", "  ids", "  joints", "  limits.lower",
        "  limits.upper", "  mode", "  rate_hz", "  steps", "  use_sim_time",
    ]  # fmt: skip
    out = cli("param", "list", "--param-type", "--param-prefixes", "limits", "--spin-time", "3")
    assert f"{NODE}:" in out.stdout.splitlines()
    assert "  limits.lower (type: double array)" in out.stdout.splitlines()
    assert "  gain (type: double)" not in out.stdout.splitlines()
    assert cli("param", "get", NODE, "gain", "--timeout", "20").stdout == "Double value is: 2.5\n"
    assert cli("param", "get", NODE, "joints").stdout == "String values are: ['j1', 'j2']\n"
    assert cli("param", "get", NODE, "steps", "--hide-type").stdout == "5\n"
    missing = cli("param", "get", NODE, "nope")
    assert (missing.returncode, missing.stderr.splitlines()[-1]) == (1, "Parameter not set")


def test_cli_param_describe(node_process) -> None:
    out = cli("param", "describe", NODE, "gain", "rate_hz", "steps", "mode", "--timeout", "20")
    assert out.stdout.splitlines() == [
        "Parameter name: gain", "  Type: double", "  Description: proportional gain [1/s]",
        "  Constraints:", "    Min value: 0.0", "    Max value: 10.0",
        "Parameter name: rate_hz", "  Type: double", "  Constraints:", "    Read only: true",
        "    Min value: 5e-324", "    Max value: inf", "    Additional constraints: > 0",
        "Parameter name: steps", "  Type: integer", "  Constraints:", "    Min value: 1",
        "    Max value: 100",
        "Parameter name: mode", "  Type: string", "  Constraints:",
        "    Additional constraints: one of ['paper', 'viability']",
    ]  # fmt: skip
    gone = cli("param", "get", "/robot/nobody", "gain", "--timeout", "0.5")
    assert (gone.returncode, gone.stderr.splitlines()[-1]) == (1, "Node not found")


@pytest.mark.slow  # > 10 s on a loaded 2-core machine (one process per call)
def test_cli_param_set_and_dump(node_process) -> None:
    rejected = [
        ("gain", "abc", "Setting parameter failed: parameter 'gain' expects type DOUBLE, got"),
        ("gain", "9.0", "Setting parameter failed: gain 9.0 above gain_limit 8.0"),  # vetoed
        ("rate_hz", "10.0", "Setting parameter failed: Trying to set a read-only parameter"),
    ]  # (range, one_of, INTEGER vs DOUBLE: test_plain_cyclonedds_client…, test_store…)
    for name, value, message in rejected:
        out = cli("param", "set", NODE, name, value, "--timeout", "20")
        assert out.returncode == 0 and out.stdout == "", out  # as ros2 param set
        assert out.stderr.splitlines()[-1].startswith(message), (name, value, out.stderr)
    out = cli("param", "set", NODE, "gain", "7.25")
    assert out.stdout == "Set parameter successful\n", out.stderr
    assert cli("param", "set", NODE, "limits.upper", "[3.0, 4.5]").stdout.startswith("Set")
    out = cli("param", "dump", NODE)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"{NODE}:\n  ros__parameters:\n")
    dumped = yaml.safe_load(out.stdout)[NODE]["ros__parameters"]
    assert dumped == {
        "enabled": True, "gain": 7.25, "gain_limit": 8.0, "ids": [1, 2, 3],
        "joints": ["j1", "j2"], "limits": {"lower": [-1.0, -2.0], "upper": [3.0, 4.5]},
        "mode": "paper", "rate_hz": 1000.0, "steps": 5, "use_sim_time": False,
    }  # fmt: skip


@pytest.mark.slow  # > 10 s on a loaded 2-core machine (one process per call)
def test_cli_service_list_type(node_process) -> None:
    out = cli("service", "list", "-t", "--spin-time", "3").stdout.splitlines()
    for name, srv in [("get_parameters", "GetParameters"), ("set_parameters", "SetParameters"),
                      ("list_parameters", "ListParameters"),
                      ("describe_parameters", "DescribeParameters"),
                      ("get_parameter_types", "GetParameterTypes"),
                      ("set_parameters_atomically", "SetParametersAtomically")]:  # fmt: skip
        assert f"{NODE}/{name} [rcl_interfaces/srv/{srv}]" in out
    assert f"{NODE}/enable [std_srvs/srv/SetBool]" in out
    assert cli("service", "type", f"{NODE}/enable").stdout == "std_srvs/srv/SetBool\n"
    assert cli("service", "type", "/no/such").returncode == 1


def test_cli_service_call(node_process) -> None:
    out = cli("service", "call", f"{NODE}/get_parameter_types",
              "rcl_interfaces/srv/GetParameterTypes", "{names: [gain, joints, ids]}")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "requester: making request: rcl_interfaces.srv.GetParameterTypes_Request(names=" in (
        out.stdout
    )
    assert "response:\nrcl_interfaces.srv.GetParameterTypes_Response(types=[3, 9, 7])" in (
        out.stdout
    )
    out = cli("service", "call", f"{NODE}/set_parameters_atomically",
              "rcl_interfaces/srv/SetParametersAtomically",
              "{parameters: [{name: steps, value: {type: 2, integer_value: 9}},"
              " {name: rate_hz, value: {type: 3, double_value: 1.0}}]}")  # fmt: skip
    assert "SetParametersResult(successful=False, reason='Trying to set a read-only" in (
        out.stdout
    ), out.stderr
    assert cli("param", "get", NODE, "steps", "--hide-type").stdout == "5\n"  # all or nothing
    bad = cli("service", "call", f"{NODE}/enable", "std_srvs/srv/Nope")
    assert bad.returncode == 1 and "The passed service type is invalid" in bad.stderr


# -- in-process: semantics, events, hooks ----------------------------------------------------


@pytest.fixture
def runtime():
    rt.init(["test"], backend="dds")
    yield rt
    rt.shutdown()


def _call(node: object, srv_name: str, ros_type: str, **fields_: object) -> object:
    srv = rt.get_service_type(ros_type)
    client = node.create_client(srv, srv_name)
    assert client.wait_for_service(10.0)
    future = client.call_async(srv.Request(**fields_))
    assert rt.spin_until(future.done, timeout_sec=10.0)
    return future.result()


def test_events_on_declaration_and_change_and_atomic_sets(runtime) -> None:
    from ros2_runtime.msgs import rcl_interfaces as rcl

    listener = rt.create_node("listener", start_parameter_services=False)
    events: list = []
    listener.create_subscription(rcl.ParameterEvent, "/parameter_events", events.append,
                                 rt.qos_profile_default.with_(depth=1000))  # fmt: skip
    node = rt.create_node("tuned", namespace="/arm")
    node.declare_parameter("alpha", 1.0, validators=[rt.positive])
    node.declare_parameter("beta", 2, validators=[rt.in_range(0, 5)])
    node.declare_parameter("names", ["a"], read_only=True)
    assert rt.spin_until(lambda: len(events) >= 4, timeout_sec=10.0)
    declared = [(e.node, [p.name for p in e.new_parameters]) for e in events]
    assert declared[:4] == [("/arm/tuned", ["use_sim_time"]), ("/arm/tuned", ["alpha"]),
                            ("/arm/tuned", ["beta"]), ("/arm/tuned", ["names"])]  # fmt: skip
    events.clear()
    P = rcl.Parameter
    V = rcl.ParameterValue
    good = [P("alpha", V(type=3, double_value=0.5)), P("beta", V(type=2, integer_value=4))]
    bad = good[:1] + [P("beta", V(type=2, integer_value=6))]
    for params, ok in ((bad, False), (good, True)):
        rep = _call(listener, "/arm/tuned/set_parameters_atomically",
                    "rcl_interfaces/srv/SetParametersAtomically", parameters=params)  # fmt: skip
        assert rep.result.successful is ok, rep.result
        if not ok:
            assert "must be within [0, 5]" in rep.result.reason
            assert (node.get_parameter("alpha").value, node.get_parameter("beta").value) == (1.0, 2)
    assert (node.get_parameter("alpha").value, node.get_parameter("beta").value) == (0.5, 4)
    assert rt.spin_until(lambda: len(events) >= 1, timeout_sec=10.0)
    # events[0] is the atomic set (checked next); an event of the rejected set would have come
    # first, and the local set below must be events[1]: no sleep needed to see there is none.
    changed = {p.name: p.value for p in events[0].changed_parameters}
    assert changed["alpha"].type == 3 and changed["alpha"].double_value == 0.5
    assert changed["beta"].type == 2 and changed["beta"].integer_value == 4
    assert events[0].stamp.sec > 0 and events[0].new_parameters == []
    # a local set is announced too
    node.set_parameter("alpha", 3.0)
    assert rt.spin_until(lambda: len(events) >= 2, timeout_sec=10.0)
    assert len(events) == 2 and events[1].changed_parameters[0].value.double_value == 3.0
    # the other read services
    types = _call(listener, "/arm/tuned/get_parameter_types",
                  "rcl_interfaces/srv/GetParameterTypes", names=["alpha", "names"])  # fmt: skip
    assert list(types.types) == [3, 9]
    none = _call(listener, "/arm/tuned/get_parameter_types",
                 "rcl_interfaces/srv/GetParameterTypes", names=["alpha", "zzz"])  # fmt: skip
    assert list(none.types) == []
    desc = _call(
        listener,
        "/arm/tuned/describe_parameters",
        "rcl_interfaces/srv/DescribeParameters",
        names=["alpha", "beta", "names"],
    )
    d_alpha, d_beta, d_names = desc.descriptors
    assert d_alpha.floating_point_range[0].from_value == 5e-324
    assert math.isinf(d_alpha.floating_point_range[0].to_value) and not d_alpha.integer_range
    assert (d_beta.integer_range[0].from_value, d_beta.integer_range[0].to_value) == (0, 5)
    assert d_names.read_only and d_names.type == 9 and not d_names.dynamic_typing
    listed = _call(listener, "/arm/tuned/list_parameters", "rcl_interfaces/srv/ListParameters")
    assert sorted(listed.result.names) == ["alpha", "beta", "names", "use_sim_time"]


def test_on_set_callback_vets_and_post_set_is_told_after(runtime) -> None:
    from ros2_runtime.msgs import SetParametersResult

    node = rt.create_node("hooked")
    node.declare_parameter("kp", 1.0)
    node.declare_parameter("ki", 0.0)
    seen_vet: list = []
    applied: list = []

    def vet(params: list) -> object:
        seen_vet.append([(p.name, p.value) for p in params])
        # the store still holds the old values while vetting
        assert node.get_parameter("kp").value in (1.0, 2.0)
        kp = {p.name: p.value for p in params}.get("kp", node.get_parameter("kp").value)
        return SetParametersResult(successful=kp < 5.0, reason="kp must stay below 5")

    node.add_on_set_parameters_callback(vet)
    node.add_post_set_parameters_callback(
        lambda ps: applied.append([(p.name, p.value) for p in ps])
    )
    store = node.parameter_store
    assert store.set_atomically([("kp", 2.0), ("ki", 0.5)]).successful
    result = store.set_atomically([("kp", 7.0), ("ki", 0.1)])
    assert (result.successful, result.reason) == (False, "kp must stay below 5")
    assert (node.get_parameter("kp").value, node.get_parameter("ki").value) == (2.0, 0.5)
    assert seen_vet == [[("kp", 2.0), ("ki", 0.5)], [("kp", 7.0), ("ki", 0.1)]]
    assert applied == [[("kp", 2.0), ("ki", 0.5)]]
    with pytest.raises(rt.ParameterValueError, match="kp must stay below 5"):
        node.set_parameter("kp", 9.0)

    def broken(params: list) -> object:
        raise RuntimeError("boom")

    node.remove_on_set_parameters_callback(vet)
    node.add_on_set_parameters_callback(broken)
    result = store.set_atomically([("ki", 1.0)])
    assert not result.successful and "RuntimeError: boom" in result.reason
    assert node.get_parameter("ki").value == 0.5


def test_store_reports_ranges_of_its_validators() -> None:
    from ros2_runtime.params import ParameterStore

    store = ParameterStore()
    store.declare("d", 1.0, validators=[rt.in_range(-1.5, 2.5)])
    store.declare("dp", 1.0, validators=[rt.positive])
    store.declare("i", 3, validators=[rt.in_range(0.5, 7.9)])
    store.declare("ip", 3, validators=[rt.positive])
    store.declare("arr", [1.0], validators=[rt.in_range(0.0, 1.0)])
    store.declare("s", "a", validators=[rt.one_of("a", "b"), rt.not_empty])
    assert store.describe("d").floating_point_range == (-1.5, 2.5, 0.0)
    assert store.describe("dp").floating_point_range == (5e-324, math.inf, 0.0)
    assert store.describe("i").integer_range == (1, 7, 0)
    assert store.describe("ip").integer_range == (1, 2**63 - 1, 0)
    arr = store.describe("arr")
    assert arr.floating_point_range is None and arr.integer_range is None
    assert arr.additional_constraints == "each element within [0.0, 1.0]"
    assert store.describe("s").additional_constraints == "one of ['a', 'b']; not empty"
    reason = store.set_atomically([("s", "c")]).reason
    assert reason == "parameter 's' must be one of ['a', 'b'], got 'c'"
    assert store.get("s").value == "a"
    # the reported range admits exactly what the validator admits (at and beyond the edges)
    for name, values in (("d", [-1.5, 2.5, -1.6, 2.6]), ("i", [0, 1, 7, 8]),
                         ("dp", [0.0, 5e-324, -1.0]), ("ip", [0, 1, -1])):  # fmt: skip
        d = store.describe(name)
        lo, hi, _ = d.floating_point_range or d.integer_range
        for v in values:
            ok = store.set_atomically([(name, v)]).successful
            assert ok == (lo <= v <= hi), (name, v)


@pytest.mark.parametrize(
    ("prefixes", "depth", "names", "prefix_list"),
    [
        ([], 0, ["a", "b.c", "b.d.e", "f.g"], ["b", "b.d", "f"]),
        ([], 1, ["a"], []),
        ([], 2, ["a", "b.c", "f.g"], ["b", "f"]),
        (["b"], 0, ["b.c", "b.d.e"], ["b", "b.d"]),
        (["b"], 1, ["b.c"], ["b"]),
        (["b.d"], 0, ["b.d.e"], ["b.d"]),
        (["a", "f"], 1, ["a", "f.g"], ["f"]),
        (["b.c"], 1, ["b.c"], ["b"]),
        (["x"], 0, [], []),
    ],
)
def test_list_parameters_prefix_and_depth_rules(
    prefixes: list, depth: int, names: list, prefix_list: list
) -> None:
    """Expected values worked out by hand from rclpy's Node.list_parameters."""
    from ros2_runtime.dds.param_services import list_parameters

    assert list_parameters(["a", "b.c", "b.d.e", "f.g"], prefixes, depth) == (names, prefix_list)


@pytest.mark.slow
@pytest.mark.integration
def test_a_node_shell_offers_its_parameters_while_it_waits_for_peers() -> None:
    """The real trajectory_publisher (no peers, so it waits for them): ros2 param reaches it."""
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("trajectory_publisher"))
    scenario = str(Path(__file__).resolve().parents[2] / "scenarios" / "puma_butterfly.yaml")
    args = [exe, "--ros-args", "--params-file", scenario, "-p", "match_timeout:=60.0"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        node = "/trajectory_publisher"
        out = cli("param", "get", node, "match_timeout", "--timeout", "30")
        assert out.stdout == "Double value is: 60.0\n", out.stderr
        names = cli("param", "list", node).stdout.split()
        assert {"lockstep", "match_timeout", "path", "publish_rate_hz", "use_sim_time"} <= set(
            names
        )
        out = cli("param", "describe", node, "lockstep")
        assert "  Type: boolean" in out.stdout and "    Read only: true" in out.stdout
        out = cli("param", "set", node, "lockstep", "false")
        assert "Setting parameter failed: Trying to set a read-only parameter: lockstep." in (
            out.stderr
        )
        assert cli("param", "get", node, "lockstep").stdout == "Boolean value is: True\n"
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["service", "call", "/x", "std_srvs/srv/SetBool", "{data:[}"], "ros2-dds: invalid YAML"),
        (
            ["service", "call", "/x", "std_srvs/srv/SetBool", "{nofield: 1}"],
            "Failed to populate field: SetBool_Request has no field 'nofield'",
        ),
        (
            ["service", "call", "/x", "std_srvs/srv/SetBool", "-r", "0"],
            "rate must be greater than zero",
        ),
        (["service", "call", "/x", "pkg/srv/Unknown"], "The passed service type is invalid"),
        (["param", "list", "--filter", "(", "--spin-time", "0"], "invalid --filter regex '('"),
    ],
)
def test_cli_bad_input_is_one_line(args: list, message: str) -> None:
    out = cli(*args)
    err = [ln for ln in out.stderr.splitlines() if "[INFO]" not in ln]
    assert out.returncode == 1 and len(err) == 1 and err[0].startswith(message), out.stderr
