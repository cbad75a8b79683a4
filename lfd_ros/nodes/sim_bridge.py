"""``sim_bridge``: MuJoCo simulation of a robot in the stick-grasp scene, as a ROS 2 node.

Thin: the physics, control, trajectories and teleoperation are :class:`lfd_ros.sim.world.SimWorld`.
The node steps it at 1 kHz (paced by ``real_time_factor``; 0 = as fast as possible), publishes
``/clock`` and the state at ``rate`` Hz, and turns messages into world commands:

- pub: ``/clock``, ``/joint_states``, ``/lfd/wrench/<sensor>``, ``/lfd/imu``,
  ``/lfd/<hand>_hand/{pose,twist,gripper}``, ``/lfd/object/pose``, ``/lfd/goal/pose``;
- sub: ``/lfd/joint_trajectory`` (JointTrajectoryController semantics),
  ``/lfd/teleop/<hand>_hand/target`` (PoseStamped, by IK), ``/lfd/teleop/<hand>_hand/gripper``;
- srv: ``/lfd/sim/reset`` (lfd_msgs/ResetSim), ``/lfd/sim/pause`` (std_srvs/SetBool).

The commands (trajectories, teleop targets and gripper commands, and the e-stop) are taken by
the simulation loop itself between steps (:mod:`~lfd_ros.nodes.sim_bridge_commands`: JTC
semantics, the e-stop, limits, bounds; commands are never fatal). The ROS executor spins the
services in a background thread; they queue their work for the loop and wait for it, so the
world is touched by one thread only. The state, ``/clock`` and the perceived object and goal
poses are published as :mod:`~lfd_ros.nodes.sim_bridge_state` says (only topics someone
subscribes to; ``/clock`` at ``clock_rate``, the poses at ``perception_rate``).
``real_time_factor`` can be changed at run time (``ros2 param set`` or any SetParameters call),
e.g. to run an unattended execution faster than real time. Simulation time stays monotonic
across resets (the world restarts at 0; the node adds an offset).
On divergence the node logs the error, resets the world and goes on; it never publishes the bad
state. ``constraints.goal_time`` and ``constraints.<joint>.goal`` (JTC's parameters) judge each
finished trajectory, reported on ``/lfd/joint_trajectory/outcome`` (lfd_msgs/TrajectoryOutcome).

Node faults (issue 14): when a node of ``trajectory_senders`` (['skill_server']) dies while a
trajectory it sent runs, the arm holds where it is within about 1 s, logged and reported on
``/lfd/joint_trajectory/outcome`` (``arrived`` false, the message naming the sender;
:mod:`~lfd_ros.nodes.sim_bridge_senders`).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import Pose
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool

from lfd_msgs.srv import ResetSim

from lfd_ros import LfdError, topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import head_camera, params, runtime
from lfd_ros.nodes import sim_bridge_loop as loop
from lfd_ros.nodes.runtime import StopRequest
from lfd_ros.nodes.sim_bridge_commands import (
    ESTOP_APPLIED,
    TELEOP_APPLIED,
    Commands,
    configure_trajectories,
)
from lfd_ros.nodes.sim_bridge_senders import SenderWatch
from lfd_ros.nodes.sim_bridge_state import FRAME, StatePublisher
from lfd_ros.nodes.specs.sim_bridge import SimBridgeParams
from lfd_ros.sim.demonstrator import ready_configuration
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.snapshots import Snapshotter
from lfd_ros.sim.tasks import get_task
from lfd_ros.sim.viewer import open_viewer
from lfd_ros.sim.world import SimWorld

#: how each finished JointTrajectory ended (lfd_msgs/TrajectoryOutcome)
TRAJECTORY_OUTCOME = '/lfd/joint_trajectory/outcome'
__all__ = ['ESTOP_APPLIED', 'FRAME', 'TELEOP_APPLIED', 'TRAJECTORY_OUTCOME', 'SimBridgeNode',
           'main']


class SimBridgeNode(Node):
    """The simulation node; :meth:`run` is its loop (physics, pacing, publishing, callbacks)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('sim_bridge', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, False)], **kwargs)
        self.params = p = params.declare(self, SimBridgeParams, on_change=self._on_params)
        self.rate, self.rtf, self.duration = p.rate, p.real_time_factor, p.duration
        self.listen_period = p.listen_period
        robot = load_robot(p.robot, jvrc1_dir=p.jvrc1_dir or None, floating=p.floating)
        scene = get_task(p.task).scene(robot) if p.task else scene_config(robot)
        self.world = SimWorld(robot, scene, max_qvel=p.max_velocity)
        self.robot = self.world.robot
        # the default [0.0]: the scene's pose (the spec admits [0.0] or a 7-value pose)
        self._default_obj = list(p.object_pose) if len(p.object_pose) == 7 else None
        self._default_goal = list(p.goal_pose) if len(p.goal_pose) == 7 else None
        self.offset = 0.0
        self.inbox = loop.Inbox()      # work for the simulation thread
        self.reset_args: dict[str, object] = {}
        self.reset_world(self._default_obj, self._default_goal, p.ready)
        self.snapshots = Snapshotter(self.world.physics, p.snapshot_dir) if p.snapshot_dir \
            else None
        self.snapshot_period, self.next_snapshot = p.snapshot_period, 0.0
        self.viewer = open_viewer(self.world) if p.viewer else None
        self.head_camera = head_camera.from_parameters(self, self.world, p)
        dt = self.world.physics.timestep
        self.steps_per_publish = max(1, int(round(1.0 / (self.rate * dt))))
        self.paused, self.diverged, self.repace = False, 0, False
        self.state = StatePublisher(self, self.world, lambda: self.sim_time,
                                    depth=p.history_depth, clock_period=1.0 / p.clock_rate,
                                    perception_period=1.0 / p.perception_rate,
                                    throttle_period=(1.0 / p.throttle_rate
                                                     if p.throttle_rate > 0 else 0.0))
        self.description_pub = self._publish_description()
        self.commands = Commands(self)
        self.command_node: Node = self.commands.node
        from lfd_msgs.msg import TrajectoryOutcome
        self._outcome_cls = TrajectoryOutcome
        self.outcome_pub = self.create_publisher(TrajectoryOutcome, TRAJECTORY_OUTCOME, 10)
        configure_trajectories(self, self.world, p.limit_policy)
        self.senders = SenderWatch(self, self.world,
                                   [str(n) for n in p.trajectory_senders if n],
                                   grace=p.sender_grace, inbox=self.inbox,
                                   on_lost=self._sender_lost)
        self.create_service(ResetSim, topics.SIM_RESET, self.reset_callback)
        self.create_service(SetBool, topics.SIM_PAUSE, self.pause_callback)
        self.get_logger().info(
            f'robot {self.robot.name!r}: {len(self.world.joint_names)} joints, '
            f'{len(self.world.actuated)} motors; physics {1 / dt:.0f} Hz, publishing '
            f'{self.rate:g} Hz, real-time factor {self.rtf:g}')

    # ------------------------------------------------------------------ time
    @property
    def sim_time(self) -> float:
        return self.offset + self.world.time

    def _publish_description(self) -> object | None:
        """The robot's URDF on /robot_description, latched (as robot_state_publisher does)."""
        urdf = self.robot.robot_description()
        if urdf is None:
            return None
        from std_msgs.msg import String

        from lfd_ros.sim.description import ROBOT_DESCRIPTION_TOPIC
        pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, latched_qos())
        pub.publish(String(data=urdf))
        return pub

    def reset_world(self, obj: list[float] | None, goal: list[float] | None, ready: bool) -> None:
        """Reset the world; the clock offset moves only when the reset is done (a refused
        reset changes nothing)."""
        elapsed = self.world.time
        q = None
        if ready:
            hand = self.world.robot.grasp_hand
            q = ready_configuration(self.world.kin, self.world.home(), hand,
                                    self.world.robot.arms[hand])
        self.world.reset(object_pose=obj, goal_pose=goal, q=q)
        self.offset += elapsed
        self.reset_args = {'obj': obj, 'goal': goal, 'ready': ready}

    def _sender_lost(self, name: str, held: list[str]) -> None:
        """The trajectory ``name`` sent was held: its sender is gone."""
        text = (f'held: the sender of the running trajectory, {name}, is gone (its heartbeat '
                f'ran out); {len(held)} joint(s) held where they are')
        self.get_logger().warning(f'trajectory {text}')
        self.outcome_pub.publish(conv.trajectory_outcome(
            arrived=False, message=text, end_time=self.sim_time, joint_names=held,
            position_errors=[float('nan')] * len(held),   # nan: not judged
            goal_tolerances=[0.0] * len(held), stamp_ns=round(self.sim_time * 1e9),
            cls=self._outcome_cls, frame_id=FRAME))

    def _check_outcome(self) -> None:
        """Publish how a finished trajectory ended (JTC's goal constraints), once."""
        w = self.world
        out = w.trajectory.check(w.time, w.actuated_positions())
        if out is None:
            return
        self.outcome_pub.publish(conv.trajectory_outcome(
            arrived=out.arrived, message=out.message, end_time=out.end_time + self.offset,
            joint_names=out.joint_names, position_errors=out.errors,
            goal_tolerances=out.tolerances, stamp_ns=round(self.sim_time * 1e9),
            cls=self._outcome_cls, frame_id=FRAME))
        if not out.arrived:
            self.get_logger().warning(f'trajectory: {out.message}')

    # ------------------------------------------------------------- callbacks
    def _on_params(self, new: SimBridgeParams, changed: frozenset[str]) -> str | None:
        """Run-time changes (validated by the spec): ``real_time_factor``."""
        self.params = new
        if 'real_time_factor' in changed:
            self.rtf = new.real_time_factor
            self.repace = True
            self.get_logger().info(f'real-time factor {self.rtf:g}')
        return None

    @val.answer_errors(lambda node: node.get_logger().error)
    def reset_callback(self, request: ResetSim.Request,
                       response: ResetSim.Response) -> ResetSim.Response:
        def pose(p: Pose, default: list[float] | None, what: str) -> list[float] | None:
            arr = conv.pose_to_array(p)   # position (0, 0, 0): the default pose
            if not np.any(arr[:3]):
                return default
            return val.check_pose7(arr.tolist(), what)
        obj = pose(request.parameters.object_pose, self._default_obj, 'object_pose')
        goal = pose(request.parameters.goal_pose, self._default_goal, 'goal_pose')
        try:
            self.inbox.call(lambda: self.reset_world(obj, goal, bool(request.ready)))
        except LfdError as err:
            response.success, response.message = False, str(err)
            return response
        response.success = True
        response.message = f'reset at t={self.offset:.3f} s'
        return response

    def pause_callback(self, request: SetBool.Request,
                       response: SetBool.Response) -> SetBool.Response:
        self.paused = bool(request.data)
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -------------------------------------------------------------------- loop
    def drain(self) -> None:
        """The queued work, the commands, the senders' grace periods, a finished trajectory."""
        self.inbox.run_pending()
        self.commands.take()
        if self.senders.lost_at:
            self.senders.check()
        self.commands.last_check = self.sim_time
        self._check_outcome()

    def run(self, stop: StopRequest) -> None:
        """The simulation loop (:func:`lfd_ros.nodes.sim_bridge_loop.run`) until ``stop``."""
        loop.run(self, stop)


def _close_viewer(node: SimBridgeNode, _reason: str) -> None:
    """The viewer's window closes in the main thread before the process exits."""
    if node.viewer is not None:
        node.viewer.close()
        node.viewer = None


COMPONENT = runtime.Component(SimBridgeNode, 'sim_bridge', loop=SimBridgeNode.run,
                              on_stop=_close_viewer,
                              helper_nodes=lambda node: [node.command_node])
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
