"""Sends arbitrary bytes as samples of a ROS 2 topic, over RTPS/UDP on 127.0.0.1 only.

Cyclone's Python writer refuses bytes that do not normalise as its type (``ddspy_write``
returns BAD_PARAMETER), and a writer whose type only shares the type *name* is refused by
XTypes type matching (TYPE_CONSISTENCY) and cannot be created without XTypes type
information (its serialiser is built from it). So a :class:`Forger` creates an ordinary
writer of the right type, lets discovery match it with the readers, and then never writes
through it: it sends RTPS messages of its own under that writer's GUID (RTPS 2.5, 8.3):

    header "RTPS" 2.1, vendor 01.10, guidPrefix of the writer's participant
    INFO_TS (0x09)   source timestamp
    HEARTBEAT (0x07) final, first = sn, last = sn - 1: nothing before sn is available, so a
                     lost or refused datagram never stalls the reliable reader waiting for a
                     retransmission the writer cannot make (counts above the writer's own)
    DATA (0x15)      readerId ENTITYID_UNKNOWN (every matched reader of the participant),
                     writerId = the writer's, writerSN = sn, serializedPayload = the bytes

to every user-traffic unicast port of the domain on 127.0.0.1 (7411 + 250·D + 2·p, p < 32:
ROS 2's port mapping, Cyclone's ``MaxAutoParticipantIndex`` 32). A participant that has not
matched the writer drops the message. Nothing is sent anywhere but 127.0.0.1.
"""

from __future__ import annotations

import socket
import struct
import time
from typing import Any

LOOPBACK = "127.0.0.1"
_VENDOR = b"\x01\x10"  # Eclipse Cyclone DDS
_INFO_TS, _HEARTBEAT, _DATA = 0x09, 0x07, 0x15
_FLAG_E, _FLAG_F, _FLAG_D = 0x01, 0x02, 0x04
_HB_COUNT0 = 1 << 24  # above any count the real writer reaches in a test


def user_unicast_ports(domain_id: int, participants: int = 32) -> list[int]:
    """Default user unicast ports of participants 0..participants-1 of a domain."""
    return [7411 + 250 * domain_id + 2 * p for p in range(participants)]


def _sn(value: int) -> bytes:
    return struct.pack("<iI", value >> 32, value & 0xFFFFFFFF)


def rtps_message(guid: bytes, sn: int, payload: bytes, stamp_ns: int) -> bytes:
    """One RTPS message carrying ``payload`` (encapsulation header included) as sample ``sn``
    of the writer ``guid`` (16 bytes: prefix + entity id), stamped ``stamp_ns`` [ns]."""
    prefix, writer_id = guid[:12], guid[12:16]
    msg = b"RTPS\x02\x01" + _VENDOR + prefix
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    frac = (nsec << 32) // 1_000_000_000
    msg += struct.pack("<BBH", _INFO_TS, _FLAG_E, 8) + struct.pack("<iI", sec, frac)
    hb = b"\0\0\0\0" + writer_id + _sn(sn) + _sn(sn - 1) + struct.pack("<i", _HB_COUNT0 + sn)
    msg += struct.pack("<BBH", _HEARTBEAT, _FLAG_E | _FLAG_F, len(hb)) + hb
    pad = -len(payload) & 3
    body = struct.pack("<HH", 0, 16) + b"\0\0\0\0" + writer_id + _sn(sn) + payload + b"\0" * pad
    msg += struct.pack("<BBH", _DATA, _FLAG_E | _FLAG_D, len(body)) + body
    return msg


class Forger:
    """Forged samples on one topic, from a writer matched like any other.

    ``node`` is a ros2_runtime node (DDS backend); ``topic`` its topic name and ``msg_type``
    the ROS message type the readers expect; ``participants``: how many participant indices
    of the domain to send to (fewer: faster, when the domain holds only a few).
    """

    def __init__(
        self,
        node: Any,
        msg_type: type,
        topic: str,
        domain_id: int,
        qos: Any,
        participants: int = 32,
    ) -> None:
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self.guid: bytes = self.publisher.gid
        self.ports = user_unicast_ports(domain_id, participants)
        self.sn = 0
        self.sent = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)

    def wait_matched(self, count: int = 1, timeout: float = 10.0) -> bool:
        return self.publisher.wait_for_subscribers(count, timeout)

    def send(self, payload: bytes) -> None:
        """Send ``payload`` (the whole serialized sample, encapsulation header first) as the
        next sample; any bytes at all, up to one UDP datagram."""
        self.sn += 1
        msg = rtps_message(self.guid, self.sn, payload, time.time_ns())
        for port in self.ports:
            try:
                self._sock.sendto(msg, (LOOPBACK, port))
            except OSError:  # ENOBUFS under load: lost; the next HEARTBEAT skips it
                pass
        self.sent += 1

    def close(self) -> None:
        self._sock.close()
