"""ROS 2 graph participation: the ``ros_discovery_info`` topic rmw publishes, so that
``ros2 node list`` shows our nodes, and the reader side for ``ros2-dds node list``.

The topic is keyless: a participant's latest sample is its whole state, so it is republished
whole (one NodeEntitiesInfo per node) whenever a node or endpoint appears or goes.
"""

from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ..msgs import Gid, NodeEntitiesInfo, ParticipantEntitiesInfo

__all__ = ["GRAPH_TOPIC", "GraphPublisher", "NodeEntities", "graph_reader", "gid_of"]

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
