"""lfd_ros.core.features: sign continuity, online = offline rows, normalization, FK path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from synthetic_demos import demo_messages, write_demo_bag

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.errors import FeatureError
from lfd_ros.core.features import (
    Normalizer,
    OnlineExtractor,
    angular_velocity,
    cartesian_features,
    extract,
    message_features,
    normalize,
    quaternion_continuity,
)

ARM_XML = """
<mujoco>
  <worldbody>
    <body name="upper" pos="0 0 1">
      <joint name="R_SHOULDER_P" type="hinge" axis="0 1 0" range="-3 3"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03"/>
      <body name="lower" pos="0 0 -0.3">
        <joint name="R_ELBOW_P" type="hinge" axis="0 1 0" range="-3 3"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.03"/>
        <site name="tip" pos="0 0 -0.25"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_quaternion_continuity_flips_and_keeps_rotation() -> None:
    ang = np.linspace(0, 5, 50)
    q = np.stack([np.cos(ang / 2), 0 * ang, 0 * ang, np.sin(ang / 2)], axis=1)
    signs = np.where(np.random.default_rng(0).random(50) < 0.5, -1.0, 1.0)
    fixed = quaternion_continuity(q * signs[:, None])
    np.testing.assert_allclose(fixed, q, atol=1e-12)  # q[0] has w > 0
    assert (np.einsum('ij,ij->i', fixed[1:], fixed[:-1]) > 0).all()


def test_angular_velocity_of_constant_rotation_rate() -> None:
    dt, w = 0.01, 0.7
    t = np.arange(200) * dt
    q = np.stack([np.cos(w * t / 2), 0 * t, 0 * t, np.sin(w * t / 2)], axis=1)
    omega = angular_velocity(q, dt)
    np.testing.assert_allclose(omega[5:-5], [[0, 0, w]] * 190, atol=1e-4)


def test_online_rows_equal_offline_rows() -> None:
    msgs = list(demo_messages(duration=1.5, rate=130.0))  # source rate is not the base rate
    offline = extract(msgs, rate=100.0)
    online = OnlineExtractor(rate=100.0)
    ts, rows = [], []
    for m in msgs:
        t, r = online.update(*m)
        if len(t):
            ts.append(t)
            rows.append(r)
    t_on = np.concatenate(ts)
    x_on = np.concatenate(rows)
    assert online.feature_names_ == offline.feature_names
    n = min(len(t_on), len(offline.t))
    assert n >= len(offline.t) - 1
    np.testing.assert_allclose(t_on[:n], offline.t[:n], atol=1e-9)
    np.testing.assert_allclose(x_on[:n], offline.features[:n], atol=1e-9)
    assert online.phase_name_ == 'retreat'


def test_online_selected_features_only() -> None:
    wanted = ['right_hand/gripper_opening', 'joint/R_ELBOW_P/position']
    online = OnlineExtractor(rate=50.0, feature_names=wanted)
    got = [online.update(*m)[1] for m in demo_messages(duration=1.0, rate=100.0)]
    rows = np.concatenate(got)
    assert rows.shape[1] == 2 and online.feature_names_ == tuple(wanted)
    assert rows.shape[0] in (50, 51)
    np.testing.assert_allclose(rows[:5, 0], 0.08)


def test_message_features_ignores_other_topics() -> None:
    assert message_features('/lfd/goal/pose', 'geometry_msgs/msg/PoseStamped', None) == ([], [])
    assert message_features('/x', 'std_msgs/msg/String', None) == ([], [])
    with pytest.raises(FeatureError, match='no feature topics'):
        extract([])
    with pytest.raises(FeatureError, match='rate'):
        OnlineExtractor(rate=0)


def _demo(name: str, x: np.ndarray) -> Demonstration:
    return Demonstration(name=name, task='t', robot='r', t=np.arange(len(x)) / 10.0,
                         features=x, feature_names=('a', 'still', 'b'))


def test_normalizer_across_demos_constant_marked() -> None:
    d1 = _demo('1', np.array([[0.0, 5.0, 1.0], [2.0, 5.0, 1.0]]))
    d2 = _demo('2', np.array([[4.0, 5.0, 3.0], [1.0, 5.0, 1.0], [3.0, 5.0, 2.0]]))
    out, constant = normalize([d1, d2])
    np.testing.assert_array_equal(constant, [False, True, False])
    np.testing.assert_allclose(out[0].column('a'), [0.0, 0.5])
    np.testing.assert_allclose(out[1].column('a'), [1.0, 0.25, 0.75])
    np.testing.assert_allclose(out[1].column('b'), [1.0, 0.0, 0.5])
    np.testing.assert_array_equal(out[1].column('still'), 0.0)  # no division by zero
    assert np.isfinite(np.concatenate([o.features for o in out])).all()
    norm = Normalizer().fit([d1, d2])
    assert norm.constant_features() == ('still',)


