"""ROS QoS profile -> Cyclone DDS QoS, as rmw_cyclonedds create_readwrite_qos does it.

As rmw_cyclonedds_cpp 2.2 (Jazzy) rmw_node.cpp create_readwrite_qos: SYSTEM_DEFAULT history
is KEEP_LAST with the profile's depth (depth 0, "system default", is KEEP_LAST 1);
SYSTEM_DEFAULT reliability is RELIABLE with an infinite max blocking time, like RELIABLE (set
explicitly, since the Python binding's reader default would be best effort); SYSTEM_DEFAULT
durability is VOLATILE; SYSTEM_DEFAULT liveliness is AUTOMATIC, and the lease duration is kept
(infinite when unspecified) whatever the liveliness kind. TRANSIENT_LOCAL writers keep
``durability_service.history`` = the history, so late joiners get ``depth`` samples;
autodispose off; XCDR1 pinned; the type hash in USER_DATA.

The infinite ``max_blocking_time`` never stalls a KEEP_LAST writer: Cyclone throttles only
writers whose history cache exceeds its high-water mark, and gives KEEP_LAST writers marks of
INT32_MAX (ddsi_endpoint.c). What stalled writes during a network cut was the blocking UDP
socket, which dds/config.py (TRANSMIT_XML) sizes; ros2_runtime/README.md has the details.
"""

from cyclonedds.core import Policy, Qos
from cyclonedds.util import duration

from ..qos import (
    INFINITE,
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

__all__ = ["profile_from_dds", "reader_qos", "writer_qos"]

_INFINITY = duration(infinite=True)


def _common(profile: QoSProfile, user_data: bytes | None) -> list[object]:
    policies: list[object] = [
        Policy.WriterDataLifecycle(autodispose=False),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    ]
    if profile.history is HistoryPolicy.KEEP_ALL:
        policies.append(Policy.History.KeepAll)
    else:  # KEEP_LAST and SYSTEM_DEFAULT; depth 0 (RMW_QOS_POLICY_DEPTH_SYSTEM_DEFAULT) is 1
        policies.append(Policy.History.KeepLast(profile.depth or 1))
    if profile.reliability in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.SYSTEM_DEFAULT):
        policies.append(Policy.Reliability.Reliable(max_blocking_time=_INFINITY))
    elif profile.reliability is ReliabilityPolicy.BEST_EFFORT:
        policies.append(Policy.Reliability.BestEffort)
    if profile.durability in (DurabilityPolicy.VOLATILE, DurabilityPolicy.SYSTEM_DEFAULT):
        policies.append(Policy.Durability.Volatile)
    elif profile.durability is DurabilityPolicy.TRANSIENT_LOCAL:
        policies.append(Policy.Durability.TransientLocal)
    if profile.deadline_ns != INFINITE:
        policies.append(Policy.Deadline(deadline=profile.deadline_ns))
    if profile.lifespan_ns != INFINITE:
        policies.append(Policy.Lifespan(lifespan=profile.lifespan_ns))
    lease = (
        _INFINITY
        if profile.liveliness_lease_duration_ns == INFINITE
        else profile.liveliness_lease_duration_ns
    )
    if profile.liveliness in (LivelinessPolicy.AUTOMATIC, LivelinessPolicy.SYSTEM_DEFAULT):
        policies.append(Policy.Liveliness.Automatic(lease_duration=lease))
    elif profile.liveliness is LivelinessPolicy.MANUAL_BY_TOPIC:
        policies.append(Policy.Liveliness.ManualByTopic(lease_duration=lease))
    if user_data:
        policies.append(Policy.Userdata(data=user_data))
    return policies


def writer_qos(
    profile: QoSProfile, user_data: bytes | None = None, ignore_local: bool = False
) -> Qos:
    """``ignore_local``: match no reader of the same participant (intra-process delivery
    reaches those; rmw_cyclonedds sets the same for rclcpp's ignore_local_publications)."""
    policies = _common(profile, user_data)
    if ignore_local:
        policies.append(Policy.IgnoreLocal.Participant)
    if profile.durability is DurabilityPolicy.TRANSIENT_LOCAL:
        history = (
            Policy.History.KeepAll
            if profile.history is HistoryPolicy.KEEP_ALL
            else Policy.History.KeepLast(max(profile.depth, 1))
        )
        policies.append(
            Policy.DurabilityService(
                cleanup_delay=0,
                history=history,
                max_samples=-1,
                max_instances=-1,
                max_samples_per_instance=-1,
            )
        )
    return Qos(*policies)


def reader_qos(
    profile: QoSProfile, user_data: bytes | None = None, ignore_local: bool = False
) -> Qos:
    policies = _common(profile, user_data)
    if ignore_local:
        policies.append(Policy.IgnoreLocal.Participant)
    return Qos(*policies)


def profile_from_dds(qos: Qos) -> QoSProfile:
    """The ROS view of a discovered endpoint's QoS (for ``topic info -v`` and checks)."""
    history, depth = HistoryPolicy.KEEP_LAST, 1
    reliability = ReliabilityPolicy.BEST_EFFORT
    durability = DurabilityPolicy.VOLATILE
    deadline = lifespan = lease = INFINITE
    liveliness = LivelinessPolicy.AUTOMATIC
    for policy in qos:
        scope = getattr(policy, "__scope__", "")
        if scope == "History":
            if isinstance(policy, Policy.History.KeepLast):
                depth = policy.depth
            else:
                history, depth = HistoryPolicy.KEEP_ALL, 0
        elif scope == "Reliability":
            if isinstance(policy, Policy.Reliability.Reliable):
                reliability = ReliabilityPolicy.RELIABLE
        elif scope == "Durability":
            if policy == Policy.Durability.TransientLocal:
                durability = DurabilityPolicy.TRANSIENT_LOCAL
        elif scope == "Deadline":
            deadline = 0 if policy.deadline >= _INFINITY else policy.deadline
        elif scope == "Lifespan":
            lifespan = 0 if policy.lifespan >= _INFINITY else policy.lifespan
        elif scope == "Liveliness":
            if isinstance(policy, Policy.Liveliness.ManualByTopic):
                liveliness = LivelinessPolicy.MANUAL_BY_TOPIC
            lease = 0 if policy.lease_duration >= _INFINITY else policy.lease_duration
    return QoSProfile(
        history=history,
        depth=max(depth, 1) if history is HistoryPolicy.KEEP_LAST else 0,
        reliability=reliability,
        durability=durability,
        deadline_ns=deadline,
        lifespan_ns=lifespan,
        liveliness=liveliness,
        liveliness_lease_duration_ns=lease,
    )
