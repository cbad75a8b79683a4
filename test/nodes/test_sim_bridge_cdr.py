"""The bridge's pre-laid-out CDR templates equal rclpy's serialization (the reference)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from lfd_msgs.msg import GripperState  # noqa: E402

from lfd_ros.nodes import sim_bridge_cdr as cdr  # noqa: E402

RNG = np.random.default_rng(7)


def _same(data: bytes, msg: object) -> None:
    """Same length as rclpy's encoding and decodes to the same message (padding bytes are not
    compared: Fast-CDR leaves them uninitialized)."""
    ref = serialize_message(msg)
    assert len(data) == len(ref)
    assert deserialize_message(data, type(msg)) == msg
    assert deserialize_message(ref, type(msg)) == msg


@pytest.mark.parametrize('frame', ['world', 'rh_force', ''])
def test_pose_wrench_twist(frame: str) -> None:
    v = RNG.normal(size=7)
    t = cdr.pose_stamped(frame)
    t.stamp(12, 345)
    t.floats('pose', v)
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 12, 345, frame
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(x) for x in v)
    _same(t.data(), msg)
    for cls in (WrenchStamped, TwistStamped):
        w = RNG.normal(size=6)
        t = cdr.vector_pair_stamped(frame)
        t.stamp(1, 2)
        t.floats('values', w)
        m = cls()
        m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 1, 2, frame
        a, b = (m.wrench.force, m.wrench.torque) if cls is WrenchStamped else \
            (m.twist.linear, m.twist.angular)
        a.x, a.y, a.z, b.x, b.y, b.z = (float(x) for x in w)
        _same(t.data(), m)


def test_clock_and_imu() -> None:
    t = cdr.clock()
    t.stamp(3, 999_999_999)
    m = Clock()
    m.clock.sec, m.clock.nanosec = 3, 999_999_999
    _same(t.data(), m)
    t = cdr.imu('imu')
    q, g, a = RNG.normal(size=4), RNG.normal(size=3), RNG.normal(size=3)
    t.stamp(5, 6)
    t.floats('orientation', q)
    t.floats('angular_velocity', g)
    t.floats('linear_acceleration', a)
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 5, 6, 'imu'
    o = m.orientation
    o.x, o.y, o.z, o.w = (float(x) for x in q)
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(x) for x in g)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
        float(x) for x in a)
    _same(t.data(), m)


@pytest.mark.parametrize('hand', ['right', 'left'])
def test_gripper_state(hand: str) -> None:
    t = cdr.gripper_state(hand)
    t.stamp(7, 8)
    t.floats('opening_command', [0.03, 1.0])
    t.flag('in_contact', True)
    t.floats('grip_force', [12.5])
    m = GripperState()
    m.header.stamp.sec, m.header.stamp.nanosec = 7, 8
    m.hand, m.opening, m.command, m.in_contact, m.grip_force = hand, 0.03, 1.0, True, 12.5
    _same(t.data(), m)


@pytest.mark.parametrize('names', [['A'], ['R_SHOULDER_P', 'R_ELBOW_P', 'NECK_Y'],
                                   [f'J{i}' * (i % 4 + 1) for i in range(44)]])
def test_joint_state(names: list[str]) -> None:
    n = len(names)
    pos, vel, eff = RNG.normal(size=(3, n))
    t = cdr.joint_state(names)
    t.stamp(9, 10)
    t.floats('position', pos)
    t.floats('velocity', vel)
    t.floats('effort', eff)
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = 9, 10
    m.name = names
    m.position, m.velocity, m.effort = pos.tolist(), vel.tolist(), eff.tolist()
    _same(t.data(), m)
