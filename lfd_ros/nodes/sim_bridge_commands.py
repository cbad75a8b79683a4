"""The sim bridge's commands: the e-stop, joint trajectories, teleop targets and gripper
commands, taken by the simulation loop itself between steps.

The subscriptions belong to a helper node that no executor spins, so a command never waits for
the executor thread: the loop takes them before each step, and between steps, while someone
teleoperates, it waits on them (:meth:`Commands.wait`, a wait set of its own) instead of
sleeping, so that a teleop target is applied as soon as it arrives. The e-stop
(``/lfd/estop``, transient local) is taken first in every loop iteration, before any
trajectory: engaged, it halts the arm
(:meth:`SimWorld.halt`) and refuses every command until cleared; each change is reported on
``ESTOP_APPLIED``. A bad command is logged (a streaming one at most once a second per kind),
never fatal. Every applied teleop target is reported on ``TELEOP_APPLIED`` while someone
subscribes to it (its DDS source time and the wall time it was applied).

Safety and JTC semantics (issue 14): ``/lfd/estop`` (std_msgs/Bool, transient local) true halts
the arm at the next loop iteration (every joint held where it is measured) and refuses
trajectories, teleop targets and gripper commands until false. Trajectories ending in the past
are rejected; targets beyond the joint limits are refused (``limit_policy`` 'refuse', default)
or clipped ('clip', logged). Commands are bounded (points, joints).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from sensor_msgs.msg import TimeReference
from std_msgs.msg import Bool, Float64
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.errors import LfdError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params
from lfd_ros.sim.trajectory import JointTrajectory

if TYPE_CHECKING:
    from lfd_ros.nodes.sim_bridge import SimBridgeNode

#: every applied teleop target, for measuring the teleoperation latency (sensor_msgs/TimeReference:
#: ``time_ref`` = the command's DDS source timestamp, ``header.stamp`` = wall time when applied,
#: ``source`` = the hand)
TELEOP_APPLIED = '/lfd/sim/teleop_applied'
#: every e-stop change applied (sensor_msgs/TimeReference: ``header.stamp`` = sim time from which
#: the halt holds, ``time_ref`` = the sim time of the previous command check, i.e. the earliest
#: the message can have been taken; ``source`` = 'engaged' or 'cleared')
ESTOP_APPLIED = '/lfd/sim/estop_applied'
#: how long after the last teleop target the loop keeps waiting on the commands between steps
TELEOP_LIVE_S = 1.0
LATCHED = latched_qos()


class Commands:
    """The commands of ``bridge`` (its world, its offset and its senders' watch)."""

    def __init__(self, bridge: SimBridgeNode) -> None:
        self.bridge, self.world, robot = bridge, bridge.world, bridge.world.robot
        self._log = bridge.get_logger()
        self.estopped = False
        self.last_check = 0.0
        self._ik_warned = 0.0
        self._rejected_at: dict[str, float] = {}
        self.last_target = -float('inf')        # monotonic time of the last teleop target
        self.applied_pub = bridge.create_publisher(TimeReference, TELEOP_APPLIED, 100)
        self.estop_pub = bridge.create_publisher(TimeReference, ESTOP_APPLIED, LATCHED)
        self.node = rclpy.create_node(
            f'_{bridge.get_name()}_commands', context=bridge.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        cmd, res = self.node.create_subscription, bridge.resolve_topic_name
        self._subs: list[tuple[Any, Callable[[Any, int], None]]] = [
            (cmd(Bool, res(topics.ESTOP), lambda *_: None, LATCHED),
             lambda m, _t: self.apply_estop(bool(m.data))),
            (cmd(JointTrajectoryMsg, res(topics.JOINT_TRAJECTORY), lambda *_: None, 10),
             lambda m, _t: self.apply_trajectory(m))]
        for hand in robot.arms:
            self._subs.append(
                (cmd(PoseStamped, res(topics.teleop_target(hand)), lambda *_: None, 100),
                 lambda m, t, h=hand: self.apply_target(h, m, t)))   # type: ignore[misc]
        for hand in robot.grippers:
            self._subs.append(
                (cmd(Float64, res(topics.teleop_gripper(hand)), lambda *_: None, 100),
                 lambda m, _t, h=hand: self.apply_gripper(h, float(m.data))))  # type: ignore
        self._handles = [sub.handle for sub, _ in self._subs]
        self._wait_set = _rclpy.WaitSet(len(self._subs), 0, 0, 0, 0, 0,
                                        self.node.context.handle)

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` s (the GIL released) until a command is ready to take.

        Only while someone teleoperates (a target applied within ``TELEOP_LIVE_S``): the wait
        set costs about 5 % of a core at 500 Hz over a plain sleep (measured, sim_bridge
        alone), so an idle simulation sleeps, and the first target after a pause waits for the
        next step (at most one state period)."""
        if time.monotonic() - self.last_target > TELEOP_LIVE_S:
            time.sleep(timeout)
            return False
        ws, handles = self._wait_set, self._handles
        with contextlib.ExitStack() as stack:
            for h in handles:
                stack.enter_context(h)
            ws.clear_entities()
            for h in handles:
                ws.add_subscription(h)
            ws.wait(max(0, int(timeout * 1e9)))
            return bool(ws.get_ready_entities('subscription'))

    def take(self) -> int:
        """Apply every pending command, the e-stop first; the number taken."""
        n = 0
        for sub, apply in self._subs:
            while True:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, False)
                if taken is None:
                    break
                n += 1
                apply(taken[0], int(taken[1].get('source_timestamp', 0)))
        return n

    def trajectory_publishers(self) -> set[str]:
        """The nodes publishing on the trajectory topic (the graph's view)."""
        topic = self.bridge.resolve_topic_name(topics.JOINT_TRAJECTORY)
        return {info.node_name for info in self.node.get_publishers_info_by_topic(topic)}

    def apply_estop(self, engaged: bool) -> None:
        """Engaged: halt now (the trajectory dropped, every joint held where it is measured,
        teleop ramps stopped) and refuse commands until cleared."""
        if engaged:
            self.world.halt()
        changed = engaged != self.estopped
        self.estopped = engaged
        if not changed:
            return
        now = self.bridge.sim_time
        self.estop_pub.publish(conv.time_reference(
            round(now * 1e9), round(self.last_check * 1e9),
            'engaged' if engaged else 'cleared', TimeReference))
        if engaged:    # (rclpy: one severity per call site)
            self._log.warning(f'emergency stop engaged at t={now:.3f} s: trajectories, teleop '
                              'and gripper commands refused until cleared')
        else:
            self._log.info(f'emergency stop cleared at t={now:.3f} s')

    def _refuse_under_estop(self) -> None:
        if self.estopped:
            raise val.RequestError(f'the emergency stop is engaged ({topics.ESTOP})')

    def apply_trajectory(self, msg: JointTrajectoryMsg) -> None:
        try:
            self._refuse_under_estop()
            val.check_count(len(msg.points), 'trajectory points', val.TRAJECTORY_POINTS_MAX)
            val.check_count(len(msg.joint_names), 'trajectory joints',
                            val.TRAJECTORY_JOINTS_MAX)
            stamp = conv.stamp_to_sec(msg.header.stamp)
            start = 0.0 if stamp == 0 else max(stamp - self.bridge.offset, 1e-9)
            names, times, pos, vel, acc = conv.joint_trajectory_points(msg)
            traj = JointTrajectory(tuple(names), tuple(times), tuple(map(tuple, pos)),
                                   tuple(map(tuple, vel)), tuple(map(tuple, acc)), start)
            kind = self.world.set_trajectory(traj)
            senders = self.bridge.senders
            senders.trajectory_from = senders.senders_of_trajectory(self.trajectory_publishers)
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self._log.error(f'trajectory rejected: {val.error_message(err)}')
            return
        clipped = self.world.trajectory.clipped
        self._log.info(f'trajectory accepted: {len(traj.joint_names)} joints, '
                       f'{len(traj.times)} points, {kind} interpolation'
                       + (f'; clipped to the joint limits: {", ".join(clipped)}'
                          if clipped else ''))

    def apply_target(self, hand: str, msg: PoseStamped, sent_ns: int = 0) -> None:
        pose = conv.pose_to_array(msg.pose)
        try:
            self._refuse_under_estop()
            val.check_finite(pose, f'{hand} hand target pose')
            quat = pose[3:] if np.linalg.norm(pose[3:]) > 1e-6 else None
            result = self.world.set_hand_target(hand, pose[:3], quat)
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self._log_rejected(f'{hand} hand target rejected: {val.error_message(err)}')
            return
        self.last_target = time.monotonic()
        if self.applied_pub.get_subscription_count():
            self.applied_pub.publish(conv.time_reference(time.time_ns(), sent_ns, hand,
                                                         TimeReference))
        if self.bridge.viewer is not None:
            self.bridge.viewer.targets[hand] = pose
        now = time.monotonic()
        if not result.success and result.pos_error > 0.005 and now - self._ik_warned > 1.0:
            self._ik_warned = now
            self._log.warning(
                f'{hand} hand target unreachable within the joint limits: tracking it '
                f'{result.pos_error * 100:.1f} cm / {np.degrees(result.rot_error):.1f} deg away')

    def apply_gripper(self, hand: str, value: float) -> None:
        try:
            self._refuse_under_estop()
            self.world.set_gripper(hand, value)
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self._log_rejected(f'{hand} gripper command rejected: {val.error_message(err)}')

    def _log_rejected(self, text: str) -> None:
        """Log a rejected streaming command, at most once a second per kind (teleop streams
        at up to 1 kHz)."""
        kind = text.split(':', 1)[0]
        now = time.monotonic()
        if now - self._rejected_at.get(kind, -1e9) >= 1.0:
            self._rejected_at[kind] = now
            self._log.error(text)


def configure_trajectories(node: Any, world: Any, policy: str) -> None:
    """Joint limits (the model's, with its URDF's), ``limit_policy`` and JTC's goal
    constraints as parameters: ``constraints.goal_time`` (s) and
    ``constraints.<joint>.goal`` (rad or m, 0: not checked) per controlled joint, declared
    on ``node``, configure ``world``'s trajectories.

    Raises:
        ParameterError: the values do not fit the world's trajectories.
    """
    kin = world.kin
    limits = {n: (float(kin.lower[i]), float(kin.upper[i]))
              for i, n in enumerate(kin.joint_names)
              if np.isfinite(kin.lower[i]) or np.isfinite(kin.upper[i])}
    goal_time = params.declare_one(node, 'constraints.goal_time', 0.0, params.ParamInfo(
        "JTC's goal_time: a finished trajectory's joints must be within their goal "
        'tolerances this long after its end (0: at its end)', range=params.NON_NEGATIVE,
        unit='s'))
    tol = {n: params.declare_one(node, f'constraints.{n}.goal', 0.0, params.ParamInfo(
               f"JTC's goal tolerance of {n} (0: not checked)", range=params.NON_NEGATIVE,
               unit='rad or m'))
           for n in world.actuated}
    try:
        world.trajectory.configure(limits=limits, limit_policy=policy, goal_tolerance=tol,
                                   goal_time=goal_time)
    except LfdError as err:
        raise params.ParameterError(str(err)) from None
