"""Services on the DDS backend: wire bytes against rosbags' serializer (request/response types
registered from the .srv texts) plus rmw_cyclonedds's 16-byte request header, calls in one
process and between two, replies routed to the client that asked, calls from inside a
callback, and the service endpoints in ros_discovery_info."""

import struct
import threading

import pytest
from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import ros2_runtime as rt
from ros2_runtime.dds.graph import graph_reader
from ros2_runtime.msgs import SERVICE_TYPES, std_srvs
from ros2_runtime.msgs import rcl_interfaces as rcl
from ros2_runtime.msgs._srv import RequestHeader

from .helpers import NodeProcess

# The .srv texts (rcl_interfaces and std_srvs, jazzy), written out independently of our code.
SRV_TEXT = {
    "rcl_interfaces/srv/ListParameters": (
        "uint64 DEPTH_RECURSIVE=0\nstring[] prefixes\nuint64 depth",
        "rcl_interfaces/ListParametersResult result",
    ),
    "rcl_interfaces/srv/GetParameters": (
        "string[] names",
        "rcl_interfaces/ParameterValue[] values",
    ),
    "rcl_interfaces/srv/SetParameters": (
        "rcl_interfaces/Parameter[] parameters",
        "rcl_interfaces/SetParametersResult[] results",
    ),
    "rcl_interfaces/srv/SetParametersAtomically": (
        "rcl_interfaces/Parameter[] parameters",
        "rcl_interfaces/SetParametersResult result",
    ),
    "rcl_interfaces/srv/DescribeParameters": (
        "string[] names",
        "rcl_interfaces/ParameterDescriptor[] descriptors",
    ),
    "rcl_interfaces/srv/GetParameterTypes": ("string[] names", "uint8[] types"),
    "std_srvs/srv/Empty": ("", ""),
    "std_srvs/srv/Trigger": ("", "bool success\nstring message"),
    "std_srvs/srv/SetBool": ("bool data", "bool success\nstring message"),
}


def _key(ros_type: str, part: str) -> str:
    """rosbags' name for one half of a service (it knows messages only; the name is not on
    the wire)."""
    return ros_type.replace("/srv/", "/msg/") + "_" + part


def _typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, (req, rep) in SRV_TEXT.items():
        for part, text in (("Request", req), ("Response", rep)):
            text = text or "uint8 structure_needs_at_least_one_member"
            types.update(get_types_from_msg(text, _key(name, part)))
    ts.register(types)
    return ts


TS = _typestore()


def _value(type_: int, **kw: object) -> rcl.ParameterValue:
    return rcl.ParameterValue(type=type_, **kw)


# (service, request fields, response fields); both sides built from the same plain values.
SAMPLES = {
    "rcl_interfaces/srv/ListParameters": (
        {"prefixes": ["limits", "ä"], "depth": 2**64 - 1},
        {"result": rcl.ListParametersResult(names=["a.b", "c"], prefixes=["a"])},
    ),
    "rcl_interfaces/srv/GetParameters": (
        {"names": ["gain", "", "x" * 300]},
        {"values": [_value(3, double_value=-0.0),
                    _value(8, double_array_value=[1e308, float("inf"), 5e-324]),
                    _value(5, byte_array_value=[0, 255, 7]),
                    _value(9, string_array_value=["j1", "日本"]),
                    _value(7, integer_array_value=[-(2**63), 2**63 - 1]),
                    _value(6, bool_array_value=[True, False, True])]},
    ),
    "rcl_interfaces/srv/SetParameters": (
        {"parameters": [rcl.Parameter("gain", _value(3, double_value=7.5)),
                        rcl.Parameter("mode", _value(4, string_value="viability"))]},
        {"results": [rcl.SetParametersResult(True, ""), rcl.SetParametersResult(False, "no")]},
    ),
    "rcl_interfaces/srv/SetParametersAtomically": (
        {"parameters": []},
        {"result": rcl.SetParametersResult(False, "Trying to set a read-only parameter: r.")},
    ),
    "rcl_interfaces/srv/DescribeParameters": (
        {"names": ["gain"]},
        {"descriptors": [rcl.ParameterDescriptor(
            name="gain", type=3, description="[1/s]", additional_constraints="> 0",
            read_only=True, floating_point_range=[rcl.FloatingPointRange(0.0, 10.0, 0.5)]),
            rcl.ParameterDescriptor(name="n", type=2,
                                    integer_range=[rcl.IntegerRange(-5, 2**63 - 1, 2**64 - 1)])]},
    ),
    "rcl_interfaces/srv/GetParameterTypes": ({"names": ["a", "b"]}, {"types": [3, 9, 0]}),
    "std_srvs/srv/Empty": ({}, {}),
    "std_srvs/srv/Trigger": ({}, {"success": True, "message": "ok ✓"}),
    "std_srvs/srv/SetBool": ({"data": True}, {"success": False, "message": ""}),
}  # fmt: skip


