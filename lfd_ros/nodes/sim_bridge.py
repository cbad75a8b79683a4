"""``sim_bridge``: MuJoCo simulation of a robot in the stick-grasp scene, as a ROS 2 node.

Thin: the physics, control, trajectories and teleoperation are :class:`lfd_ros.sim.world.SimWorld`.
The node steps it at 1 kHz (paced by ``real_time_factor``; 0 = as fast as possible), publishes
``/clock`` and the state at ``rate`` Hz, and turns messages into world commands:

- pub: ``/clock``, ``/joint_states``, ``/lfd/wrench/<sensor>``, ``/lfd/imu``,
  ``/lfd/<hand>_hand/{pose,twist,gripper}``, ``/lfd/object/pose``, ``/lfd/goal/pose``;
- sub: ``/lfd/joint_trajectory`` (JointTrajectoryController semantics),
  ``/lfd/teleop/<hand>_hand/target`` (PoseStamped, by IK), ``/lfd/teleop/<hand>_hand/gripper``;
- srv: ``/lfd/sim/reset`` (lfd_msgs/ResetSim), ``/lfd/sim/pause`` (std_srvs/SetBool).

The ROS executor spins in a background thread; its callbacks only queue commands that the
simulation loop applies between steps (services wait for that), so the world is touched by one
thread only. Simulation time stays monotonic across resets (the world restarts at 0; the node
adds an offset).
On divergence the node logs the error, resets the world and goes on; it never publishes the bad
state.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseStamped, TwistStamped, WrenchStamped
from lfd_msgs.msg import GripperState
from lfd_msgs.srv import ResetSim
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from lfd_ros import LfdError, topics
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import head_camera
from lfd_ros.nodes import sim_bridge_cdr as cdr
from lfd_ros.sim.demonstrator import ready_configuration
from lfd_ros.sim.errors import PhysicsError, SimError
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.snapshots import Snapshotter
from lfd_ros.sim.trajectory import JointTrajectory
from lfd_ros.sim.viewer import open_viewer
from lfd_ros.sim.world import SimWorld

FRAME = 'world'


class SimBridgeNode(Node):
    """The simulation node; :meth:`run` is its loop (physics, pacing, publishing, callbacks)."""

    def __init__(self) -> None:
        super().__init__('sim_bridge', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.declare_parameter('robot', 'default')
        self.declare_parameter('jvrc1_dir', '')
        self.declare_parameter('floating', False)
        self.declare_parameter('rate', 500.0)
        self.declare_parameter('real_time_factor', 1.0)
        self.declare_parameter('object_pose', [0.0])
        self.declare_parameter('goal_pose', [0.0])
        self.declare_parameter('ready', False)
        self.declare_parameter('duration', 0.0)     # stop after this much sim time (0: never)
        self.declare_parameter('max_velocity', 200.0)   # faster joints: divergence, reset
        self.declare_parameter('snapshot_dir', '')   # save PNG frames there (headless GL)
        self.declare_parameter('snapshot_period', 0.1)  # sim seconds between frames
        self.declare_parameter('viewer', False)   # MuJoCo's interactive viewer (needs a display)
        gp = self.get_parameter
        self.rate = float(gp('rate').value)
        self.rtf = float(gp('real_time_factor').value)
        if not self.rate > 0:
            msg = f'rate must be > 0 Hz, got {self.rate}'
            raise ValueError(msg)
        if self.rtf < 0:
            msg = f'real_time_factor must be >= 0 (0 = as fast as possible), got {self.rtf}'
            raise ValueError(msg)
        self.duration = float(gp('duration').value)
        robot = load_robot(str(gp('robot').value), jvrc1_dir=str(gp('jvrc1_dir').value) or None,
                           floating=bool(gp('floating').value))
        self.world = SimWorld(robot, scene_config(robot),
                              max_qvel=float(gp('max_velocity').value))
        self.robot = self.world.robot
        obj = [float(v) for v in gp('object_pose').value]
        goal = [float(v) for v in gp('goal_pose').value]
        self._default_obj = obj if len(obj) == 7 else None
        self._default_goal = goal if len(goal) == 7 else None
        self._offset = 0.0
        self._inbox: deque[Callable[[], None]] = deque()
        self._reset_args: dict[str, object] = {}
        self._reset(self._default_obj, self._default_goal, bool(gp('ready').value))
        self.snapshots: Snapshotter | None = None
        self.snapshot_period = float(gp('snapshot_period').value)
        self._next_snapshot = 0.0
        if str(gp('snapshot_dir').value):
            self.snapshots = Snapshotter(self.world.physics, str(gp('snapshot_dir').value))
        self.viewer = open_viewer(self.world) if bool(gp('viewer').value) else None
        self.head_camera = head_camera.from_parameters(self, self.world)
        dt = self.world.physics.timestep
        self.steps_per_publish = max(1, int(round(1.0 / (self.rate * dt))))
        self.paused = False
        self.diverged = 0

        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, 10)
        self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, 10)
        self.wrench_pubs = {name: self.create_publisher(WrenchStamped, topics.wrench(name), 10)
                            for name in self.robot.wrench_sensors}
        self.imu_pub = self.create_publisher(Imu, topics.IMU, 10) if self.robot.imu else None
        self.pose_pubs = {h: self.create_publisher(PoseStamped, topics.hand_pose(h), 10)
                          for h in self.robot.arms}
        self.twist_pubs = {h: self.create_publisher(TwistStamped, topics.hand_twist(h), 10)
                           for h in self.robot.arms}
        self.grip_pubs = {h: self.create_publisher(GripperState, topics.gripper_state(h), 10)
                          for h in self.robot.grippers}
        self.object_pub = self.create_publisher(PoseStamped, topics.OBJECT_POSE, 10)
        self.goal_pub = self.create_publisher(PoseStamped, topics.GOAL_POSE, 10)
        self.create_subscription(JointTrajectoryMsg, topics.JOINT_TRAJECTORY,
                                 self.trajectory_callback, 10)
        for hand in self.robot.arms:
            self.create_subscription(PoseStamped, topics.teleop_target(hand),
                                     lambda msg, h=hand: self.target_callback(h, msg), 10)
        for hand in self.robot.grippers:
            self.create_subscription(Float64, topics.teleop_gripper(hand),
                                     lambda msg, h=hand: self.gripper_callback(h, msg), 10)
        self.create_service(ResetSim, topics.SIM_RESET, self.reset_callback)
        self.create_service(SetBool, topics.SIM_PAUSE, self.pause_callback)
        self._ik_warned = 0.0
        self.get_logger().info(
            f'robot {self.robot.name!r}: {len(self.world.joint_names)} joints, '
            f'{len(self.world.actuated)} motors; physics {1 / dt:.0f} Hz, publishing '
            f'{self.rate:g} Hz, real-time factor {self.rtf:g}')

    # ------------------------------------------------------------------ time
    @property
    def sim_time(self) -> float:
        return self._offset + self.world.time

    def _reset(self, obj: list[float] | None, goal: list[float] | None, ready: bool) -> None:
        self._offset += self.world.time
        q = None
        if ready:
            hand = self.world.robot.grasp_hand
            q = ready_configuration(self.world.kin, self.world.home(), hand,
                                    self.world.robot.arms[hand])
        self.world.reset(object_pose=obj, goal_pose=goal, q=q)
        self._reset_args = {'obj': obj, 'goal': goal, 'ready': ready}

    # ------------------------------------------------------------- callbacks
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

    def trajectory_callback(self, msg: JointTrajectoryMsg) -> None:
        self._inbox.append(lambda: self._apply_trajectory(msg))

    def _apply_trajectory(self, msg: JointTrajectoryMsg) -> None:
        stamp = conv.stamp_to_sec(msg.header.stamp)
        start = 0.0 if stamp == 0 else max(stamp - self._offset, 1e-9)
        names, times, pos, vel, acc = conv.joint_trajectory_points(msg)
        traj = JointTrajectory(tuple(names), tuple(times), tuple(map(tuple, pos)),
                               tuple(map(tuple, vel)), tuple(map(tuple, acc)), start)
        try:
            kind = self.world.set_trajectory(traj)
        except SimError as err:
            self.get_logger().error(f'trajectory rejected: {err}')
            return
        self.get_logger().info(f'trajectory accepted: {len(traj.joint_names)} joints, '
                               f'{len(traj.times)} points, {kind} interpolation')

    def target_callback(self, hand: str, msg: PoseStamped) -> None:
        self._inbox.append(lambda: self._apply_target(hand, msg))

    def _apply_target(self, hand: str, msg: PoseStamped) -> None:
        pose = conv.pose_to_array(msg.pose)
        quat = pose[3:] if np.linalg.norm(pose[3:]) > 1e-6 else None
        try:
            result = self.world.set_hand_target(hand, pose[:3], quat)
        except LfdError as err:
            self.get_logger().error(f'{hand} hand target rejected: {err}')
            return
        if self.viewer is not None:
            self.viewer.targets[hand] = pose
        now = time.monotonic()
        if not result.success and result.pos_error > 0.005 and now - self._ik_warned > 1.0:
            self._ik_warned = now
            self.get_logger().warning(
                f'{hand} hand target unreachable within the joint limits: tracking it '
                f'{result.pos_error * 100:.1f} cm / {np.degrees(result.rot_error):.1f} deg away')

    def gripper_callback(self, hand: str, msg: Float64) -> None:
        self._inbox.append(lambda: self._apply_gripper(hand, float(msg.data)))

    def _apply_gripper(self, hand: str, value: float) -> None:
        try:
            self.world.set_gripper(hand, value)
        except LfdError as err:
            self.get_logger().error(f'{hand} gripper command rejected: {err}')

    def reset_callback(self, request: ResetSim.Request,
                       response: ResetSim.Response) -> ResetSim.Response:
        def pose(p: Pose, default: list[float] | None) -> list[float] | None:
            arr = conv.pose_to_array(p)   # position (0, 0, 0): the default pose
            return default if not np.any(arr[:3]) else arr.tolist()
        obj = pose(request.parameters.object_pose, self._default_obj)
        goal = pose(request.parameters.goal_pose, self._default_goal)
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

    def _tick_stamp(self) -> None:
        sec, nanosec = divmod(round(self.sim_time * 1e9), 1_000_000_000)
        self._sec, self._nanosec = int(sec), int(nanosec)

    def publish_clock(self) -> None:
        self._tick_stamp()
        self._clock_t.stamp(self._sec, self._nanosec)
        self.clock_pub.publish(self._clock_t.data())

    def _pose(self, t: cdr.Template, pos: np.ndarray, quat_wxyz: np.ndarray) -> bytes:
        t.stamp(self._sec, self._nanosec)
        t.floats('pose', [pos[0], pos[1], pos[2], quat_wxyz[1], quat_wxyz[2], quat_wxyz[3],
                          quat_wxyz[0]])
        return t.data()

    def publish_state(self) -> None:
        """Publish every state topic, stamped with the current simulation time."""
        w = self.world
        sec, ns = self._sec, self._nanosec
        _, q, qd, eff = w.joint_state()
        js = self._js_t
        js.stamp(sec, ns)
        js.floats('position', q)
        js.floats('velocity', qd)
        js.floats('effort', eff)
        self.joint_pub.publish(js.data())
        for name, pub in self.wrench_pubs.items():
            force, torque = w.wrench(name)
            t = self._wrench_t[name]
            t.stamp(sec, ns)
            t.floats('values', np.concatenate([force, torque]))
            pub.publish(t.data())
        if self.imu_pub is not None and self._imu_t is not None:
            quat, gyro, acc = w.imu()
            t = self._imu_t
            t.stamp(sec, ns)
            t.floats('orientation', [quat[1], quat[2], quat[3], quat[0]])
            t.floats('angular_velocity', gyro)
            t.floats('linear_acceleration', acc)
            self.imu_pub.publish(t.data())
        for hand, pub in self.pose_pubs.items():
            pos, quat = w.hand_pose(hand)
            pub.publish(self._pose(self._pose_t[hand], pos, quat))
            lin, ang = w.hand_twist(hand)
            t = self._twist_t[hand]
            t.stamp(sec, ns)
            t.floats('values', np.concatenate([lin, ang]))
            self.twist_pubs[hand].publish(t.data())
        for hand, pub in self.grip_pubs.items():
            g = w.gripper(hand)
            t = self._grip_t[hand]
            t.stamp(sec, ns)
            t.floats('opening_command', [g.opening, g.command if g.command == g.command
                                         else -1.0])
            t.flag('in_contact', g.in_contact)
            t.floats('grip_force', [g.grip_force])
            pub.publish(t.data())
        obj = w.object_pose()
        self.object_pub.publish(self._pose(self._object_t, obj[:3], obj[3:]))
        goal = w.goal_pose()
        self.goal_pub.publish(self._pose(self._goal_t, goal[:3], goal[3:]))

    # -------------------------------------------------------------------- loop
    def _drain(self) -> None:
        while self._inbox:
            self._inbox.popleft()()

    def run(self, executor: SingleThreadedExecutor) -> None:
        """Step, publish and pace until shutdown (or ``duration``); the executor spins in a
        background thread meanwhile."""
        self._make_messages()
        spinner = threading.Thread(target=_spin, args=(executor,), daemon=True)
        spinner.start()
        self.spinner = spinner
        wall0, sim0 = time.monotonic(), self.sim_time
        self.publish_clock()
        self.publish_state()
        last_good = self.sim_time
        while rclpy.ok(context=self.context):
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
            if self.rtf > 0:
                ahead = (self.sim_time - sim0) / self.rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -0.5:   # far behind wall clock: do not try to catch up
                    wall0, sim0 = time.monotonic(), self.sim_time


def _spin(executor: SingleThreadedExecutor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt):
        pass
    except Exception:  # the context went away while a callback ran: the loop ends too
        pass


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    try:
        node = SimBridgeNode()
    except (LfdError, ValueError, InvalidParameterTypeException) as err:
        print(f'sim_bridge: error: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.run(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=2.0)
        spinner = getattr(node, 'spinner', None)
        if spinner is not None:
            spinner.join(timeout=5.0)
        if spinner is None or not spinner.is_alive():
            node.destroy_node()     # never under a spinner that is still in its wait set
        rclpy.try_shutdown()
    # a clean stop: leave without interpreter finalization, which can crash (SIGSEGV seen
    # once in a CI run) while the DDS and MuJoCo extensions tear down under a daemon thread
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == '__main__':
    main(sys.argv)
