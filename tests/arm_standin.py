"""A stand-in for a real arm's ros2_control side, written against the ROS 2 wire conventions
only: plain ``cyclonedds`` with its own IDL types, no code of this project.

- Publishes ``/joint_states`` (sensor_msgs/JointState) as joint_state_broadcaster does: every
  joint of the hardware in the hardware's own order (not the URDF's), an extra joint the
  controller does not drive, ``header.stamp`` on the wall clock (ROS time), ``frame_id`` "".
  The arm is held still: fixed positions, velocity 0, effort 0; a joint with a position
  interface only (a gripper) has NaN velocity and effort, as the broadcaster fills in
  interfaces a joint lacks (joint_state_broadcaster.cpp, kUninitializedValue).
- Reads Float64MultiArray commands on a command topic as forward_command_controller /
  JointGroupEffortController does (``data[i]`` is the effort of its ``joints[i]``; the layout
  is ignored), and, for checks, any other Float64MultiArray topic.

Wire facts (ROS 2 Jazzy, rmw_cyclonedds): DDS topic = ``rt`` + ROS name, type name
``pkg::msg::dds_::Name_``, XCDR1 (final structs), writers do not autodispose, default QoS
reliable, volatile, keep last 10. (No ``from __future__ import annotations`` here: cyclonedds
resolves the IDL annotations at run time.)
"""

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from cyclonedds.core import Listener, Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

__all__ = ["ArmStandin", "Float64MultiArray", "JointState"]


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


def ros_qos(depth: int | None = 10) -> Qos:
    """rmw's default profile (reliable, volatile, keep last ``depth``) as rmw_cyclonedds maps
    it; ``depth=None``: keep all (a reader that must lose no sample; depth does not affect
    matching)."""
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(depth) if depth is not None else Policy.History.KeepAll,
        Policy.DataRepresentation(use_cdrv0_representation=True),
        Policy.WriterDataLifecycle(autodispose=False),
    )


def dds_topic(ros_name: str) -> str:
    """``/joint_states`` → ``rt/joint_states`` (the ROS 2 topic prefix)."""
    return "rt/" + ros_name.lstrip("/")


class ArmStandin:
    """Holds an arm still at ``positions`` [rad] and publishes its joint states at ``rate_hz``.

    ``positions`` maps every hardware joint (controlled or not) to its angle, in the order the
    hardware reports them; ``position_only`` names the joints without velocity and effort
    interfaces. Samples arriving on the topics given to :meth:`listen` are passed,
    with the monotonic time of arrival [s], to the given callbacks (on DDS threads).
    """

    def __init__(
        self,
        domain_id: int,
        positions: dict[str, float],
        rate_hz: float = 1000.0,
        position_only: Sequence[str] = (),
    ) -> None:
        self.dp = DomainParticipant(domain_id)
        self.names = list(positions)
        self.positions = [float(positions[n]) for n in self.names]
        nan = float("nan")
        self.velocities = [nan if n in position_only else 0.0 for n in self.names]
        self.efforts = list(self.velocities)
        self.period_s = 1.0 / rate_hz
        self.writer = DataWriter(
            self.dp, Topic(self.dp, dds_topic("/joint_states"), JointState), qos=ros_qos(10)
        )
        self.readers: list[DataReader] = []
        self.published = 0
        self.stamps: list[int] = []  # header.stamp of every published state [ns]
        self.max_gap_s = 0.0  # longest interval between two published states [s]
        self.running_s = 0.0  # how long the publishing loop ran [s]
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def listen(
        self, ros_topic: str, on_sample: Callable[[Float64MultiArray, float], None]
    ) -> DataReader:
        """Subscribe to a Float64MultiArray topic (reliable, volatile, keep all: none lost)."""

        def available(reader: DataReader) -> None:
            for s in reader.take(N=256):
                if isinstance(s, Float64MultiArray):  # skip invalid samples (writer gone)
                    on_sample(s, time.monotonic())

        reader = DataReader(
            self.dp,
            Topic(self.dp, dds_topic(ros_topic), Float64MultiArray),
            qos=ros_qos(None),
            listener=Listener(on_data_available=available),
        )
        self.readers.append(reader)
        return reader

    def state(self, stamp_ns: int) -> JointState:
        stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        return JointState(
            header=Header(stamp=stamp),
            name=list(self.names),
            position=list(self.positions),
            velocity=list(self.velocities),
            effort=list(self.efforts),
        )

    def _run(self) -> None:
        next_t = last = start = time.monotonic()
        while not self._stop.is_set():
            stamp = time.time_ns()
            self.writer.write(self.state(stamp))
            self.stamps.append(stamp)
            self.published += 1
            now = time.monotonic()
            self.max_gap_s = max(self.max_gap_s, now - last)
            last = now
            next_t += self.period_s
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:  # late: skip the missed periods instead of bursting
                next_t = time.monotonic()
            self.running_s = time.monotonic() - start

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="joint_states", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
