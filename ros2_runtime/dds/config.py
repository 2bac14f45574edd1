"""Domain id and discovery range -> Cyclone DDS configuration, as rmw_cyclonedds builds it
(rmw_node.cpp check_create_domain) from rcl's environment handling (rcl discovery_options.c).

- ``ROS_AUTOMATIC_DISCOVERY_RANGE``: unset/empty -> SUBNET; OFF, LOCALHOST, SUBNET,
  SYSTEM_DEFAULT; anything else -> LOCALHOST with a warning.
- ``ROS_STATIC_PEERS``: ``;``-separated; used with SUBNET and LOCALHOST.
- ``ROS_LOCALHOST_ONLY=1`` (deprecated) still forces LOCALHOST and drops the static peers.
- the user's ``CYCLONEDDS_URI`` is appended, so it overrides what is generated.

One fragment is this runtime's own, not rmw's, and comes first (:data:`TRANSMIT_XML`): a
transmit socket buffer large enough that a write never blocks on a cut link. Cyclone's UDP
sockets are blocking on Linux (ddsi_udp.c, ``ddsi_udp_conn_write``), and the kernel charges the
datagrams it holds for a neighbour whose address it is resolving again (after a carrier loss)
to the sending socket, up to ``net.ipv4.neigh.*.unres_qlen_bytes`` (212992 B) per neighbour,
dropping the oldest beyond that. With the system's default send buffer (``net.core.wmem_default``,
also 212992 B) that queue fills the buffer and every ``sendmsg`` of the participant, so every
write of a KEEP_LAST writer too, blocks until the link is back: 0.76 s in a 1 s cut between two
network namespaces. With 1 MiB requested (Linux doubles it, capped by ``net.core.wmem_max``:
at least 425984 B on a stock kernel) the buffer outlasts the neighbour's queue.
"""

import enum
import os
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "DiscoveryOptions",
    "DiscoveryRange",
    "LOOPBACK_XML",
    "TRANSMIT_XML",
    "cyclone_config",
    "discovery_options_from_env",
    "domain_id_from_env",
]

#: Binds a participant to 127.0.0.1 only: what tests and scripts on shared machines use.
LOOPBACK_XML = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces>'
    '<NetworkInterface address="127.0.0.1"/></Interfaces>'
    "<AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
    '<Peers><Peer Address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)


#: Prepended to every configuration (see the module doc): request a 1 MiB send buffer, keep
#: Cyclone's minimum (64 KiB) as the level below which it refuses to start.
TRANSMIT_XML = (
    '<CycloneDDS><Domain><Internal><SocketSendBufferSize max="1MiB"/></Internal>'
    "</Domain></CycloneDDS>"
)


class DiscoveryRange(enum.Enum):
    OFF = "OFF"
    LOCALHOST = "LOCALHOST"
    SUBNET = "SUBNET"
    SYSTEM_DEFAULT = "SYSTEM_DEFAULT"


@dataclass(frozen=True)
class DiscoveryOptions:
    range: DiscoveryRange
    static_peers: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


def domain_id_from_env(env: Mapping[str, str] | None = None) -> int:
    """``ROS_DOMAIN_ID`` (0 when unset or empty); ValueError when not an integer >= 0."""
    env = os.environ if env is None else env
    text = env.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"ROS_DOMAIN_ID must be an integer, got {text!r}") from None
    if not 0 <= value <= 232:
        raise ValueError(f"ROS_DOMAIN_ID must be in [0, 232], got {value}")
    return value


def discovery_options_from_env(env: Mapping[str, str] | None = None) -> DiscoveryOptions:
    env = os.environ if env is None else env
    warnings = []
    peers = tuple(p.strip() for p in env.get("ROS_STATIC_PEERS", "").split(";") if p.strip())
    text = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if not text:
        rng = DiscoveryRange.SUBNET
    else:
        try:
            rng = DiscoveryRange(text)
        except ValueError:
            warnings.append(
                f"invalid ROS_AUTOMATIC_DISCOVERY_RANGE {text!r}, using LOCALHOST; "
                "valid: OFF, LOCALHOST, SUBNET, SYSTEM_DEFAULT"
            )
            rng = DiscoveryRange.LOCALHOST
    if env.get("ROS_LOCALHOST_ONLY", "").strip() == "1":
        warnings.append("ROS_LOCALHOST_ONLY is deprecated; it forces LOCALHOST and drops peers")
        rng = DiscoveryRange.LOCALHOST
        peers = ()
    if peers and rng in (DiscoveryRange.OFF, DiscoveryRange.SYSTEM_DEFAULT):
        warnings.append(f"{len(peers)} static peers were given but are ignored with {rng.value}")
    return DiscoveryOptions(rng, peers, tuple(warnings))


def cyclone_config(
    options: DiscoveryOptions, env: Mapping[str, str] | None = None, pid: int | None = None
) -> str:
    """The configuration string passed to ``dds_create_domain``: :data:`TRANSMIT_XML`, the
    XML rmw_cyclonedds generates, then ``$CYCLONEDDS_URI``, comma-separated (later fragments
    override earlier ones)."""
    env = os.environ if env is None else env
    localhost = options.range is DiscoveryRange.LOCALHOST
    static = options.range in (DiscoveryRange.LOCALHOST, DiscoveryRange.SUBNET)
    no_multicast = options.range in (DiscoveryRange.LOCALHOST, DiscoveryRange.OFF)
    config = TRANSMIT_XML + ","
    if localhost or static or no_multicast:
        config += "<CycloneDDS><Domain>"
        if no_multicast:
            config += "<General><AllowMulticast>false</AllowMulticast></General>"
        if options.range is DiscoveryRange.OFF:
            config += "<Discovery><ParticipantIndex>none</ParticipantIndex>"
            config += f"<Tag>ros_discovery_off_{os.getpid() if pid is None else pid}</Tag>"
        else:
            config += "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
            config += "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
        peers = list(options.static_peers) if static else []
        if localhost or peers:
            config += "<Peers>"
            if localhost:
                config += '<Peer address="localhost"/>'
            for peer in peers:
                config += f'<Peer address="{peer}"/>'
            config += "</Peers>"
        config += "</Discovery></Domain></CycloneDDS>,"
    return config + env.get("CYCLONEDDS_URI", "")
