"""The bag recorder: rosbag2 bags (MCAP or sqlite3) of the suite's topics, crash-safe splits
and recovery, and its node (console script ``rnn-record``).

- :mod:`.writer`: :class:`BagRecorder` (the recording core, without DDS), topic specs, the
  MCAP and sqlite3 file writers, ``metadata.yaml``;
- :mod:`.recovery`: :func:`recover_bag` (a killed recorder's bag made whole);
- :mod:`.node`: ``main`` of ``rnn-record``.
"""

from .recovery import recover_bag
from .writer import (
    CONVENTION_TOPICS,
    DEFAULT_SPLIT_DURATION_S,
    PARTIAL_DIR,
    STORAGE_PRESETS,
    BagRecorder,
    RecorderError,
    Resumed,
    TopicSpec,
    namespaced,
    offered_qos,
    parse_topic_specs,
)

__all__ = [
    "CONVENTION_TOPICS",
    "DEFAULT_SPLIT_DURATION_S",
    "PARTIAL_DIR",
    "STORAGE_PRESETS",
    "BagRecorder",
    "RecorderError",
    "Resumed",
    "TopicSpec",
    "namespaced",
    "offered_qos",
    "parse_topic_specs",
    "recover_bag",
]
