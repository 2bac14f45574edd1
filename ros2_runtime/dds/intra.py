"""Intra-process delivery of the DDS backend (``init(intra_process=True)``): what rclcpp's
intra-process manager does for a component container, for the nodes of one context.

A publisher hands each message object to every QoS-compatible subscription of the same topic
in the context: it lands in that subscription's queue and its callback runs from the executor
like any other, without serialising and without waking the waitset (a publish from a callback
is picked up by the executor's next pass; one from another thread triggers the context's guard
condition). Readers and writers of such a context ignore their own participant on DDS
(``Policy.IgnoreLocal.Participant``), so nothing arrives twice, while subscribers in other
processes (a recorder, ``ros2-dds topic echo``) still get every message over DDS. A volatile
publisher with no matched reader elsewhere does not serialise at all.

QoS, as DDS matches it: a best-effort publisher does not reach a reliable subscription, a
volatile one does not reach a transient-local subscription (both counted as incompatible and
logged once per pair, as DDS does); the queue of a subscription keeps its ``depth`` newest
messages (KEEP_LAST) or all (KEEP_ALL); a transient-local publisher keeps its ``depth`` newest
messages for transient-local subscriptions created later in the process (latched topics).
Deadline, lifespan and liveliness do not apply in the process.

The message object is shared, not copied (rclcpp's ``publish(unique_ptr)``): a publisher must
not modify a message after publishing it, and a callback must not modify what it receives
(every subscription of the topic in the process gets the same object). Services stay on DDS.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ..qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

if TYPE_CHECKING:
    from .node import Publisher, Subscription

__all__ = ["IntraProcess", "IntraSampleInfo", "incompatible_policy"]


class IntraSampleInfo:
    """The ``sample_info`` of a message delivered in the process (the fields of cyclonedds'
    SampleInfo that have a meaning here; ``publication_handle`` is the writer's handle)."""

    __slots__ = ("source_timestamp", "publication_handle")
    valid_data = True

    def __init__(self, source_timestamp: int, publication_handle: int) -> None:
        self.source_timestamp = source_timestamp
        self.publication_handle = publication_handle


def _reliable(q: QoSProfile) -> bool:
    return q.reliability is not ReliabilityPolicy.BEST_EFFORT


def _transient_local(q: QoSProfile) -> bool:
    return q.durability is DurabilityPolicy.TRANSIENT_LOCAL


def incompatible_policy(offered: QoSProfile, requested: QoSProfile) -> str | None:
    """The DDS policy name that keeps a writer with ``offered`` from a reader with
    ``requested``, or None when they match."""
    if _reliable(requested) and not _reliable(offered):
        return "RELIABILITY"
    if _transient_local(requested) and not _transient_local(offered):
        return "DURABILITY"
    return None


class IntraProcess:
    """The publishers and subscriptions of one context, by topic, and who reaches whom."""

    def __init__(self) -> None:
        self._pubs: dict[str, list[Publisher]] = {}
        self._subs: dict[str, list[Subscription]] = {}

    def add_publisher(self, pub: Publisher) -> None:
        self._pubs.setdefault(pub.topic_name, []).append(pub)
        for sub in self._subs.get(pub.topic_name, ()):
            self._connect(pub, sub, replay=False)

    def add_subscription(self, sub: Subscription) -> None:
        self._subs.setdefault(sub.topic_name, []).append(sub)
        for pub in self._pubs.get(sub.topic_name, ()):
            self._connect(pub, sub, replay=True)

    def remove_publisher(self, pub: Publisher) -> None:
        pubs = self._pubs.get(pub.topic_name, [])
        if pub in pubs:
            pubs.remove(pub)
        for sub in pub.intra_targets:
            if pub in sub.intra_sources:
                sub.intra_sources.remove(pub)
        pub.intra_targets = []

    def remove_subscription(self, sub: Subscription) -> None:
        subs = self._subs.get(sub.topic_name, [])
        if sub in subs:
            subs.remove(sub)
        for pub in sub.intra_sources:
            if sub in pub.intra_targets:
                pub.intra_targets = [s for s in pub.intra_targets if s is not sub]
        sub.intra_sources = []

    @staticmethod
    def _connect(pub: Publisher, sub: Subscription, replay: bool) -> None:
        policy = incompatible_policy(pub.qos, sub.qos)
        if policy is not None:
            pub._on_incompatible(None, _Status(pub.incompatible_qos_count + 1, policy))
            sub._on_incompatible(None, _Status(sub.incompatible_qos_count + 1, policy))
            return
        # a new list, so that a publish iterating the old one is not disturbed
        pub.intra_targets = [*pub.intra_targets, sub]
        sub.intra_sources.append(pub)
        if replay and pub.intra_history is not None and _transient_local(sub.qos):
            info = IntraSampleInfo(time.time_ns(), pub.handle)
            for msg in pub.intra_history:
                sub.intra_push(msg, pub, info)


class _Status:
    """What a DDS incompatible-QoS status carries, for the shared warning of node.py."""

    def __init__(self, total_count: int, policy: str) -> None:
        self.total_count = total_count
        self.last_policy_name = policy
        self.last_policy_id = -1
