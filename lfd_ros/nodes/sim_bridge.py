"""``sim_bridge``: MuJoCo simulation of a robot in the stick-grasp scene, as a ROS 2 node.

Thin: the physics, control, trajectories and teleoperation are :class:`lfd_ros.sim.world.SimWorld`.
The node steps it at 1 kHz (paced by ``real_time_factor``; 0 = as fast as possible), publishes
``/clock`` and the state at ``rate`` Hz, and turns messages into world commands:

- pub: ``/clock``, ``/joint_states``, ``/lfd/wrench/<sensor>``, ``/lfd/imu``,
  ``/lfd/<hand>_hand/{pose,twist,gripper}``, ``/lfd/object/pose``, ``/lfd/goal/pose``;
- sub: ``/lfd/joint_trajectory`` (JointTrajectoryController semantics),
  ``/lfd/teleop/<hand>_hand/target`` (PoseStamped, by IK), ``/lfd/teleop/<hand>_hand/gripper``;
- srv: ``/lfd/sim/reset`` (lfd_msgs/ResetSim), ``/lfd/sim/pause`` (std_srvs/SetBool).

The commands (trajectories, teleop targets and gripper commands) are taken by the simulation
loop itself between steps, from subscriptions on a helper node that no executor spins: a command
waits at most one step (every applied teleop target is reported on ``/lfd/sim/teleop_applied``,
sensor_msgs/TimeReference, while someone subscribes to it: its DDS source time and the wall time
it was applied). The ROS executor spins the services in a background thread; they queue their
work for the loop and wait for it, so the world is touched by one thread only. A state topic
nobody subscribes to is neither computed nor published (checked every ``listen_period`` s); the
state publishers keep ``history_depth`` samples, so a briefly starved subscriber loses nothing.
The object and goal poses, which a real robot gets from its vision system, are published at
``perception_rate`` (100 Hz by default, at most the state rate; the segmenter's rate).
``/clock`` is published at ``clock_rate`` (100 Hz by default, at most the state rate): every node
on simulation time takes each /clock message in its executor, and 100 Hz is what they need
(timers up to 100 Hz, stamps to 10 ms; the state messages carry their own exact stamps).
``real_time_factor`` can be changed at run time (``ros2 param set`` or any SetParameters call),
e.g. to run an unattended execution faster than real time. Simulation time stays monotonic
across resets (the world restarts at 0; the node adds an offset).
On divergence the node logs the error, resets the world and goes on; it never publishes the bad
state.

Safety and JTC semantics (issue 14): ``/lfd/estop`` (std_msgs/Bool, transient local) true halts
the arm at the next loop iteration (every joint held where it is measured:
:meth:`SimWorld.halt`) and refuses trajectories, teleop targets and gripper commands until
false; each change is reported on ``/lfd/sim/estop_applied``. Trajectories ending in the past
are rejected; targets beyond the joint limits are refused (``limit_policy`` 'refuse', default)
or clipped ('clip', logged); ``constraints.goal_time`` and ``constraints.<joint>.goal`` (JTC's
parameters) judge each finished trajectory, reported on ``/lfd/joint_trajectory/outcome``
(lfd_msgs/TrajectoryOutcome). Commands are bounded (points, joints) and never fatal.

Node faults (issue 14): when a node of ``trajectory_senders`` (['skill_server']) dies while a
trajectory it sent runs, its heartbeat (:mod:`lfd_ros.nodes.heartbeat`) runs out and the arm
holds where it is (the trajectory's joints at their measured positions, a gripper at its
command: JTC's hold on a lost goal), within about 1 s (the 0.5 s lease and ``sender_grace``,
0.5 s, for a heartbeat late under load); it is logged and reported on
``/lfd/joint_trajectory/outcome`` (``arrived`` false, the message naming the sender).
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, TimeReference
from std_msgs.msg import Float64
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from lfd_msgs.msg import GripperState
from lfd_msgs.srv import ResetSim

from lfd_ros import LfdError, topics
from lfd_ros.core import validation as val
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import head_camera, params, runtime
from lfd_ros.nodes import sim_bridge_cdr as cdr
from lfd_ros.nodes.runtime import StopRequest
from lfd_ros.nodes.specs.sim_bridge import SimBridgeParams
from lfd_ros.sim.demonstrator import ready_configuration
from lfd_ros.sim.errors import PhysicsError, SimError
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.snapshots import Snapshotter
from lfd_ros.sim.tasks import get_task
from lfd_ros.sim.trajectory import JointTrajectory
from lfd_ros.sim.viewer import open_viewer
from lfd_ros.sim.world import SimWorld

FRAME = 'world'
#: every applied teleop target, for measuring the teleoperation latency (sensor_msgs/TimeReference:
#: ``time_ref`` = the command's DDS source timestamp, ``header.stamp`` = wall time when applied,
#: ``source`` = the hand)
TELEOP_APPLIED = '/lfd/sim/teleop_applied'
#: every e-stop change applied (sensor_msgs/TimeReference: ``header.stamp`` = sim time from which
#: the halt holds, ``time_ref`` = the sim time of the previous command check, i.e. the earliest
#: the message can have been taken; ``source`` = 'engaged' or 'cleared')
ESTOP_APPLIED = '/lfd/sim/estop_applied'
#: how each finished JointTrajectory ended (lfd_msgs/TrajectoryOutcome)
TRAJECTORY_OUTCOME = '/lfd/joint_trajectory/outcome'


class SimBridgeNode(Node):
    """The simulation node; :meth:`run` is its loop (physics, pacing, publishing, callbacks)."""

    def __init__(self) -> None:
        super().__init__('sim_bridge', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.params = p = params.declare(self, SimBridgeParams, on_change=self._on_params)
        self.rate = p.rate
        self.rtf = p.real_time_factor
        self.duration = p.duration
        self.listen_period = p.listen_period
        clock_rate = p.clock_rate
        self.clock_period = 1.0 / clock_rate
        self._next_clock = 0.0
        self.perception_period = 1.0 / p.perception_rate
        self._next_perception = 0.0
        robot = load_robot(p.robot, jvrc1_dir=p.jvrc1_dir or None, floating=p.floating)
        scene = get_task(p.task).scene(robot) if p.task else scene_config(robot)
        self.world = SimWorld(robot, scene, max_qvel=p.max_velocity)
        self.robot = self.world.robot
        # the default [0.0]: the scene's pose (the spec admits [0.0] or a 7-value pose)
        self._default_obj = list(p.object_pose) if len(p.object_pose) == 7 else None
        self._default_goal = list(p.goal_pose) if len(p.goal_pose) == 7 else None
        self._offset = 0.0
        self._inbox: deque[Callable[[], object]] = deque()
        self._reset_args: dict[str, object] = {}
        self._reset(self._default_obj, self._default_goal, p.ready)
        self.snapshots: Snapshotter | None = None
        self.snapshot_period = p.snapshot_period
        self._next_snapshot = 0.0
        if p.snapshot_dir:
            self.snapshots = Snapshotter(self.world.physics, p.snapshot_dir)
        self.viewer = open_viewer(self.world) if p.viewer else None
        self.head_camera = head_camera.from_parameters(self, self.world, p)
        dt = self.world.physics.timestep
        self.steps_per_publish = max(1, int(round(1.0 / (self.rate * dt))))
        self.paused = False
        self.diverged = 0

        # state publishers keep ``history_depth`` samples (reliable): a subscriber starved of
        # CPU for a while still gets every sample (a depth of 10 lost them at 1 kHz)
        depth = p.history_depth
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, depth)
        self.description_pub = self._publish_description()
        self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, depth)
        self.wrench_pubs = {name: self.create_publisher(WrenchStamped, topics.wrench(name), depth)
                            for name in self.robot.wrench_sensors}
        self.imu_pub = (self.create_publisher(Imu, topics.IMU, depth) if self.robot.imu
                        else None)
        self.pose_pubs = {h: self.create_publisher(PoseStamped, topics.hand_pose(h), depth)
                          for h in self.robot.arms}
        self.twist_pubs = {h: self.create_publisher(TwistStamped, topics.hand_twist(h), depth)
                           for h in self.robot.arms}
        self.grip_pubs = {h: self.create_publisher(GripperState, topics.gripper_state(h), depth)
                          for h in self.robot.grippers}
        self.object_pub = self.create_publisher(PoseStamped, topics.OBJECT_POSE, depth)
        self.goal_pub = self.create_publisher(PoseStamped, topics.GOAL_POSE, depth)
        self.applied_pub = self.create_publisher(TimeReference, TELEOP_APPLIED, 100)
        # commands: taken by the simulation loop itself between steps (a helper node that no
        # executor spins), so a command waits at most one step, never for the executor thread
        self.command_node = rclpy.create_node(
            f'_{self.get_name()}_commands', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        cmd = self.command_node.create_subscription
        res = self.resolve_topic_name
        self._commands: list[tuple[object, Callable[[Any, int], None]]] = [
            (cmd(JointTrajectoryMsg, res(topics.JOINT_TRAJECTORY), lambda *_: None, 10),
             lambda m, _t: self._apply_trajectory(m))]
        for hand in self.robot.arms:
            self._commands.append(
                (cmd(PoseStamped, res(topics.teleop_target(hand)), lambda *_: None, 100),
                 lambda m, t, h=hand: self._apply_target(h, m, t)))   # type: ignore[misc]
        for hand in self.robot.grippers:
            self._commands.append(
                (cmd(Float64, res(topics.teleop_gripper(hand)), lambda *_: None, 100),
                 lambda m, _t, h=hand: self._apply_gripper(h, float(m.data))))  # type: ignore
        # the e-stop: taken first in every loop iteration (before any trajectory), latched
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool
        self.estopped = False
        self._last_check = 0.0
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self._commands.insert(0, (cmd(Bool, res(topics.ESTOP), lambda *_: None, latched),
                                  lambda m, _t: self._apply_estop(bool(m.data))))
        self.estop_pub = self.create_publisher(TimeReference, ESTOP_APPLIED, latched)
        from lfd_msgs.msg import TrajectoryOutcome
        self._outcome_cls = TrajectoryOutcome
        self.outcome_pub = self.create_publisher(TrajectoryOutcome, TRAJECTORY_OUTCOME, 10)
        self._configure_trajectories()
        self._watch_trajectory_senders()
        self.create_service(ResetSim, topics.SIM_RESET, self.reset_callback)
        self.create_service(SetBool, topics.SIM_PAUSE, self.pause_callback)
        self._ik_warned = 0.0
        self._repace = False
        self.get_logger().info(
            f'robot {self.robot.name!r}: {len(self.world.joint_names)} joints, '
            f'{len(self.world.actuated)} motors; physics {1 / dt:.0f} Hz, publishing '
            f'{self.rate:g} Hz, real-time factor {self.rtf:g}')

    # ------------------------------------------------------------------ time
    @property
    def sim_time(self) -> float:
        return self._offset + self.world.time

    def _publish_description(self) -> object | None:
        """The robot's URDF on /robot_description, latched (as robot_state_publisher does)."""
        urdf = self.robot.robot_description()
        if urdf is None:
            return None
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import String

        from lfd_ros.sim.description import ROBOT_DESCRIPTION_TOPIC
        pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        pub.publish(String(data=urdf))
        return pub

    def _reset(self, obj: list[float] | None, goal: list[float] | None, ready: bool) -> None:
        """Reset the world; the clock offset moves only when the reset is done (a refused
        reset changes nothing)."""
        elapsed = self.world.time
        q = None
        if ready:
            hand = self.world.robot.grasp_hand
            q = ready_configuration(self.world.kin, self.world.home(), hand,
                                    self.world.robot.arms[hand])
        self.world.reset(object_pose=obj, goal_pose=goal, q=q)
        self._offset += elapsed
        self._reset_args = {'obj': obj, 'goal': goal, 'ready': ready}

    def _configure_trajectories(self) -> None:
        """Joint limits (the model's, with its URDF's), ``limit_policy`` and JTC's goal
        constraints as parameters: ``constraints.goal_time`` (s) and
        ``constraints.<joint>.goal`` (rad or m, 0: not checked) per controlled joint."""
        kin = self.world.kin
        limits = {n: (float(kin.lower[i]), float(kin.upper[i]))
                  for i, n in enumerate(kin.joint_names)
                  if np.isfinite(kin.lower[i]) or np.isfinite(kin.upper[i])}
        goal_time = params.declare_one(self, 'constraints.goal_time', 0.0, params.ParamInfo(
            "JTC's goal_time: a finished trajectory's joints must be within their goal "
            'tolerances this long after its end (0: at its end)', range=params.NON_NEGATIVE,
            unit='s'))
        tol = {n: params.declare_one(self, f'constraints.{n}.goal', 0.0, params.ParamInfo(
                   f"JTC's goal tolerance of {n} (0: not checked)", range=params.NON_NEGATIVE,
                   unit='rad or m'))
               for n in self.world.actuated}
        policy = self.params.limit_policy
        try:
            self.world.trajectory.configure(limits=limits, limit_policy=policy,
                                            goal_tolerance=tol, goal_time=goal_time)
        except LfdError as err:
            raise params.ParameterError(str(err)) from None

    def _watch_trajectory_senders(self) -> None:
        """Watch the heartbeat (:mod:`lfd_ros.nodes.heartbeat`) of each node of
        ``trajectory_senders``: when one dies (SIGKILL too: its lease runs out within about
        0.5 s) while a trajectory it sent runs, the arm holds where it is (:meth:`_sender_lost`)
        instead of finishing a motion nobody supervises any more. A heartbeat that comes back
        within ``sender_grace`` s was late, not dead (a starved process on a loaded machine:
        seen back within 0.3 s), and changes nothing. The liveliness events come in the
        executor's thread and are queued for the simulation loop (no polling, no per-message
        cost: nothing is ever published on a heartbeat)."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Empty

        from lfd_ros.nodes import heartbeat
        self.trajectory_senders = [str(n) for n in self.params.trajectory_senders if n]
        # who may have sent the running trajectory: the watched senders publishing on the
        # trajectory topic when it was accepted (DDS does not say which writer sent a sample)
        self._trajectory_from: set[str] = set()
        self.sender_grace = self.params.sender_grace      # node names and range: the spec
        self._sender_alive: dict[str, bool] = {}
        self._sender_lost_at: dict[str, float] = {}   # a lost heartbeat, in its grace period
        self._sender_subs = []
        for name in self.trajectory_senders:
            def changed(event: object, name: str = name) -> None:
                alive = getattr(event, 'alive_count', 0) > 0
                was = self._sender_alive.get(name)
                self._sender_alive[name] = alive
                if alive and was is None:
                    self.get_logger().info(f'trajectory sender {name}: heartbeat seen')
                if getattr(event, 'alive_count_change', 0) < 0 and not alive:
                    self.get_logger().info(f'trajectory sender {name}: heartbeat lost')
                    lost = time.monotonic()
                    self._inbox.append(lambda: self._sender_lost_at.setdefault(name, lost))
                elif (was is False and getattr(event, 'alive_count_change', 0) > 0
                      and getattr(event, 'not_alive_count_change', 0) >= 0):
                    # a heartbeat writer that was not there (a late one comes back from
                    # not-alive): the sender died and a new one started (a respawn quicker
                    # than sender_grace), so its trajectory is orphaned
                    def restarted() -> None:
                        self._sender_lost_at.pop(name, None)
                        self._sender_lost(name)
                    self._inbox.append(restarted)
            self._sender_subs.append(self.create_subscription(
                Empty, topics.heartbeat(name), lambda _msg: None, heartbeat.QOS,
                event_callbacks=SubscriptionEventCallbacks(liveliness=changed)))

    def _senders_of_trajectory(self) -> set[str]:
        """The watched senders among the publishers of the trajectory topic (all watched
        senders when the graph lists none yet: a trajectory arrived, so one publishes). With
        several publishers a trajectory is taken as every watched one's (DDS does not say
        which writer sent a sample)."""
        if not self.trajectory_senders:
            return set()
        topic = self.resolve_topic_name(topics.JOINT_TRAJECTORY)
        try:
            names = {info.node_name for info in
                     self.command_node.get_publishers_info_by_topic(topic)}
        except Exception:  # noqa: BLE001 - a graph query failing must not drop the command
            names = set()
        senders = names & set(self.trajectory_senders) if names else set(self.trajectory_senders)
        unseen = sorted(n for n in senders if not self._sender_alive.get(n))
        if unseen:
            self.get_logger().warning(
                f'trajectory from {", ".join(unseen)}, whose heartbeat is not seen yet: its '
                'death is noticed only once it is')
        return senders

    def _check_senders(self) -> None:
        """Each lost heartbeat whose grace period is over: back (late) or lost (dead)."""
        now = time.monotonic()
        for name, lost in list(self._sender_lost_at.items()):
            if self._sender_alive.get(name):
                del self._sender_lost_at[name]
                if name in self._trajectory_from and self.world.trajectory.active:
                    self.get_logger().info(f"{name}'s heartbeat was late ({now - lost:.2f} s), "
                                           'not lost: its trajectory goes on')
            elif now - lost >= self.sender_grace:
                del self._sender_lost_at[name]
                self._sender_lost(name)

    def _sender_lost(self, name: str) -> None:
        """``name`` lost its heartbeat: hold the arm if its trajectory is running (on the
        simulation thread)."""
        if name not in self._trajectory_from or not self.world.trajectory.active:
            return
        held = self.world.hold_trajectory()
        self._trajectory_from = set()
        text = (f'held: the sender of the running trajectory, {name}, is gone (its heartbeat '
                f'ran out); {len(held)} joint(s) held where they are')
        self.get_logger().warning(f'trajectory {text}')
        msg = self._outcome_cls(arrived=False, message=text, end_time=self.sim_time,
                                joint_names=held, position_errors=[float('nan')] * len(held),
                                goal_tolerances=[0.0] * len(held))   # nan: not judged
        msg.header.stamp = conv.ns_to_stamp(round(self.sim_time * 1e9), type(msg.header.stamp))
        msg.header.frame_id = FRAME
        self.outcome_pub.publish(msg)

    def _apply_estop(self, engaged: bool) -> None:
        """Engaged: halt now (the trajectory dropped, every joint held where it is measured,
        teleop ramps stopped) and refuse commands until cleared."""
        if engaged:
            self.world.halt()
        changed = engaged != self.estopped
        self.estopped = engaged
        if changed:
            rep = conv.time_reference(round(self.sim_time * 1e9), round(self._last_check * 1e9),
                                      'engaged' if engaged else 'cleared', TimeReference)
            self.estop_pub.publish(rep)
            if engaged:    # (rclpy: one severity per call site)
                self.get_logger().warning(
                    f'emergency stop engaged at t={self.sim_time:.3f} s: trajectories, teleop '
                    'and gripper commands refused until cleared')
            else:
                self.get_logger().info(f'emergency stop cleared at t={self.sim_time:.3f} s')

    def _check_outcome(self) -> None:
        """Publish how a finished trajectory ended (JTC's goal constraints), once."""
        w = self.world
        out = w.trajectory.check(w.time, w.actuated_positions())
        if out is None:
            return
        msg = self._outcome_cls(arrived=out.arrived, message=out.message,
                                end_time=out.end_time + self._offset,
                                joint_names=list(out.joint_names),
                                position_errors=list(out.errors),
                                goal_tolerances=list(out.tolerances))
        msg.header.stamp = conv.ns_to_stamp(round(self.sim_time * 1e9), type(msg.header.stamp))
        msg.header.frame_id = FRAME
        self.outcome_pub.publish(msg)
        if not out.arrived:
            self.get_logger().warning(f'trajectory: {out.message}')

    # ------------------------------------------------------------- callbacks
    def _on_params(self, new: SimBridgeParams, changed: frozenset[str]) -> str | None:
        """Run-time changes (validated by the spec): ``real_time_factor``."""
        self.params = new
        if 'real_time_factor' in changed:
            self.rtf = new.real_time_factor
            self._repace = True
            self.get_logger().info(f'real-time factor {self.rtf:g}')
        return None

    def _call(self, fn: Callable[[], object], timeout: float = 10.0) -> object:
        """Run ``fn`` on the simulation thread and wait for its result (for services)."""
        done = threading.Event()
        box: list[object] = []

        def job() -> None:
            try:
                box.append(fn())
            except Exception as err:  # handed back to the service thread
                box.append(err)
            done.set()
        self._inbox.append(job)
        if not done.wait(timeout):
            msg = 'the simulation loop did not answer in time'
            raise SimError(msg)
        if isinstance(box[0], Exception):
            raise box[0]
        return box[0]

    def _apply_trajectory(self, msg: JointTrajectoryMsg) -> None:
        try:
            if self.estopped:
                raise val.RequestError(f'the emergency stop is engaged ({topics.ESTOP})')
            val.check_count(len(msg.points), 'trajectory points', val.TRAJECTORY_POINTS_MAX)
            val.check_count(len(msg.joint_names), 'trajectory joints',
                            val.TRAJECTORY_JOINTS_MAX)
            stamp = conv.stamp_to_sec(msg.header.stamp)
            start = 0.0 if stamp == 0 else max(stamp - self._offset, 1e-9)
            names, times, pos, vel, acc = conv.joint_trajectory_points(msg)
            traj = JointTrajectory(tuple(names), tuple(times), tuple(map(tuple, pos)),
                                   tuple(map(tuple, vel)), tuple(map(tuple, acc)), start)
            kind = self.world.set_trajectory(traj)
            self._trajectory_from = self._senders_of_trajectory()
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self.get_logger().error(f'trajectory rejected: {val.error_message(err)}')
            return
        clipped = self.world.trajectory.clipped
        self.get_logger().info(f'trajectory accepted: {len(traj.joint_names)} joints, '
                               f'{len(traj.times)} points, {kind} interpolation'
                               + (f'; clipped to the joint limits: {", ".join(clipped)}'
                                  if clipped else ''))

    def _apply_target(self, hand: str, msg: PoseStamped, sent_ns: int = 0) -> None:
        pose = conv.pose_to_array(msg.pose)
        try:
            if self.estopped:
                raise val.RequestError(f'the emergency stop is engaged ({topics.ESTOP})')
            val.check_finite(pose, f'{hand} hand target pose')
            quat = pose[3:] if np.linalg.norm(pose[3:]) > 1e-6 else None
            result = self.world.set_hand_target(hand, pose[:3], quat)
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self._log_rejected(f'{hand} hand target rejected: {val.error_message(err)}')
            return
        if self.applied_pub.get_subscription_count():
            self.applied_pub.publish(conv.time_reference(time.time_ns(), sent_ns, hand,
                                                         TimeReference))
        if self.viewer is not None:
            self.viewer.targets[hand] = pose
        now = time.monotonic()
        if not result.success and result.pos_error > 0.005 and now - self._ik_warned > 1.0:
            self._ik_warned = now
            self.get_logger().warning(
                f'{hand} hand target unreachable within the joint limits: tracking it '
                f'{result.pos_error * 100:.1f} cm / {np.degrees(result.rot_error):.1f} deg away')

    def _apply_gripper(self, hand: str, value: float) -> None:
        try:
            if self.estopped:
                raise val.RequestError(f'the emergency stop is engaged ({topics.ESTOP})')
            self.world.set_gripper(hand, value)
        except Exception as err:  # noqa: BLE001 - a bad command is logged, never fatal
            self._log_rejected(f'{hand} gripper command rejected: {val.error_message(err)}')

    def _log_rejected(self, text: str) -> None:
        """Log a rejected streaming command, at most once a second per kind (teleop streams
        at up to 1 kHz)."""
        kind = text.split(':', 1)[0]
        now = time.monotonic()
        last = getattr(self, '_rejected_at', {})
        if now - last.get(kind, -1e9) >= 1.0:
            last[kind] = now
            self._rejected_at = last
            self.get_logger().error(text)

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
            self._call(lambda: self._reset(obj, goal, bool(request.ready)))
        except LfdError as err:
            response.success, response.message = False, str(err)
            return response
        response.success = True
        response.message = f'reset at t={self._offset:.3f} s'
        return response

    def pause_callback(self, request: SetBool.Request,
                       response: SetBool.Response) -> SetBool.Response:
        self.paused = bool(request.data)
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -------------------------------------------------------------- publishing
    def _make_messages(self) -> None:
        """Serialized-message templates (:mod:`lfd_ros.nodes.sim_bridge_cdr`): rclpy's message
        conversion would cost most of the loop at 500 Hz."""
        self._clock_t = cdr.clock()
        self._js_t = cdr.joint_state(self.world.joint_names)
        self._wrench_t = {n: cdr.vector_pair_stamped(s.site)
                          for n, s in self.robot.wrench_sensors.items()}
        self._imu_t = cdr.imu(self.robot.imu.site) if self.robot.imu else None
        self._pose_t = {h: cdr.pose_stamped(FRAME) for h in self.robot.arms}
        self._twist_t = {h: cdr.vector_pair_stamped(FRAME) for h in self.robot.arms}
        self._grip_t = {h: cdr.gripper_state(h) for h in self.robot.grippers}
        self._object_t = cdr.pose_stamped(FRAME)
        self._goal_t = cdr.pose_stamped(FRAME)
        self._sec, self._nanosec = 0, 0
        self._state_pubs = [self.clock_pub, self.joint_pub, *self.wrench_pubs.values(),
                            *([self.imu_pub] if self.imu_pub is not None else []),
                            *self.pose_pubs.values(), *self.twist_pubs.values(),
                            *self.grip_pubs.values(), self.object_pub, self.goal_pub]
        self._heard: dict[int, bool] = {}
        self.refresh_listeners()

    def _tick_stamp(self) -> None:
        sec, nanosec = divmod(round(self.sim_time * 1e9), 1_000_000_000)
        self._sec, self._nanosec = int(sec), int(nanosec)

    def refresh_listeners(self) -> None:
        """Which state publishers have a matched subscriber (read every ``listen_period``):
        a topic nobody subscribes to is neither computed nor published."""
        self._heard = {id(p): p.get_subscription_count() > 0 for p in self._state_pubs}

    def _on(self, pub: object) -> bool:
        return self._heard.get(id(pub), True)

    def publish_clock(self) -> None:
        self._tick_stamp()
        t = self.sim_time
        if not _due(t, self._next_clock, self.clock_period):
            return
        self._next_clock = t + self.clock_period - 1e-9
        if self._on(self.clock_pub):
            self._clock_t.stamp(self._sec, self._nanosec)
            self.clock_pub.publish(self._clock_t.data())

    def _pose(self, t: cdr.Template, pos: np.ndarray, quat_wxyz: np.ndarray) -> bytes:
        t.stamp(self._sec, self._nanosec)
        t.floats('pose', [pos[0], pos[1], pos[2], quat_wxyz[1], quat_wxyz[2], quat_wxyz[3],
                          quat_wxyz[0]])
        return t.data()

    def publish_state(self) -> None:
        """Publish every state topic someone subscribes to, stamped with the current
        simulation time."""
        w = self.world
        on = self._on
        sec, ns = self._sec, self._nanosec
        if on(self.joint_pub):
            _, q, qd, eff = w.joint_state()
            js = self._js_t
            js.stamp(sec, ns)
            js.floats('position', q)
            js.floats('velocity', qd)
            js.floats('effort', eff)
            self.joint_pub.publish(js.data())
        for name, pub in self.wrench_pubs.items():
            if not on(pub):
                continue
            force, torque = w.wrench(name)
            t = self._wrench_t[name]
            t.stamp(sec, ns)
            t.floats('values', np.concatenate([force, torque]))
            pub.publish(t.data())
        if self.imu_pub is not None and self._imu_t is not None and on(self.imu_pub):
            quat, gyro, acc = w.imu()
            t = self._imu_t
            t.stamp(sec, ns)
            t.floats('orientation', [quat[1], quat[2], quat[3], quat[0]])
            t.floats('angular_velocity', gyro)
            t.floats('linear_acceleration', acc)
            self.imu_pub.publish(t.data())
        for hand, pub in self.pose_pubs.items():
            if on(pub):
                pos, quat = w.hand_pose(hand)
                pub.publish(self._pose(self._pose_t[hand], pos, quat))
            if on(self.twist_pubs[hand]):
                lin, ang = w.hand_twist(hand)
                t = self._twist_t[hand]
                t.stamp(sec, ns)
                t.floats('values', np.concatenate([lin, ang]))
                self.twist_pubs[hand].publish(t.data())
        for hand, pub in self.grip_pubs.items():
            if not on(pub):
                continue
            g = w.gripper(hand)
            t = self._grip_t[hand]
            t.stamp(sec, ns)
            t.floats('opening_command', [g.opening, g.command if g.command == g.command
                                         else -1.0])
            t.flag('in_contact', g.in_contact)
            t.floats('grip_force', [g.grip_force])
            pub.publish(t.data())
        now = self.sim_time
        if _due(now, self._next_perception, self.perception_period):   # perception is slower
            self._next_perception = now + self.perception_period - 1e-9
            if on(self.object_pub):
                obj = w.object_pose()
                self.object_pub.publish(self._pose(self._object_t, obj[:3], obj[3:]))
            if on(self.goal_pub):
                goal = w.goal_pose()
                self.goal_pub.publish(self._pose(self._goal_t, goal[:3], goal[3:]))

    # -------------------------------------------------------------------- loop
    def _drain(self) -> None:
        while self._inbox:
            self._inbox.popleft()()
        for sub, apply in self._commands:
            while True:
                with sub.handle:  # type: ignore[attr-defined]
                    taken = sub.handle.take_message(sub.msg_type, False)  # type: ignore
                if taken is None:
                    break
                apply(taken[0], int(taken[1].get('source_timestamp', 0)))
        if self._sender_lost_at:
            self._check_senders()
        self._last_check = self.sim_time
        self._check_outcome()

    def run(self, stop: StopRequest) -> None:
        """Step, publish and pace until ``stop`` (or ``duration``); the runtime spins the
        executor in a background thread meanwhile."""
        self._make_messages()
        wall0, sim0 = time.monotonic(), self.sim_time
        self.publish_clock()
        self.publish_state()
        last_good = self.sim_time
        next_listen = time.monotonic()
        while not stop.is_set():
            if time.monotonic() >= next_listen:
                self.refresh_listeners()
                next_listen = time.monotonic() + self.listen_period
            self._drain()
            if self.paused:
                time.sleep(0.005)
                wall0, sim0 = time.monotonic(), self.sim_time
                continue
            try:
                self.world.step(self.steps_per_publish)
            except PhysicsError as err:
                self.diverged += 1
                self.get_logger().error(f'{err}; resetting the simulation')
                # MuJoCo may already have reset the state (time 0): keep the clock monotonic
                self._offset = max(self._offset + self.world.time, last_good)
                self.world.physics.reset()
                self._reset(**self._reset_args)  # type: ignore[arg-type]
                wall0, sim0 = time.monotonic(), self.sim_time
                continue
            try:
                self.publish_clock()
                self.publish_state()
            except Exception:
                if not rclpy.ok(context=self.context):
                    break       # shut down (SIGINT) between the check and the publication
                raise
            last_good = self.sim_time
            if self.snapshots is not None and self.sim_time >= self._next_snapshot:
                self.snapshots.save()
                self._next_snapshot = self.sim_time + self.snapshot_period
            if self.head_camera is not None:
                self.head_camera.tick(self.sim_time)
            if self.viewer is not None and not self.viewer.sync():
                break           # the viewer window was closed
            if self.duration > 0 and self.sim_time >= self.duration:
                break
            if self._repace:
                self._repace = False
                wall0, sim0 = time.monotonic(), self.sim_time
            if self.rtf > 0:
                ahead = (self.sim_time - sim0) / self.rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -0.5:   # far behind wall clock: do not try to catch up
                    wall0, sim0 = time.monotonic(), self.sim_time


def _due(now: float, next_at: float, period: float) -> bool:
    """Whether a stream slower than the state (``period`` s, next due at ``next_at``) is due
    at simulation time ``now``; a reset that moved the time back makes it due at once."""
    return not (next_at - 2 * period <= now < next_at - 1e-9)


def main(args: list[str] | None = None) -> None:
    sys.exit(runtime.run(SimBridgeNode, 'sim_bridge', args, loop=SimBridgeNode.run,
                         on_stop=_close_viewer, helper_nodes=lambda node: [node.command_node]))


def _close_viewer(node: SimBridgeNode, _reason: str) -> None:
    """The viewer's window closes in the main thread before the process exits."""
    if node.viewer is not None:
        node.viewer.close()
        node.viewer = None


if __name__ == '__main__':
    main(sys.argv)