def _theirs(value: object, ros_type: str) -> object:
    """The rosbags object with the same values as one of ours (recursively)."""
    from dataclasses import fields, is_dataclass

    import numpy as np

    cls = TS.types[ros_type]
    _, defs = TS.fielddefs[ros_type]
    kw = {}
    for (fname, desc), f in zip(defs, fields(value) if is_dataclass(value) else []):
        v = getattr(value, f.name)
        kind, rest = desc
        if kind.name == "NAME":
            v = _theirs(v, rest)
        elif kind.name == "SEQUENCE":
            sub = rest[0]
            if sub[0].name == "NAME":
                v = [_theirs(x, sub[1]) for x in v]
            elif sub[1][0] != "string":
                dtype = {"uint8": np.uint8, "byte": np.uint8, "int64": np.int64,
                         "float64": np.float64, "bool": np.bool_,
                         "uint64": np.uint64}[sub[1][0]]  # fmt: skip
                v = np.array(v, dtype=dtype)
        kw[fname] = v
    return cls(**kw)


@pytest.mark.parametrize("ros_type", sorted(SERVICE_TYPES))
@pytest.mark.parametrize("part", ["Request", "Response"])
def test_wire_bytes_are_rosbags_bytes_behind_the_request_header(ros_type: str, part: str) -> None:
    srv = SERVICE_TYPES[ros_type]
    req_kw, rep_kw = SAMPLES[ros_type]
    cls = srv.Request if part == "Request" else srv.Response
    msg = cls(**(req_kw if part == "Request" else rep_kw))
    key = _key(ros_type, part)
    theirs = bytes(TS.serialize_cdr(_theirs(msg, key), key))
    assert msg.serialize() == theirs
    assert cls.__idl_typename__.replace(".", "::") == (
        f"{ros_type.split('/')[0]}::srv::dds_::{ros_type.split('/')[2]}_{part}_"
    )
    guid, seq = 0xFEDC_BA98_7654_3210, 2**63 - 5
    if part == "Request":
        wire = srv.request_to_wire(msg, guid, seq)
    else:
        wire = srv.response_to_wire(msg, RequestHeader(guid=guid, seq=seq))
    wire_bytes = wire.serialize()
    # rmw_cyclonedds: encapsulation, then uint64 guid + int64 seq (LE), then the fields
    assert wire_bytes == theirs[:4] + struct.pack("<Qq", guid, seq) + theirs[4:]
    back = type(wire).deserialize(wire_bytes)
    assert (back.cdds_request_header.guid, back.cdds_request_header.seq) == (guid, seq)
    restored = (srv.request_from_wire if part == "Request" else srv.response_from_wire)(back)
    assert restored == msg


@pytest.fixture
def runtime():
    rt.init(["test"], backend="dds")
    yield rt
    rt.shutdown()


