"""ROS 2 graph participation: the ``ros_discovery_info`` topic rmw publishes, so that
``ros2 node list`` shows our nodes, and the reader side for ``ros2-dds node list``; and
:class:`GraphView`, the part of rmw's graph cache a running node asks (which nodes publish or
subscribe a topic, which nodes there are).

The topic is keyless: a participant's latest sample is its whole state, so it is republished
whole (one NodeEntitiesInfo per node) whenever a node or endpoint appears or goes.

Both QoS below keep rmw_cyclonedds's infinite ``max_blocking_time`` (rmw_node.cpp
create_readwrite_qos). It bounds nothing here: Cyclone never throttles a KEEP_LAST writer
(ddsi_endpoint.c sets its WHC high- and low-water marks to INT32_MAX: "the entire point of
KEEP_LAST is to keep going"), and a reader's max_blocking_time is not used at all.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsParticipant,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ..msgs import Gid, NodeEntitiesInfo, ParticipantEntitiesInfo
from ..names import node_fqn, ros_topic_name

__all__ = [
    "GRAPH_TOPIC",
    "GraphPublisher",
    "GraphView",
    "NodeEntities",
    "graph_reader",
    "gid_of",
]

GRAPH_TOPIC = "ros_discovery_info"


def gid_of(guid_bytes: bytes) -> Gid:
    """A 16-byte RTPS GUID as rmw_dds_common/Gid."""
    return Gid(data=list(guid_bytes))


@dataclass
class NodeEntities:
    namespace: str
    name: str
    readers: list[bytes] = field(default_factory=list)
    writers: list[bytes] = field(default_factory=list)


def _writer_qos() -> Qos:
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(infinite=True)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
        Policy.WriterDataLifecycle(autodispose=False),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def _reader_qos() -> Qos:
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(infinite=True)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepAll,
        Policy.IgnoreLocal.Participant,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


class GraphPublisher:
    """Publishes this participant's ParticipantEntitiesInfo."""

    def __init__(self, participant: DomainParticipant) -> None:
        self._participant = participant
        self._topic = Topic(participant, GRAPH_TOPIC, ParticipantEntitiesInfo)
        self._writer = DataWriter(participant, self._topic, _writer_qos())
        self.gid = participant.guid.bytes

    def publish(self, nodes: list[NodeEntities]) -> ParticipantEntitiesInfo:
        msg = ParticipantEntitiesInfo(
            gid=gid_of(self.gid),
            node_entities_info_seq=[
                NodeEntitiesInfo(
                    node_namespace=n.namespace,
                    node_name=n.name,
                    reader_gid_seq=[gid_of(g) for g in n.readers],
                    writer_gid_seq=[gid_of(g) for g in n.writers],
                )
                for n in nodes
            ],
        )
        self._writer.write(msg)
        return msg

    @property
    def writer(self) -> DataWriter:
        return self._writer


def graph_reader(participant: DomainParticipant) -> DataReader:
    """A reader of every other participant's ros_discovery_info (transient local)."""
    topic = Topic(participant, GRAPH_TOPIC, ParticipantEntitiesInfo)
    return DataReader(participant, topic, _reader_qos())


_ALIVE = SampleState.Any | ViewState.Any | InstanceState.Alive
_MANY = 100_000


class GraphView:
    """The graph as one participant sees it now: the nodes of every live participant (from
    their latest ros_discovery_info) and the live DDS endpoints (builtin topics), joined by
    gid. ``local`` returns this participant's own nodes as NodeEntities (its ros_discovery_info
    is not read back). A participant killed without saying goodbye stays in the view until
    its lease expires (Cyclone's default: 10 s)."""

    def __init__(self, participant: DomainParticipant, local: Callable[[], list[NodeEntities]]):
        self._me = participant.guid.bytes
        self._local = local
        self._parts = BuiltinDataReader(participant, BuiltinTopicDcpsParticipant)
        self._pubs = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
        self._subs = BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)
        self._alive = {r: ReadCondition(r, _ALIVE) for r in (self._parts, self._pubs, self._subs)}
        self._graph = graph_reader(participant)
        self._infos: dict[bytes, ParticipantEntitiesInfo] = {}

    def _read(self, reader: BuiltinDataReader) -> list[Any]:
        return [e for e in reader.read(N=_MANY, condition=self._alive[reader]) if hasattr(e, "key")]

    def _owners(self) -> tuple[dict[bytes, str], set[str]]:
        """(endpoint gid -> node FQN, every node FQN) over the live participants."""
        for sample in self._graph.take(N=_MANY):  # keep only each participant's latest
            if hasattr(sample, "gid"):
                self._infos[bytes(sample.gid.data)[:16]] = sample
        alive = {e.key.bytes for e in self._read(self._parts)}
        for gone in set(self._infos) - alive - {self._me}:
            del self._infos[gone]
        owners: dict[bytes, str] = {}
        names: set[str] = set()
        for info in self._infos.values():
            entities: list[Any] = list(info.node_entities_info_seq)  # type: ignore[call-overload]
            for n in entities:
                fqn = node_fqn(n.node_name, n.node_namespace)
                names.add(fqn)
                for g in (*n.reader_gid_seq, *n.writer_gid_seq):
                    owners[bytes(g.data)[:16]] = fqn
        for local in self._local():
            fqn = node_fqn(local.name, local.namespace)
            names.add(fqn)
            for gid in (*local.readers, *local.writers):
                owners[bytes(gid)[:16]] = fqn
        return owners, names

    def node_names(self) -> list[str]:
        return sorted(self._owners()[1])

    def _by_topic(self, reader: BuiltinDataReader, topic: str) -> list[str]:
        owners, _ = self._owners()
        return sorted(
            {
                owners.get(e.key.bytes, "(a participant without ROS nodes)")
                for e in self._read(reader)
                if ros_topic_name(e.topic_name) == topic
            }
        )

    def publishers(self, topic: str) -> list[str]:
        """FQNs of the nodes with a live writer on the ROS topic ``topic`` (absolute)."""
        return self._by_topic(self._pubs, topic)

    def subscribers(self, topic: str) -> list[str]:
        return self._by_topic(self._subs, topic)

    def subscribed_topics(self, node: str) -> list[str]:
        """The ROS topics the node ``node`` (FQN) subscribes to (services excluded)."""
        owners, _ = self._owners()
        out = set()
        for e in self._read(self._subs):
            name = ros_topic_name(e.topic_name)
            if name is not None and owners.get(e.key.bytes) == node:
                out.add(name)
        return sorted(out)
