"""Test-run environment: every DDS participant of the suite (and of its subprocesses) stays
on 127.0.0.1, on a private ROS_DOMAIN_ID drawn once per run from ROS 2's safe range.

Set at import time, before any test imports cyclonedds (which reads CYCLONEDDS_URI when the
first participant is created).
"""

import os
import random

from ros2_runtime.dds.config import LOOPBACK_XML  # a constant; importing it starts no DDS

# Domain 0 may carry other participants on a shared machine; 1..101 are the safe ids
# (docs.ros.org/en/jazzy/Concepts/Intermediate/About-Domain-ID.html).
# RNN_TEST_DOMAIN_ID pins it (several test runs side by side on one machine must not share one).
os.environ["ROS_DOMAIN_ID"] = os.environ.get("RNN_TEST_DOMAIN_ID") or str(
    random.SystemRandom().randint(1, 101)
)
os.environ["CYCLONEDDS_URI"] = LOOPBACK_XML
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("RNN_ROS_BACKEND", "dds")
