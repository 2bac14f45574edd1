"""The transmit socket buffer the runtime asks Cyclone for (ros2_runtime/dds/config.py,
TRANSMIT_XML) is what the participant's sockets get: Linux doubles the request up to
net.core.wmem_max, so every UDP socket of a participant ends up with twice min(1 MiB,
wmem_max), above the kernel's per-neighbour queue (unres_qlen_bytes) that filled the default
buffer during a network cut. Checked in a child process, whose only UDP sockets are its
participant's."""

import subprocess
import sys
import textwrap
from pathlib import Path

CHILD = textwrap.dedent(
    """
    import os, socket
    import ros2_runtime as rt
    rt.init(["child"], backend="dds", install_signal_handlers=False)
    node = rt.create_node("sndbuf_probe")
    for fd in os.listdir("/proc/self/fd"):
        try:
            if not os.readlink(f"/proc/self/fd/{fd}").startswith("socket:"):
                continue
            s = socket.socket(fileno=os.dup(int(fd)))
        except OSError:
            continue
        try:
            if s.type == socket.SOCK_DGRAM:
                print(s.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF))
        finally:
            s.close()
    rt.shutdown()
    """
)


def test_participant_sockets_get_the_requested_send_buffer() -> None:
    wmem_max = int(Path("/proc/sys/net/core/wmem_max").read_text())
    out = subprocess.run(
        [sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60, check=True
    ).stdout.split()
    sizes = [int(v) for v in out]
    assert sizes, "no UDP socket found"
    expected = 2 * min(1 << 20, wmem_max)
    assert sizes == [expected] * len(sizes), (sizes, expected)
    assert expected > int(Path("/proc/sys/net/ipv4/neigh/default/unres_qlen_bytes").read_text())
