"""One hand's teleoperation on a node: the target integrator, the target and gripper publishers,
the recorder's start/stop/discard (:class:`HandTeleop`), shared by the device node
(:mod:`lfd_ros.nodes.teleop_device`), ``lfd teleop keyboard`` and ``lfd record``; and the scene's
default teleop workspace (:func:`scene_workspace`).

The hand pose comes from ``/lfd/<hand>_hand/pose``, taken when a motion starts from a
best-effort depth-1 subscription that no executor spins (the pose streams at the state rate,
500 Hz: the node does not wake up for it, and is idle when a device message comes).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from std_msgs.msg import Float64

from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.client import take_latest
from lfd_ros.core.teleop_input import (
    GripperToggle,
    TargetIntegrator,
    VelocityCommand,
    Workspace,
    default_workspace,
)
from lfd_ros.errors import LfdError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import throttle


def discard_bag(path: str | Path) -> bool:
    """Delete a stopped recording's bag directory; False when it is not there."""
    p = Path(path)
    if not p.is_dir() or not any(p.glob('*.mcap')) and not (p / 'metadata.yaml').exists():
        return False
    shutil.rmtree(p)
    return True


def scene_workspace(robot: str = 'default', jvrc1_dir: str | None = None,
                    hand: str = 'right') -> Workspace:
    """The default workspace of ``hand``: around the scene's table, never inside it, within the
    arm's reach of its shoulder (:func:`default_workspace`). The reach is the length of the arm
    chain at home: shoulder -> elbow -> wrist -> end-effector site."""
    import mujoco

    from lfd_ros.sim import scene as scene_mod
    from lfd_ros.sim.robots import load_robot
    cfg = load_robot(robot, jvrc1_dir=jvrc1_dir)
    scene = scene_mod.scene_config(cfg)
    shoulder, reach = None, float('inf')
    joints = cfg.arms.get(hand, [])
    if len(joints) >= 4 and hand in cfg.ee_site:
        model = scene_mod.build_model(cfg, scene)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        anchors = [data.xanchor[model.joint(j).id].copy() for j in joints]
        elbow = next(i for i, j in enumerate(joints) if 'ELBOW' in j.upper()) \
            if any('ELBOW' in j.upper() for j in joints) else len(joints) // 2
        chain = [anchors[0], anchors[elbow], anchors[-1],
                 data.site_xpos[model.site(cfg.ee_site[hand]).id].copy()]
        shoulder = chain[0]
        reach = float(sum(np.linalg.norm(b - a) for a, b in zip(chain, chain[1:], strict=False)))
    return default_workspace(scene.table_height, scene.table_center, scene.table_half_size,
                             shoulder, reach)


