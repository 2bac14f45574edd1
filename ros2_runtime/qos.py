"""ROS 2 QoS profiles (rmw/qos_profiles.h, rclcpp qos.cpp), independent of any backend.

The DDS mapping (as rmw_cyclonedds does it) is in :mod:`ros2_runtime.dds.qos`; the rclpy
backend converts these to ``rclpy.qos.QoSProfile``.
"""

import enum
from dataclasses import dataclass, replace

__all__ = [
    "DurabilityPolicy",
    "HistoryPolicy",
    "LivelinessPolicy",
    "QoSProfile",
    "ReliabilityPolicy",
    "incompatibilities",
    "qos_profile_clock",
    "qos_profile_default",
    "qos_profile_parameter_events",
    "qos_profile_parameters",
    "qos_profile_rosout",
    "qos_profile_sensor_data",
    "qos_profile_services_default",
    "qos_profile_system_default",
    "qos_profile_transient_local",
    "as_profile",
]

INFINITE = 0  # rmw's RMW_DURATION_INFINITE ("unspecified"), in [ns]


class HistoryPolicy(enum.Enum):
    SYSTEM_DEFAULT = "system_default"
    KEEP_LAST = "keep_last"
    KEEP_ALL = "keep_all"


class ReliabilityPolicy(enum.Enum):
    SYSTEM_DEFAULT = "system_default"
    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"


class DurabilityPolicy(enum.Enum):
    SYSTEM_DEFAULT = "system_default"
    TRANSIENT_LOCAL = "transient_local"
    VOLATILE = "volatile"


class LivelinessPolicy(enum.Enum):
    SYSTEM_DEFAULT = "system_default"
    AUTOMATIC = "automatic"
    MANUAL_BY_TOPIC = "manual_by_topic"


@dataclass(frozen=True)
class QoSProfile:
    """A ROS 2 QoS profile. Durations in [ns]; 0 means "unspecified/infinite" as in rmw.

    The default value is rmw's ``rmw_qos_profile_default``: KEEP_LAST 10, RELIABLE, VOLATILE.
    """

    history: HistoryPolicy = HistoryPolicy.KEEP_LAST
    depth: int = 10
    reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
    durability: DurabilityPolicy = DurabilityPolicy.VOLATILE
    deadline_ns: int = INFINITE
    lifespan_ns: int = INFINITE
    liveliness: LivelinessPolicy = LivelinessPolicy.SYSTEM_DEFAULT
    liveliness_lease_duration_ns: int = INFINITE

    def __post_init__(self) -> None:
        if self.history is HistoryPolicy.KEEP_LAST and self.depth < 1:
            message = f"QoS depth must be >= 1 with KEEP_LAST history, got {self.depth}"
            raise ValueError(message)

    def with_(self, **changes: object) -> "QoSProfile":
        """A copy with some policies changed: ``qos_profile_sensor_data.with_(depth=1)``."""
        return replace(self, **changes)  # type: ignore[arg-type]


def as_profile(qos: "QoSProfile | int") -> QoSProfile:
    """rclpy accepts a bare depth for KEEP_LAST + the default policies; so do we."""
    if isinstance(qos, QoSProfile):
        return qos
    if isinstance(qos, int) and not isinstance(qos, bool):
        return QoSProfile(depth=qos)
    raise TypeError(f"expected a QoSProfile or a history depth, got {qos!r}")


qos_profile_default = QoSProfile()
qos_profile_sensor_data = QoSProfile(
    depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
)
qos_profile_system_default = QoSProfile(
    history=HistoryPolicy.SYSTEM_DEFAULT,
    depth=0,
    reliability=ReliabilityPolicy.SYSTEM_DEFAULT,
    durability=DurabilityPolicy.SYSTEM_DEFAULT,
)
#: rclcpp ClockQoS: sensor data with depth 1 (what time sources subscribe /clock with).
qos_profile_clock = qos_profile_sensor_data.with_(depth=1)
#: "Latched": the last sample reaches late joiners (robot_state_publisher's robot_description).
qos_profile_transient_local = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
#: rmw_qos_profile_parameters: the parameter services (KEEP_LAST 1000, reliable, volatile).
qos_profile_parameters = QoSProfile(depth=1000)
#: rmw_qos_profile_parameter_events: /parameter_events (KEEP_LAST 1000, reliable, volatile).
qos_profile_parameter_events = QoSProfile(depth=1000)
#: rmw_qos_profile_services_default: any other service (KEEP_LAST 10, reliable, volatile).
qos_profile_services_default = QoSProfile(depth=10)
#: rcl's /rosout profile: 1000 deep, reliable, transient local, 10 s lifespan.
qos_profile_rosout = QoSProfile(
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    lifespan_ns=10_000_000_000,
)


def _effective(profile: QoSProfile) -> tuple[ReliabilityPolicy, DurabilityPolicy]:
    """SYSTEM_DEFAULT as rmw_cyclonedds resolves it (Cyclone defaults: reliable, volatile)."""
    rel = profile.reliability
    dur = profile.durability
    if rel is ReliabilityPolicy.SYSTEM_DEFAULT:
        rel = ReliabilityPolicy.RELIABLE
    if dur is DurabilityPolicy.SYSTEM_DEFAULT:
        dur = DurabilityPolicy.VOLATILE
    return rel, dur


def incompatibilities(offered: QoSProfile, requested: QoSProfile) -> list[str]:
    """Why a writer with ``offered`` cannot serve a reader with ``requested`` (rmw_dds_common
    qos.cpp rules; history depth never matters). Empty when compatible."""
    reasons = []
    off_rel, off_dur = _effective(offered)
    req_rel, req_dur = _effective(requested)
    if off_rel is ReliabilityPolicy.BEST_EFFORT and req_rel is ReliabilityPolicy.RELIABLE:
        reasons.append("RELIABILITY: best-effort publisher, reliable subscription")
    if off_dur is DurabilityPolicy.VOLATILE and req_dur is DurabilityPolicy.TRANSIENT_LOCAL:
        reasons.append("DURABILITY: volatile publisher, transient-local subscription")
    if offered.deadline_ns == INFINITE and requested.deadline_ns != INFINITE:
        reasons.append("DEADLINE: publisher offers none, subscription requests one")
    elif requested.deadline_ns != INFINITE and offered.deadline_ns > requested.deadline_ns:
        reasons.append("DEADLINE: publisher's deadline longer than the subscription's")
    return reasons