def test_in_process_call_async_call_and_done_callbacks(runtime) -> None:
    server = rt.create_node("adder")
    calls = []

    def on_set(request: object, response: object) -> object:
        calls.append(request.data)
        response.success = request.data
        response.message = f"got {request.data} #{len(calls)}"
        return response

    server.create_service(std_srvs.SetBool, "~/set", on_set)
    node = rt.create_node("caller", start_parameter_services=False)
    client = node.create_client(std_srvs.SetBool, "/adder/set")
    assert client.wait_for_service(timeout_sec=10.0)
    futures = [client.call_async(std_srvs.SetBool.Request(data=bool(i % 2))) for i in range(5)]
    seen = []
    futures[3].add_done_callback(lambda f: seen.append(f.result().message))
    assert rt.spin_until(lambda: all(f.done() for f in futures), timeout_sec=10.0)
    assert [f.result().success for f in futures] == [False, True, False, True, False]
    assert [f.result().message for f in futures] == [
        f"got {bool(i % 2)} #{i + 1}" for i in range(5)
    ]
    assert seen == ["got True #4"]
    late = []
    futures[0].add_done_callback(lambda f: late.append(f.done()))  # already done: called at once
    assert late == [True]
    with pytest.raises(TypeError, match="SetBool_Request"):
        client.call_async(std_srvs.Trigger.Request())


def test_service_callback_errors_are_logged_not_raised(runtime, capfd) -> None:
    served: list[str] = []

    def boom_cb(req, rep):
        served.append("boom")
        return 1 / 0

    def none_cb(req, rep):
        served.append("none")

    server = rt.create_node("broken")
    server.create_service(std_srvs.Trigger, "~/boom", boom_cb)
    server.create_service(std_srvs.Trigger, "~/none", none_cb)
    node = rt.create_node("caller2", start_parameter_services=False)
    boom = node.create_client(std_srvs.Trigger, "/broken/boom")
    none = node.create_client(std_srvs.Trigger, "/broken/none")
    assert boom.wait_for_service(60.0) and none.wait_for_service(60.0)
    f1 = boom.call_async(std_srvs.Trigger.Request())
    f2 = none.call_async(std_srvs.Trigger.Request())
    # Both requests served (however long a loaded machine takes), then a while for an answer
    # that must not come.
    assert rt.spin_until(lambda: len(served) == 2, timeout_sec=120.0), served
    rt.spin_until(lambda: f1.done() or f2.done(), timeout_sec=0.5)
    assert not f1.done() and not f2.done()
    err = capfd.readouterr().err
    assert "exception in service callback of '/broken/boom': ZeroDivisionError" in err
    assert "service callback of '/broken/none' returned NoneType" in err


