"""``sim_bridge``: MuJoCo simulation of a robot in the stick-grasp scene, as a ROS 2 node.

Thin: the physics, control, trajectories and teleoperation are :class:`lfd_ros.sim.world.SimWorld`.
The node steps it at 1 kHz (paced by ``real_time_factor``; 0 = as fast as possible), publishes
``/clock`` and the state at ``rate`` Hz, and turns messages into world commands:

- pub: ``/clock``, ``/joint_states``, ``/lfd/wrench/<sensor>``, ``/lfd/imu``,
  ``/lfd/<hand>_hand/{pose,twist,gripper}``, ``/lfd/object/pose``, ``/lfd/goal/pose``;
- sub: ``/lfd/joint_trajectory`` (JointTrajectoryController semantics),
  ``/lfd/teleop/<hand>_hand/target`` (PoseStamped, by IK), ``/lfd/teleop/<hand>_hand/gripper``;
- srv: ``/lfd/sim/reset`` (lfd_msgs/ResetSim), ``/lfd/sim/pause`` (std_srvs/SetBool).

Simulation time stays monotonic across resets (the world restarts at 0; the node adds an offset).
On divergence the node logs the error, resets the world and goes on; it never publishes the bad
state.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, TwistStamped, WrenchStamped
from lfd_msgs.msg import GripperState
from lfd_msgs.srv import ResetSim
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
from lfd_ros.sim.demonstrator import ready_configuration
from lfd_ros.sim.errors import PhysicsError, SimError
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.trajectory import JointTrajectory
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
        self.world = SimWorld(robot, scene_config(robot))
        self.robot = self.world.robot
        obj = [float(v) for v in gp('object_pose').value]
        goal = [float(v) for v in gp('goal_pose').value]
        self._default_obj = obj if len(obj) == 7 else None
        self._default_goal = goal if len(goal) == 7 else None
        self._offset = 0.0
        self._reset_args: dict[str, object] = {}
        self._reset(self._default_obj, self._default_goal, bool(gp('ready').value))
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

    def _stamp(self) -> Time:
        return conv.sec_to_stamp(self.sim_time, Time)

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
    def trajectory_callback(self, msg: JointTrajectoryMsg) -> None:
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
        pose = conv.pose_to_array(msg.pose)
        quat = pose[3:] if np.linalg.norm(pose[3:]) > 1e-6 else None
        try:
            result = self.world.set_hand_target(hand, pose[:3], quat)
        except LfdError as err:
            self.get_logger().error(f'{hand} hand target rejected: {err}')
            return
        now = time.monotonic()
        if not result.success and result.pos_error > 0.005 and now - self._ik_warned > 1.0:
            self._ik_warned = now
            self.get_logger().warning(
                f'{hand} hand target unreachable within the joint limits: tracking it '
                f'{result.pos_error * 100:.1f} cm / {np.degrees(result.rot_error):.1f} deg away')

    def gripper_callback(self, hand: str, msg: Float64) -> None:
        try:
            self.world.set_gripper(hand, float(msg.data))
        except LfdError as err:
            self.get_logger().error(f'{hand} gripper command rejected: {err}')

    def reset_callback(self, request: ResetSim.Request,
                       response: ResetSim.Response) -> ResetSim.Response:
        def pose(p: Pose, default: list[float] | None) -> list[float] | None:
            arr = conv.pose_to_array(p)
            return default if np.linalg.norm(arr[3:]) < 1e-9 else arr.tolist()
        obj = pose(request.parameters.object_pose, self._default_obj)
        goal = pose(request.parameters.goal_pose, self._default_goal)
        try:
            self._reset(obj, goal, bool(request.ready))
        except LfdError as err:
            response.success, response.message = False, str(err)
            return response
        response.success = True
        response.message = f'reset at t={self.sim_time:.3f} s'
        return response

    def pause_callback(self, request: SetBool.Request,
                       response: SetBool.Response) -> SetBool.Response:
        self.paused = bool(request.data)
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -------------------------------------------------------------- publishing
    def publish_clock(self) -> None:
        msg = Clock()
        msg.clock = self._stamp()
        self.clock_pub.publish(msg)

    def publish_state(self) -> None:
        w = self.world
        stamp = self._stamp()
        names, q, qd, eff = w.joint_state()
        js = JointState()
        js.header.stamp = stamp
        js.name = names
        js.position, js.velocity, js.effort = q.tolist(), qd.tolist(), eff.tolist()
        self.joint_pub.publish(js)
        for name, pub in self.wrench_pubs.items():
            force, torque = w.wrench(name)
            msg = WrenchStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = self.robot.wrench_sensors[name].site
            f, t = msg.wrench.force, msg.wrench.torque
            f.x, f.y, f.z = (float(v) for v in force)
            t.x, t.y, t.z = (float(v) for v in torque)
            pub.publish(msg)
        if self.imu_pub is not None:
            quat, gyro, acc = w.imu()
            imu = Imu()
            imu.header.stamp = stamp
            imu.header.frame_id = self.robot.imu.site if self.robot.imu else ''
            o = imu.orientation
            o.w, o.x, o.y, o.z = (float(v) for v in quat)
            a, g = imu.linear_acceleration, imu.angular_velocity
            g.x, g.y, g.z = (float(v) for v in gyro)
            a.x, a.y, a.z = (float(v) for v in acc)
            self.imu_pub.publish(imu)
        for hand, pub in self.pose_pubs.items():
            pos, quat = w.hand_pose(hand)
            pub.publish(self._pose_msg(stamp, [*pos, *quat]))
            lin, ang = w.hand_twist(hand)
            tw = TwistStamped()
            tw.header.stamp = stamp
            tw.header.frame_id = FRAME
            tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z = (float(v) for v in lin)
            tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z = (float(v) for v in ang)
            self.twist_pubs[hand].publish(tw)
        for hand, pub in self.grip_pubs.items():
            g = w.gripper(hand)
            gm = GripperState()
            gm.header.stamp = stamp
            gm.hand = hand
            gm.opening = g.opening
            gm.command = g.command if g.command == g.command else -1.0
            gm.in_contact = g.in_contact
            gm.grip_force = g.grip_force
            pub.publish(gm)
        self.object_pub.publish(self._pose_msg(stamp, w.object_pose()))
        self.goal_pub.publish(self._pose_msg(stamp, w.goal_pose()))

    def _pose_msg(self, stamp: Time, values: object) -> PoseStamped:
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME
        msg.pose = conv.array_to_pose(values, Pose)
        return msg

    # -------------------------------------------------------------------- loop
    def run(self, executor: SingleThreadedExecutor) -> None:
        """Step, publish, serve callbacks and pace until shutdown (or ``duration``)."""
        dt = self.world.physics.timestep
        wall0, sim0 = time.monotonic(), self.sim_time
        self.publish_clock()
        self.publish_state()
        while rclpy.ok(context=self.context):
            executor.spin_once(timeout_sec=0.0)
            if self.paused:
                executor.spin_once(timeout_sec=0.01)
                wall0, sim0 = time.monotonic(), self.sim_time
                continue
            try:
                self.world.step(self.steps_per_publish)
            except PhysicsError as err:
                self.diverged += 1
                self.get_logger().error(f'{err}; resetting the simulation')
                self.world.physics.reset()
                self._reset(**self._reset_args)  # type: ignore[arg-type]
                wall0, sim0 = time.monotonic(), self.sim_time
                continue
            self.publish_clock()
            self.publish_state()
            if self.duration > 0 and self.sim_time >= self.duration:
                break
            if self.rtf > 0:
                ahead = (self.sim_time - sim0) / self.rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    executor.spin_once(timeout_sec=ahead)
                    late = (self.sim_time - sim0) / self.rtf - (time.monotonic() - wall0)
                    if late > 0:
                        time.sleep(late)
                elif ahead < -0.5:   # far behind wall clock: do not try to catch up
                    wall0, sim0 = time.monotonic(), self.sim_time
        del dt


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    try:
        node = SimBridgeNode()
    except (LfdError, ValueError) as err:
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
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main(sys.argv)