def test_cartesian_features_by_forward_kinematics(tmp_path: Path) -> None:
    kinematics = pytest.importorskip('lfd_ros.core.kinematics')
    kin = kinematics.Kinematics.from_mjcf(ARM_XML, ee_frames={'right': 'tip'})
    from lfd_ros.io.demos import load_demonstration
    path = write_demo_bag(tmp_path / 'nocart', duration=2.0, with_cartesian=False)
    demo = load_demonstration(path, kinematics=kin, hands=['right'])
    assert demo.has('right_hand/position_x') and demo.has('right_hand/angular_velocity_y')
    q = np.zeros(len(kin.joint_names))
    for i in [0, 57, demo.n_samples - 1]:
        for k, j in enumerate(kin.joint_names):
            q[k] = demo.column(f'joint/{j}/position')[i]
        pos, quat = kin.fk(q, 'right')
        np.testing.assert_allclose([demo.column(f'right_hand/position_{c}')[i] for c in 'xyz'],
                                   pos, atol=1e-9)
        got = np.array([demo.column(f'right_hand/orientation_{c}')[i] for c in 'wxyz'])
        assert abs(abs(got @ np.asarray(quat)) - 1.0) < 1e-9  # same rotation (sign continuous)
    # planar arm rotating about y: the angular velocity is the sum of the joint velocities
    wy = demo.column('right_hand/angular_velocity_y')
    qd = np.gradient(demo.column('joint/R_SHOULDER_P/position')
                     + demo.column('joint/R_ELBOW_P/position'), demo.t)
    np.testing.assert_allclose(wy[3:-3], qd[3:-3], atol=1e-3)
    with pytest.raises(FeatureError, match='no joint position'):
        cartesian_features(demo.t, ['x'], np.zeros((demo.n_samples, 1)), kin, ['right'])


def test_rclpy_messages_give_the_same_rows_as_rosbags_messages() -> None:
    """The live segmenter feeds rclpy messages: same features, message type read from them."""
    pytest.importorskip('sensor_msgs.msg')
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    from lfd_msgs.msg import DemoPhase, GripperState

    from lfd_ros.core.features import msgtype_of
    ros_msgs = []
    for m in demo_messages(duration=0.5, rate=100.0):
        topic, msgtype, stamp, msg = m
        stamp_msg = Time(sec=int(msg.header.stamp.sec), nanosec=int(msg.header.stamp.nanosec))
        if msgtype.endswith('JointState'):
            out = JointState(name=list(msg.name), position=msg.position.tolist(),
                             velocity=msg.velocity.tolist(), effort=msg.effort.tolist())
        elif msgtype.endswith('GripperState'):
            out = GripperState(hand=msg.hand, opening=msg.opening, grip_force=msg.grip_force)
        elif msgtype.endswith('DemoPhase'):
            out = DemoPhase(index=msg.index, phase=msg.phase)
        else:
            continue
        out.header.stamp = stamp_msg
        ros_msgs.append((topic, '', stamp, out))
    assert msgtype_of(ros_msgs[1][3]) == 'sensor_msgs/msg/JointState'
    wanted = ['joint/R_ELBOW_P/position', 'right_hand/gripper_opening']
    a = OnlineExtractor(rate=100.0, feature_names=wanted)
    b = OnlineExtractor(rate=100.0, feature_names=wanted)
    rows_a = [a.update(*m)[1] for m in ros_msgs]
    rows_b = [b.update(*m)[1] for m in demo_messages(duration=0.5, rate=100.0)]
    ra, rb = np.concatenate(rows_a), np.concatenate(rows_b)
    assert len(ra) >= 49
    np.testing.assert_allclose(ra, rb[:len(ra)], atol=1e-12)
    assert a.phase_name_ == b.phase_name_ != ''


def test_numerical_drift_is_constant_real_motion_is_not() -> None:
    t = np.linspace(0, 1, 50)
    drift = 0.25 + 1e-9 * np.sin(9 * t)  # a still joint in simulation
    small = 0.02 * np.sin(3 * t)  # a real 2 cm motion
    demos = [Demonstration(name=str(k), task='t', robot='r', t=t,
                           features=np.column_stack([drift, small, drift * 0 + 3.0 + 1e-7]),
                           feature_names=('drift', 'small', 'offset')) for k in range(2)]
    norm = Normalizer().fit(demos)
    np.testing.assert_array_equal(norm.constant_, [True, False, True])
    assert not Normalizer(eps=0.0, rtol=0.0).fit(demos).constant_[0]
