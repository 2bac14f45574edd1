"""LOCALHOST mode sends nothing off loopback: a raw-socket capture (AF_PACKET, like tcpdump)
on every non-loopback interface while two processes exchange data must see no RTPS packet,
no packet to the SPDP multicast group and no IGMP.

Checked twice: in the test environment (CYCLONEDDS_URI bound to 127.0.0.1) and with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone (rmw_cyclonedds's XML, no interface chosen).
"""

import ipaddress
import os
import socket
import struct
import threading
import time

import pytest

from .helpers import Peer

ETH_P_ALL = 0x0003


def _interfaces() -> list[str]:
    return [name for _, name in socket.if_nameindex() if name != "lo"]


class Capture:
    def __init__(self, ifaces: list[str]) -> None:
        self.socks = []
        for name in ifaces:
            s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
            s.bind((name, 0))
            s.settimeout(0.05)
            self.socks.append((name, s))
        self.hits: list[str] = []
        self.frames = 0
        self.mirrored = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _classify(self, iface: str, frame: bytes) -> None:
        self.frames += 1
        if len(frame) < 34 or struct.unpack("!H", frame[12:14])[0] != 0x0800:
            return
        ihl = (frame[14] & 0x0F) * 4
        proto = frame[23]
        dst = socket.inet_ntoa(frame[30:34])
        src = socket.inet_ntoa(frame[26:30])
        if src.startswith("127.") and dst.startswith("127."):
            # A loopback datagram shown on a mirror device (an ifb attached to lo by tc, as
            # some sandboxes do): 127.0.0.0/8 never leaves the host, whatever device shows it.
            self.mirrored += 1
            return
        if proto == 2:
            self.hits.append(f"{iface}: IGMP to {dst}")
        elif ipaddress.ip_address(dst).is_multicast:  # SPDP's default group is in 239/8
            self.hits.append(f"{iface}: multicast to {dst}")
        elif proto == 17 and frame[14 + ihl + 8 : 14 + ihl + 12] == b"RTPS":
            self.hits.append(f"{iface}: RTPS to {dst}")

    def _run(self) -> None:
        while not self._stop.is_set():
            for name, s in self.socks:
                try:
                    frame = s.recv(65535)
                except (TimeoutError, socket.timeout):
                    continue
                except OSError:  # interface down (ENETDOWN): nothing can leave through it
                    continue
                self._classify(name, frame)

    def __enter__(self) -> "Capture":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        for _, s in self.socks:
            s.close()


def _can_capture() -> bool:
    try:
        socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL)).close()
    except (PermissionError, OSError, AttributeError):
        return False
    return True


@pytest.mark.skipif(not _can_capture(), reason="raw packet capture needs root (CAP_NET_RAW)")
@pytest.mark.skipif(not _interfaces(), reason="no non-loopback interface to watch")
@pytest.mark.parametrize("mode", ["test_env_loopback_xml", "localhost_range_only", "off"])
def test_localhost_mode_sends_nothing_off_loopback(mode: str) -> None:
    """... and with ROS_AUTOMATIC_DISCOVERY_RANGE=OFF two processes do not even find each
    other (rmw's unique domain tag), while still sending nothing off loopback."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF" if mode == "off" else "LOCALHOST"
    if mode != "test_env_loopback_xml":
        env.pop("CYCLONEDDS_URI", None)
    if mode == "off":
        with Capture(_interfaces()) as cap:
            with Peer("pub", "--topic", "/capture_off", "--count", "1", "--wait-subs", "1",
                      "--timeout", "3", env=env) as pub, Peer(
                "sub", "--topic", "/capture_off", "--timeout", "3", env=env) as sub:  # fmt: skip
                assert pub.expect("NO_SUBSCRIBER") == "NO_SUBSCRIBER"
                assert sub.expect("DONE") == "DONE 0"
        assert cap.hits == [], cap.hits
        return
    topic = f"/capture_{mode}"
    with Capture(_interfaces()) as cap:
        with Peer("sub", "--topic", topic, "--count", "200", "--depth", "1000",
                  "--timeout", "20", env=env) as sub:  # fmt: skip
            sub.expect("READY")
            with Peer("pub", "--topic", topic, "--count", "200", "--depth", "1000",
                      "--timeout", "20", env=env) as pub:  # fmt: skip
                assert pub.expect("DONE") == "DONE 200"
                assert sub.expect("DONE") == "DONE 200"  # data did flow (over lo)
                pub.close()
            sub.close()
        time.sleep(0.2)  # let frames already on the wire reach the capture
    assert cap.hits == [], cap.hits
