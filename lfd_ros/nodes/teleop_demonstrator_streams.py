"""What ``teleop_demonstrator`` observes and sends, beside its node: the latest object pose,
hand pose and gripper state (:class:`Observations`, no graph), the readers that take them
(:class:`LatestReaders`), the teleoperation and event publishers (:class:`Teleoperation`) and
the recorder's services (:class:`RecorderCalls`).

The teleoperator acts on the latest state: best effort, depth 1. A reliable reader delivers in
order, so one sample lost while the process was starved held every later one back until the
writer repaired it (seen: the object pose 1.8 s stale, and a drop of the stick judged when the
gripper opened at the goal). The readers belong to a node no executor spins: each tick takes
the latest sample of each (about 1 100 callbacks a second at the 500 Hz state rate otherwise,
for a 50 Hz teleoperator).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from lfd_msgs.msg import DemoOutcome, DemoPhase, GripperState, TaskParameters
from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.client import latched_qos, take_latest
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import throttle
from lfd_ros.nodes.teleop_demonstrator_plan import SyncCheck
from lfd_ros.sim.demonstrator import Command
from lfd_ros.sim.episode import GripperSample, LatestState
from lfd_ros.sim.task import TaskConfig

#: the state readers keep only the latest sample, best effort
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def params_msg(config: TaskConfig) -> Any:
    """The lfd_msgs/TaskParameters of configuration ``config``."""
    return conv.task_parameters(config.object_pose, config.goal_pose, TaskParameters)


class Observations:
    """The latest state of the world (object pose, gripper of ``hand``) for the episode, the
    stamps that decide which observations are judged, and the hand's pose."""

    def __init__(self, hand: str) -> None:
        self.hand = hand
        self.world = LatestState()
        self.sync = SyncCheck()
        self.hand_pose: np.ndarray | None = None

    def streams(self) -> list[tuple[Any, str, Callable[[Any], None]]]:
        """(message type, topic, callback) of each state stream observed."""
        return [(PoseStamped, topics.OBJECT_POSE, self.object_callback),
                (PoseStamped, topics.hand_pose(self.hand), self.hand_callback),
                (GripperState, topics.gripper_state(self.hand), self.gripper_callback)]

    def object_callback(self, msg: Any) -> None:
        """A geometry_msgs/PoseStamped of the object."""
        self.world.set_object(conv.pose_to_array(msg.pose))
        self.sync.object_t = conv.stamp_to_sec(msg.header.stamp)

    def hand_callback(self, msg: Any) -> None:
        """A geometry_msgs/PoseStamped of the hand."""
        self.hand_pose = conv.pose_to_array(msg.pose)

    def gripper_callback(self, msg: Any) -> None:
        """An lfd_msgs/GripperState of the hand."""
        self.world.set_gripper(self.hand, GripperSample(float(msg.opening), bool(msg.in_contact),
                                                        float(msg.grip_force),
                                                        float(msg.command)))
        self.sync.grip_t = conv.stamp_to_sec(msg.header.stamp)


class LatestReaders:
    """Raw best-effort subscriptions of depth 1 on a helper node of ``node`` that no executor
    spins (each topic's throttled copy where one is published: only the latest sample is
    read); :meth:`take` hands the latest pending sample of each to its callback."""

    def __init__(self, node: Node,
                 streams: Sequence[tuple[Any, str, Callable[[Any], None]]]) -> None:
        self.node = rclpy.create_node(
            f'_{node.get_name()}_state', context=node.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._readers = [
            (self.node.create_subscription(cls, throttle.source(node, topic, wait=2.0),
                                           lambda *_: None,
                                           LATEST_QOS, raw=True), callback)
            for cls, topic, callback in streams]

    def take(self) -> None:
        """Hand the latest pending sample of each reader (if any) to its callback."""
        for sub, callback in self._readers:
            latest = take_latest(sub)
            if latest is not None:
                callback(deserialize_message(latest, sub.msg_type))

    def destroy(self) -> None:
        self.node.destroy_node()


class Teleoperation:
    """The publishers of ``teleop_demonstrator``: the Cartesian target and gripper command of
    ``hand``, the ground-truth phase and the outcome (transient local, so that a late
    subscriber still gets every outcome)."""

    def __init__(self, node: Node, hand: str) -> None:
        self.target_pub = node.create_publisher(PoseStamped, topics.teleop_target(hand), 10)
        self.gripper_pub = node.create_publisher(Float64, topics.teleop_gripper(hand), 10)
        self.phase_pub = node.create_publisher(DemoPhase, topics.DEMO_PHASE, 10)
        self.outcome_pub = node.create_publisher(DemoOutcome, topics.DEMO_OUTCOME,
                                                 latched_qos(100))

    def send(self, cmd: Command, now: float, demo_id: Callable[[], str] | None) -> Any:
        """Publish the command ``cmd`` stamped ``now`` (s), and the phase of demonstration
        ``demo_id()`` when it changed (``demo_id`` None: never): the DemoPhase published, or
        None."""
        stamp = conv.sec_to_stamp(now, Time)
        msg = conv.array_to_pose_stamped([*cmd.position, *cmd.quat_wxyz], stamp, PoseStamped)
        self.target_pub.publish(msg)
        self.gripper_pub.publish(Float64(data=float(cmd.gripper)))
        if not cmd.phase_changed or demo_id is None:
            return None
        ph = conv.demo_phase(demo_id(), cmd.phase_index, cmd.phase, stamp, DemoPhase)
        self.phase_pub.publish(ph)
        return ph

    def outcome(self, demo_id: str, outcome: dict[str, Any], parameters: Any,
                stamp: Any) -> Any:
        """Publish the DemoOutcome of demonstration ``demo_id`` and return it."""
        msg = conv.demo_outcome(demo_id, outcome, parameters, stamp, DemoOutcome)
        self.outcome_pub.publish(msg)
        return msg


class RecorderCalls:
    """The recorder's start and stop services, called for the demonstrations of ``task`` on
    ``robot`` (with ``notes``); ``as_person``: no task parameters and no outcome sent."""

    def __init__(self, node: Node, *, task: str, robot: str, notes: str,
                 as_person: bool) -> None:
        self.start_client = node.create_client(StartRecording, topics.RECORDER_START)
        self.stop_client = node.create_client(StopRecording, topics.RECORDER_STOP)
        self.task, self.robot, self.notes, self.as_person = task, robot, notes, as_person

    def serving(self) -> bool:
        """Whether a recorder serves both."""
        return bool(self.start_client.service_is_ready() and self.stop_client.service_is_ready())

    def start(self, demo_id: str, parameters: Any) -> Any:
        """Start recording demonstration ``demo_id`` (lfd_msgs/TaskParameters ``parameters``):
        the call's future."""
        return self.start_client.call_async(conv.start_recording_request(
            StartRecording.Request, task=self.task, demo_id=demo_id, notes=self.notes,
            robot=self.robot, parameters=None if self.as_person else parameters))

    def stop(self, outcome: Any) -> Any:
        """Stop recording with the lfd_msgs/DemoOutcome ``outcome``: the call's future."""
        return self.stop_client.call_async(conv.stop_recording_request(
            StopRecording.Request, None if self.as_person else outcome))
