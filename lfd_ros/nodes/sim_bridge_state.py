"""The sim bridge's state publication: ``/clock`` and every state topic, from serialized-message
templates (:mod:`lfd_ros.nodes.sim_bridge_cdr`: rclpy's message conversion would cost most of
the loop at 500 Hz).

A state topic nobody subscribes to is neither computed nor published (:meth:`StatePublisher.
refresh_listeners`, every ``listen_period`` s). The publishers keep ``history_depth`` samples
(reliable): a subscriber starved of CPU for a while still gets every sample (a depth of 10 lost
them at 1 kHz). ``/clock`` and the perception poses (object, goal) are slower than the state
(:func:`due`): the object and goal poses, which a real robot gets from its vision system, are
published at ``perception_rate`` (100 Hz by default, at most the state rate; the segmenter's
rate); ``/clock`` at ``clock_rate`` (100 Hz by default, at most the state rate): every node on
simulation time takes each /clock message in its executor, and 100 Hz is what they need (timers
up to 100 Hz, stamps to 10 ms; the state messages carry their own exact stamps).

Each state topic at the state rate also has a throttled copy, ``<topic>_throttle``
(:func:`lfd_ros.topics.throttled`), published every ``throttle_period`` of simulation time
with the same bytes, for the consumers that need no more (the segmenter works at 100 Hz). Each
message a subscriber takes costs the publisher in the DDS write (measured: one subscriber of
every state topic at 500 Hz added 30 % of a core to sim_bridge), so a consumer at a fifth of
the rate costs it a fifth.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from lfd_msgs.msg import GripperState

from lfd_ros import topics
from lfd_ros.nodes import sim_bridge_cdr as cdr

FRAME = 'world'


def due(now: float, next_at: float, period: float) -> bool:
    """Whether a stream slower than the state (``period`` s, next due at ``next_at``) is due
    at simulation time ``now``; a reset that moved the time back makes it due at once."""
    return not (next_at - 2 * period <= now < next_at - 1e-9)


class StatePublisher:
    """The state publishers of ``node`` for ``world`` (stamped with ``sim_time()``)."""

    def __init__(self, node: Any, world: Any, sim_time: Callable[[], float], *, depth: int,
                 clock_period: float, perception_period: float,
                 throttle_period: float = 0.0) -> None:
        self.world, self.robot, self.sim_time = world, world.robot, sim_time
        self.clock_period, self.perception_period = clock_period, perception_period
        self.throttle_period = throttle_period
        self._next_clock = 0.0
        self._next_perception = 0.0
        self._next_throttle = 0.0
        self._throttle_due = False
        pub, robot = node.create_publisher, world.robot
        self.clock_pub = pub(Clock, topics.CLOCK, depth)
        self.joint_pub = pub(JointState, topics.JOINT_STATES, depth)
        self.wrench_pubs = {n: pub(WrenchStamped, topics.wrench(n), depth)
                            for n in robot.wrench_sensors}
        self.imu_pub = pub(Imu, topics.IMU, depth) if robot.imu else None
        self.pose_pubs = {h: pub(PoseStamped, topics.hand_pose(h), depth) for h in robot.arms}
        self.twist_pubs = {h: pub(TwistStamped, topics.hand_twist(h), depth)
                           for h in robot.arms}
        self.grip_pubs = {h: pub(GripperState, topics.gripper_state(h), depth)
                          for h in robot.grippers}
        self.object_pub = pub(PoseStamped, topics.OBJECT_POSE, depth)
        self.goal_pub = pub(PoseStamped, topics.GOAL_POSE, depth)
        #: id(publisher at the state rate) -> the publisher of its throttled copy
        self._throttled: dict[int, Any] = {}
        if throttle_period > 0:
            for p in (self.joint_pub, *self.wrench_pubs.values(), self.imu_pub,
                      *self.pose_pubs.values(), *self.twist_pubs.values(),
                      *self.grip_pubs.values()):
                if p is not None:
                    self._throttled[id(p)] = pub(p.msg_type, topics.throttled(p.topic_name),
                                                 depth)
        self._heard: dict[int, bool] = {}

    def make_messages(self) -> None:
        """The serialized-message templates, and which publishers are heard."""
        robot = self.robot
        self._clock_t = cdr.clock()
        self._js_t = cdr.joint_state(self.world.joint_names)
        self._wrench_t = {n: cdr.vector_pair_stamped(s.site)
                          for n, s in robot.wrench_sensors.items()}
        self._imu_t = cdr.imu(robot.imu.site) if robot.imu else None
        self._pose_t = {h: cdr.pose_stamped(FRAME) for h in robot.arms}
        self._twist_t = {h: cdr.vector_pair_stamped(FRAME) for h in robot.arms}
        self._grip_t = {h: cdr.gripper_state(h) for h in robot.grippers}
        self._object_t = cdr.pose_stamped(FRAME)
        self._goal_t = cdr.pose_stamped(FRAME)
        self._sec, self._nanosec = 0, 0
        self._state_pubs = [self.clock_pub, self.joint_pub, *self.wrench_pubs.values(),
                            *([self.imu_pub] if self.imu_pub is not None else []),
                            *self.pose_pubs.values(), *self.twist_pubs.values(),
                            *self.grip_pubs.values(), self.object_pub, self.goal_pub,
                            *self._throttled.values()]
        self._heard = {}
        self.refresh_listeners()

    def refresh_listeners(self) -> None:
        """Which state publishers have a matched subscriber (read every ``listen_period``):
        a topic nobody subscribes to is neither computed nor published."""
        self._heard = {id(p): p.get_subscription_count() > 0 for p in self._state_pubs}

    def _on(self, pub: object) -> bool:
        """Whether ``pub``'s message is to be built this step: its topic is heard, or its
        throttled copy is heard and due."""
        if self._heard.get(id(pub), True):
            return True
        copy = self._throttled.get(id(pub))
        return copy is not None and self._throttle_due and self._heard.get(id(copy), True)

    def _send(self, pub: Any, data: bytes) -> None:
        """Publish ``data`` on ``pub`` where heard, and on its throttled copy when due."""
        if self._heard.get(id(pub), True):
            pub.publish(data)
        copy = self._throttled.get(id(pub))
        if copy is not None and self._throttle_due and self._heard.get(id(copy), True):
            copy.publish(data)

    def publish_clock(self) -> None:
        """Stamp the state with the current simulation time; /clock when it is due."""
        sec, nanosec = divmod(round(self.sim_time() * 1e9), 1_000_000_000)
        self._sec, self._nanosec = int(sec), int(nanosec)
        t = self.sim_time()
        if not due(t, self._next_clock, self.clock_period):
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

    def _vectors(self, t: cdr.Template, pub: Any, first: np.ndarray, second: np.ndarray) -> None:
        t.stamp(self._sec, self._nanosec)
        t.floats('values', np.concatenate([first, second]))
        self._send(pub, t.data())

    def publish_state(self) -> None:
        """Publish every state topic someone subscribes to, stamped with the current
        simulation time (and the throttled copies when due)."""
        w, on = self.world, self._on
        now = self.sim_time()
        self._throttle_due = self.throttle_period > 0 and due(now, self._next_throttle,
                                                               self.throttle_period)
        if self._throttle_due:
            self._next_throttle = now + self.throttle_period - 1e-9
        if on(self.joint_pub):
            _, q, qd, eff = w.joint_state()
            js = self._js_t
            js.stamp(self._sec, self._nanosec)
            js.floats('position', q)
            js.floats('velocity', qd)
            js.floats('effort', eff)
            self._send(self.joint_pub, js.data())
        for name, pub in self.wrench_pubs.items():
            if on(pub):
                self._vectors(self._wrench_t[name], pub, *w.wrench(name))
        if self.imu_pub is not None and self._imu_t is not None and on(self.imu_pub):
            quat, gyro, acc = w.imu()
            t = self._imu_t
            t.stamp(self._sec, self._nanosec)
            t.floats('orientation', [quat[1], quat[2], quat[3], quat[0]])
            t.floats('angular_velocity', gyro)
            t.floats('linear_acceleration', acc)
            self._send(self.imu_pub, t.data())
        for hand, pub in self.pose_pubs.items():
            if on(pub):
                pos, quat = w.hand_pose(hand)
                self._send(pub, self._pose(self._pose_t[hand], pos, quat))
            if on(self.twist_pubs[hand]):
                self._vectors(self._twist_t[hand], self.twist_pubs[hand], *w.hand_twist(hand))
        self._publish_grippers()
        self._publish_perception()

    def _publish_grippers(self) -> None:
        for hand, pub in self.grip_pubs.items():
            if not self._on(pub):
                continue
            g = self.world.gripper(hand)
            t = self._grip_t[hand]
            t.stamp(self._sec, self._nanosec)
            t.floats('opening_command', [g.opening, g.command if g.command == g.command
                                         else -1.0])
            t.flag('in_contact', g.in_contact)
            t.floats('grip_force', [g.grip_force])
            self._send(pub, t.data())

    def _publish_perception(self) -> None:
        """The object and goal poses, at the (slower) perception rate."""
        now = self.sim_time()
        if not due(now, self._next_perception, self.perception_period):
            return
        self._next_perception = now + self.perception_period - 1e-9
        if self._on(self.object_pub):
            obj = self.world.object_pose()
            self.object_pub.publish(self._pose(self._object_t, obj[:3], obj[3:]))
        if self._on(self.goal_pub):
            goal = self.world.goal_pose()
            self.goal_pub.publish(self._pose(self._goal_t, goal[:3], goal[3:]))