class HandTeleop:
    """Teleoperation of one hand on ``node``: integrator, target/gripper publishers, recorder.

    Shared by the device node and ``lfd teleop keyboard``. ``clock`` gives the command time
    (monotonic wall seconds by default). :meth:`command` publishes the new target at once; the
    ``rate`` Hz timer runs only while a command is live."""

    def __init__(self, node: Node, hand: str, workspace: Workspace, *, rate: float = 100.0,
                 timeout: float = 0.25, clock: Callable[[], float] = time.monotonic) -> None:
        if hand not in topics.HANDS:
            msg = f'hand must be one of {list(topics.HANDS)}, got {hand!r}'
            raise LfdError(msg)
        if not rate > 0:
            msg = f'rate must be > 0 Hz, got {rate}'
            raise LfdError(msg)
        self.node = node
        self.hand = hand
        self.clock = clock
        self.integrator = TargetIntegrator(workspace, timeout=timeout,
                                           lead=min(1.0 / rate, timeout))
        self.gripper = GripperToggle()
        self.target_pub = node.create_publisher(PoseStamped, topics.teleop_target(hand), 10)
        self.gripper_pub = node.create_publisher(Float64, topics.teleop_gripper(hand), 10)
        # the latest pose only, taken when read (the hand pose streams at up to 1 kHz and is
        # read only when a motion starts), on a helper node that no executor spins: no wake-up
        # per pose, so no backlog of poses ahead of a device sample (DDS overwrites depth 1)
        self._pose_node = rclpy.create_node(
            f'_{node.get_name()}_{hand}_pose', context=node.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        # best effort: a reliable depth-1 reader that is read only now and then was seen to
        # return no new sample for seconds (the reliability protocol waiting on a repair);
        # best effort keeps whatever arrived last, which is all that is wanted here
        self._pose_sub = self._pose_node.create_subscription(
            PoseStamped, throttle.source(node, topics.hand_pose(hand), wait=1.0),
            lambda *_: None,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self.start_client = node.create_client(StartRecording, topics.RECORDER_START)
        self.stop_client = node.create_client(StopRecording, topics.RECORDER_STOP)
        self._pose_raw: bytes | None = None
        self._pose: np.ndarray | None = None
        self.recording = False
        self.last_bag = ''
        self.last_stop: StopRecording.Response | None = None
        self.message = ''
        self.task = 'teleop'
        self.published = 0
        self._pending: Future | None = None
        self.log_answers = False        # log the recorder's answers (the device node does)
        self.timer = node.create_timer(1.0 / rate, self.tick)
        self.timer.cancel()             # idle until a command comes

    def destroy(self) -> None:
        """Destroy the helper node of the hand pose (the owner destroys ``node``)."""
        self._pose_node.destroy_node()

    # ---------------------------------------------------------------- inputs
    def _take_pose(self) -> None:
        latest = take_latest(self._pose_sub)
        if latest is not None:
            self._pose_raw = latest

    @property
    def pose(self) -> np.ndarray | None:
        """The latest measured hand pose ``[x, y, z, qw, qx, qy, qz]`` (None before one)."""
        self._take_pose()
        if self._pose_raw is not None:
            msg = deserialize_message(self._pose_raw, PoseStamped)
            self._pose_raw = None
            self._pose = conv.pose_to_array(msg.pose)
            self.integrator.measured(self._pose[:3], self._pose[3:])
        return self._pose

    def command(self, cmd: VelocityCommand) -> None:
        """A device sample: its target published at once, then integrated at the command rate
        (the timer runs while the command is live)."""
        now = self.clock()
        self.integrator.command(cmd, now)
        self.tick()
        # the timer runs while the command is live, also before the first hand pose has
        # arrived (each tick tries it again), so no motion is lost at start-up
        if self.integrator.live(now) and self.timer.is_canceled():
            self.timer.reset()

    def tick(self) -> None:
        if not self.integrator.active:
            _ = self.pose                    # a motion may start: read the latest pose
        now = self.clock()
        target = self.integrator.tick(now)
        if (not self.integrator.active and not self.integrator.live(now)
                and not self.timer.is_canceled()):
            self.timer.cancel()              # idle: nothing to integrate until a command
        if target is None:
            return
        msg = conv.array_to_pose_stamped(np.concatenate([target.position, target.quat_wxyz]),
                                         self.node.get_clock().now().to_msg(), PoseStamped)
        self.target_pub.publish(msg)
        self.published += 1

    def stop(self) -> None:
        """Stop the hand where the command has taken it now (one last target, no lead)."""
        self.integrator.stop(self.clock())
        self.tick()

    def toggle_gripper(self) -> float:
        value = self.gripper.toggle()
        self.gripper_pub.publish(Float64(data=value))
        return value

    def set_gripper(self, value: float) -> None:
        self.gripper.closed = value >= 0.5
        self.gripper_pub.publish(Float64(data=float(value)))

    # -------------------------------------------------------------- recorder
    def toggle_recording(self) -> None:
        """Start or stop the recorder (asynchronously; the answer lands in ``message``)."""
        if self._pending is not None and not self._pending.done():
            self.message = 'the recorder has not answered the last request yet'
            return
        client = self.stop_client if self.recording else self.start_client
        if not client.service_is_ready():
            self.message = f'no recorder serves {client.srv_name}'
            return
        if self.recording:
            fut = client.call_async(StopRecording.Request())
        else:
            fut = client.call_async(StartRecording.Request(task=self.task))
        fut.add_done_callback(self._recorder_answer)
        self._pending = fut

    def _recorder_answer(self, fut: Future) -> None:
        self._answer(fut)
        if self.log_answers:
            self.node.get_logger().info(self.message)

    def _answer(self, fut: Future) -> None:
        res = fut.result()
        if res is None:
            self.message = 'recorder call failed'
            return
        if not res.success:
            self.message = f'recorder: {res.message}'
            return
        if isinstance(res, StartRecording.Response):
            self.recording = True
            self.message = f'recording {res.bag_path}'
        else:
            self.recording = False
            self.last_bag = res.bag_path
            self.last_stop = res
            self.message = f'saved {res.bag_path}'

    def discard_last(self) -> None:
        if self.recording:
            self.message = 'stop the recording first'
        elif not self.last_bag:
            self.message = 'no recording to discard'
        elif discard_bag(self.last_bag):
            self.message = f'discarded {self.last_bag}'
            self.last_bag = ''
        else:
            self.message = f'cannot discard {self.last_bag}: not a bag directory'