def test_two_processes_call_and_call_from_inside_a_callback(runtime) -> None:
    node = rt.create_node("caller3", start_parameter_services=False)
    with NodeProcess() as peer:
        client = node.create_client(std_srvs.SetBool, "/robot/param_node/enable")
        assert client.wait_for_service(timeout_sec=20.0)
        rep = client.call(std_srvs.SetBool.Request(data=False), timeout_sec=10.0)
        assert rep == std_srvs.SetBool.Response(success=True, message="enabled was True")
        # a blocking call from inside a timer callback of the spinning executor
        answers = []

        def tick() -> None:
            if not answers:
                answers.append(client.call(std_srvs.SetBool.Request(data=True), timeout_sec=10.0))

        node.create_timer(0.01, tick)
        assert rt.spin_until(lambda: bool(answers), timeout_sec=20.0)
        assert answers[0].message == "enabled was False"
        # two clients of one service, concurrent: each gets the replies to its own requests
        get_a = node.create_client(rcl.GetParameters, "/robot/param_node/get_parameters")
        get_b = node.create_client(rcl.GetParameters, "/robot/param_node/get_parameters")
        assert get_a.wait_for_service(20.0) and get_b.wait_for_service(20.0)
        fa = [get_a.call_async(rcl.GetParameters.Request(names=["gain"])) for _ in range(3)]
        fb = [get_b.call_async(rcl.GetParameters.Request(names=["mode"])) for _ in range(3)]
        assert rt.spin_until(lambda: all(f.done() for f in fa + fb), timeout_sec=20.0)
        assert [f.result().values[0].double_value for f in fa] == [2.5] * 3
        assert [f.result().values[0].string_value for f in fb] == ["paper"] * 3
        # a thread calling while the main thread spins
        out = []
        thread = threading.Thread(
            target=lambda: out.append(get_a.call(rcl.GetParameters.Request(names=["steps"]), 10.0))
        )
        thread.start()
        assert rt.spin_until(lambda: bool(out), timeout_sec=20.0)
        thread.join()
        assert out[0].values[0].integer_value == 5
        lines, _ = peer.close()
    assert "APPLIED enabled=False" in lines and "APPLIED enabled=True" in lines
    # no server any more: wait_for_service gives up, call returns None (as rclpy)
    lone = node.create_client(std_srvs.Trigger, "/nobody/here")
    assert not lone.wait_for_service(timeout_sec=0.3)
    assert lone.call(std_srvs.Trigger.Request(), timeout_sec=0.3) is None


def test_service_endpoints_in_ros_discovery_info(runtime) -> None:
    """rmw's add_service_graph: the request reader and reply writer of each service are
    listed under the node (as readers / writers), so `ros2 service list` sees them."""
    node = rt.create_node("observer", start_parameter_services=False)
    participant = node.context.participant
    graph = graph_reader(participant)
    pubs = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
    subs = BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)
    names = ["describe_parameters", "get_parameter_types", "get_parameters", "list_parameters",
             "set_parameters", "set_parameters_atomically", "enable"]  # fmt: skip
    with NodeProcess() as peer:
        state: dict = {}

        def complete() -> bool:
            for s in graph.take(N=100):
                for n in getattr(s, "node_entities_info_seq", []):
                    if (n.node_namespace, n.node_name) == ("/robot", "param_node"):
                        state["readers"] = {bytes(g.data) for g in n.reader_gid_seq}
                        state["writers"] = {bytes(g.data) for g in n.writer_gid_seq}
            for e in pubs.take(N=1000):
                if hasattr(e, "topic_name"):
                    state.setdefault("pub", {})[e.topic_name] = (e.key.bytes, e.type_name)
            for e in subs.take(N=1000):
                if hasattr(e, "topic_name"):
                    state.setdefault("sub", {})[e.topic_name] = (e.key.bytes, e.type_name)
            want_sub = [f"rq/robot/param_node/{n}Request" for n in names]
            want_pub = [f"rr/robot/param_node/{n}Reply" for n in names]
            return (
                all(t in state.get("sub", {}) for t in want_sub)
                and all(t in state.get("pub", {}) for t in want_pub)
                and len(state.get("writers", ())) >= 9
            )

        assert rt.spin_until(complete, node, timeout_sec=20.0), state
        for n in names:
            gid, type_name = state["sub"][f"rq/robot/param_node/{n}Request"]
            assert gid in state["readers"], n
            assert type_name.endswith("_Request_") and "::srv::dds_::" in type_name
            gid, type_name = state["pub"][f"rr/robot/param_node/{n}Reply"]
            assert gid in state["writers"], n
            assert type_name.endswith("_Response_")
        peer.close()


