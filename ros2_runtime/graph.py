"""What a running node can ask of the ROS graph, whatever the backend: which nodes there are
and which nodes publish or subscribe a topic (rclpy's ``get_node_names_and_namespaces``,
``get_publishers_info_by_topic``, ``get_subscriber_names_and_types_by_node``).

    view = graph_view(node)
    view.publishers("/reference")          # ["/trajectory_publisher"]
    view.subscribed_topics("/rnn_controller")

Names are fully qualified (``/ns/name``). A node killed without a goodbye stays in the graph
until its participant's lease expires (10 s by default with Cyclone DDS).
"""

from __future__ import annotations

import weakref
from typing import Any, Protocol

from .names import node_fqn

__all__ = ["GraphQueries", "graph_view"]


class GraphQueries(Protocol):
    def node_names(self) -> list[str]: ...
    def publishers(self, topic: str) -> list[str]: ...
    def subscribers(self, topic: str) -> list[str]: ...
    def subscribed_topics(self, node: str) -> list[str]: ...


class _RclpyGraph:
    def __init__(self, node: Any) -> None:
        self._n = node

    def node_names(self) -> list[str]:
        return sorted(node_fqn(n, ns) for n, ns in self._n.get_node_names_and_namespaces())

    def _info(self, infos: Any) -> list[str]:
        return sorted({node_fqn(i.node_name, i.node_namespace) for i in infos})

    def publishers(self, topic: str) -> list[str]:
        return self._info(self._n.get_publishers_info_by_topic(topic))

    def subscribers(self, topic: str) -> list[str]:
        return self._info(self._n.get_subscriptions_info_by_topic(topic))

    def subscribed_topics(self, node: str) -> list[str]:
        ns, _, name = node.rpartition("/")
        pairs = self._n.get_subscriber_names_and_types_by_node(name, ns or "/")
        return sorted(t for t, _ in pairs)


_views: weakref.WeakKeyDictionary[Any, GraphQueries] = weakref.WeakKeyDictionary()


def graph_view(node: Any) -> GraphQueries:
    """The graph as ``node``'s process sees it; one view per DDS participant, created on the
    first call (create it early: remote nodes' ros_discovery_info takes a moment to arrive)."""
    rclpy_node = getattr(node, "rclpy_node", None)
    if rclpy_node is not None:
        return _RclpyGraph(rclpy_node)
    ctx = node.context
    view = _views.get(ctx)
    if view is None:
        from .dds.graph import GraphView, NodeEntities

        def local() -> list[NodeEntities]:
            return [
                NodeEntities(n.get_namespace(), n.get_name(), n.reader_gids(), n.writer_gids())
                for n in list(ctx.nodes)
            ]

        view = GraphView(ctx.participant, local)
        _views[ctx] = view
    return view
