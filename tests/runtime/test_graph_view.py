"""ros2_runtime.graph on the DDS backend: which nodes publish or subscribe a topic and which
nodes there are, for nodes of this process and of another one, and a node of another process
that goes away leaves the view."""

import subprocess
import sys
import textwrap

import pytest

import ros2_runtime as rt
from node_suite import wait_until
from ros2_runtime.graph import graph_view
from ros2_runtime.msgs import String


@pytest.fixture
def runtime():
    rt.init(["test"], backend="dds", install_signal_handlers=False)
    yield
    rt.shutdown()


PEER = textwrap.dedent(
    """
    import sys
    import ros2_runtime as rt
    from ros2_runtime.msgs import String
    rt.init(["peer"], backend="dds", install_signal_handlers=False)
    node = rt.create_node("gv_remote", namespace="/gv")
    node.create_publisher(String, "/gv_out", 10)
    node.create_subscription(String, "/gv_in", lambda m: None, 10)
    print("READY", flush=True)
    sys.stdin.readline()
    rt.shutdown()
    """
)


def test_local_and_remote_endpoints_by_node(runtime) -> None:
    a = rt.create_node("gv_local_pub")
    b = rt.create_node("gv_local_sub")
    a.create_publisher(String, "/gv_in", 10)
    b.create_subscription(String, "/gv_out", lambda m: None, 10)
    view = graph_view(a)
    assert graph_view(b) is view  # one view per participant
    peer = subprocess.Popen(
        [sys.executable, "-c", PEER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert peer.stdout is not None and peer.stdout.readline().strip() == "READY"
        assert wait_until(lambda: view.publishers("/gv_out") == ["/gv/gv_remote"], [a, b], 20)
        assert view.publishers("/gv_in") == ["/gv_local_pub"]
        assert view.subscribers("/gv_out") == ["/gv_local_sub"]
        assert view.subscribers("/gv_in") == ["/gv/gv_remote"]
        assert "/gv_in" in view.subscribed_topics("/gv/gv_remote")
        assert "/gv_out" in view.subscribed_topics("/gv_local_sub")
        names = view.node_names()
        assert {"/gv/gv_remote", "/gv_local_pub", "/gv_local_sub"} <= set(names)
    finally:
        assert peer.stdin is not None
        peer.stdin.close()
        peer.wait(timeout=20)
    # A clean exit says goodbye: the remote node and its endpoints leave the view.
    assert wait_until(lambda: "/gv/gv_remote" not in view.node_names(), [a, b], 20)
    assert view.publishers("/gv_out") == []