def test_rclpy_adapter_delegates_services_and_parameter_hooks(monkeypatch) -> None:
    """On rclpy, services, clients and the hooks are rclpy's own: the adapter passes through
    (checked against the stand-in of rclpy's API in test_rclpy_backend.py)."""
    from .test_rclpy_backend import _install_fake_rclpy

    calls = _install_fake_rclpy(monkeypatch)
    monkeypatch.setenv("RNN_ROS_BACKEND", "rclpy")
    assert rt.init(["prog"]) == "rclpy"
    try:
        node = rt.create_node("ctrl", start_parameter_services=False)
        fake = calls["nodes"][0]
        assert fake.kw["start_parameter_services"] is False
        got: list = []
        fake.create_service = lambda *a, **kw: got.append(("service", a, kw)) or "srv"
        fake.create_client = lambda *a, **kw: got.append(("client", a, kw)) or "cli"
        fake.add_on_set_parameters_callback = lambda cb: got.append(("on_set", cb))
        fake.add_post_set_parameters_callback = lambda cb: got.append(("post_set", cb))
        srv_type, cb = object(), (lambda req, rep: rep)
        assert node.create_service(srv_type, "~/x", cb) == "srv"
        assert node.create_client(srv_type, "/ctrl/x", rt.qos_profile_default) == "cli"
        node.add_on_set_parameters_callback(print)
        node.add_post_set_parameters_callback(repr)
        assert got[0] == ("service", (srv_type, "~/x", cb), {})
        assert got[1][:2] == ("client", (srv_type, "/ctrl/x"))
        assert got[1][2]["qos_profile"]["depth"] == 10
        assert got[2:] == [("on_set", print), ("post_set", repr)]
    finally:
        rt.shutdown()


def test_a_reply_waiting_for_its_client_never_stalls_the_node(runtime) -> None:
    """While the client's reply reader is not matched yet ("maybe"), the reply is queued and
    the node's timers go on; it goes out once matched, or is dropped after reply_wait_s."""
    server = rt.create_node("patient")
    ticks = []
    server.create_timer(0.002, lambda: ticks.append(1))
    service = server.create_service(std_srvs.Trigger, "~/t", lambda req, rep: rep)
    state = ["maybe"]
    service._client_state = lambda writer: state[0]
    node = rt.create_node("impatient", start_parameter_services=False)
    client = node.create_client(std_srvs.Trigger, "/patient/t")
    assert client.wait_for_service(10.0)
    future = client.call_async(std_srvs.Trigger.Request())
    assert rt.spin_until(lambda: bool(service.pending), timeout_sec=10.0)
    n0 = len(ticks)
    rt.spin_until(lambda: len(ticks) >= n0 + 20, timeout_sec=10.0)
    assert len(ticks) >= n0 + 20 and not future.done()  # timers ran, reply held back
    state[0] = "yes"
    assert rt.spin_until(future.done, timeout_sec=10.0)
    assert service.pending == [] and service.dropped_replies == 0
    state[0] = "maybe"
    service.reply_wait_s = 0.05
    lost = client.call_async(std_srvs.Trigger.Request())
    assert rt.spin_until(lambda: service.dropped_replies == 1, timeout_sec=10.0)
    assert service.pending == [] and not lost.done()


def test_call_from_a_callback_to_a_service_of_the_same_executor(runtime) -> None:
    """The executor is blocked in the caller's callback; the service it would have served
    is served from inside the waiting call (same thread), so no deadlock."""
    server = rt.create_node("local_server")
    threads = []

    def on_trigger(req: object, rep: object) -> object:
        threads.append(threading.get_ident())
        rep.success, rep.message = True, "served"
        return rep

    server.create_service(std_srvs.Trigger, "~/go", on_trigger)
    node = rt.create_node("local_caller", start_parameter_services=False)
    client = node.create_client(std_srvs.Trigger, "/local_server/go")
    got = []

    def tick() -> None:
        if not got:
            got.append(client.call(std_srvs.Trigger.Request(), timeout_sec=10.0))

    node.create_timer(0.01, tick)
    assert rt.spin_until(lambda: bool(got), timeout_sec=20.0)
    assert got[0] is not None and got[0].message == "served"
    assert threads == [threading.get_ident()]  # served in the executor's thread
