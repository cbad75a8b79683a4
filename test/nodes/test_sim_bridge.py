"""sim_bridge over real DDS: state topics, JointTrajectoryController rules, teleop, services."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from builtin_interfaces.msg import Duration, Time  # noqa: E402
from conftest import NodeProcess, wait_for  # noqa: E402
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from lfd_msgs.msg import GripperState  # noqa: E402
from lfd_msgs.srv import ResetSim  # noqa: E402

from lfd_ros import topics  # noqa: E402
from lfd_ros.client import call as client_call  # noqa: E402
from lfd_ros.nodes import conversions as conv  # noqa: E402


class Client:
    """A test-side node that watches the bridge's state and sends it commands."""

    def __init__(self) -> None:
        from rclpy.context import Context
        from rclpy.node import Node
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(f'sim_bridge_test_{os.getpid()}', context=self.context)
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.js: JointState | None = None
        self.clock = -1.0
        self.seen: dict[str, Any] = {}
        n = self.node
        n.create_subscription(JointState, topics.JOINT_STATES, self._js, 10)
        n.create_subscription(Clock, topics.CLOCK, self._clock, 10)
        for topic, cls in [(topics.IMU, Imu), (topics.OBJECT_POSE, PoseStamped),
                           (topics.GOAL_POSE, PoseStamped),
                           (topics.hand_pose('right'), PoseStamped),
                           (topics.hand_pose('left'), PoseStamped),
                           (topics.hand_twist('right'), TwistStamped),
                           (topics.gripper_state('right'), GripperState),
                           (topics.wrench('right_hand'), WrenchStamped),
                           (topics.wrench('left_hand'), WrenchStamped)]:
            n.create_subscription(cls, topic, lambda m, t=topic: self.seen.__setitem__(t, m), 10)
        self.traj_pub = n.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
        self.target_pub = n.create_publisher(PoseStamped, topics.teleop_target('right'), 10)
        self.reset_client = n.create_client(ResetSim, topics.SIM_RESET)
        self.pause_client = n.create_client(SetBool, topics.SIM_PAUSE)

    def _js(self, msg: JointState) -> None:
        self.js = msg

    def _clock(self, msg: Clock) -> None:
        self.clock = conv.stamp_to_sec(msg.clock)

    def spin(self) -> None:
        self.executor.spin_once(timeout_sec=0.02)

    def position(self, joint: str) -> float:
        assert self.js is not None
        return float(self.js.position[list(self.js.name).index(joint)])

    def wait_sim(self, seconds: float, timeout: float = 30.0) -> None:
        """Wait until ``seconds`` of simulation time have passed."""
        wait_for(lambda: self.clock >= 0, timeout, step=self.spin, what='/clock')
        end = self.clock + seconds
        wait_for(lambda: self.clock >= end, timeout, step=self.spin, what=f'sim time {end:.2f}')

    def call(self, client: Any, request: Any, timeout: float = 20.0) -> Any:
        return client_call(None, client, request, timeout, spinner=self.executor)

    def send(self, names: list[str], points: list[tuple[float, list[float], list[float] | None,
                                                      list[float] | None]],
             stamp: float = 0.0) -> None:
        msg = JointTrajectory()
        msg.header.stamp = conv.sec_to_stamp(stamp, Time)
        msg.joint_names = names
        for t, pos, vel, acc in points:
            pt = JointTrajectoryPoint()
            pt.time_from_start = conv.sec_to_stamp(t, Duration)
            pt.positions = pos
            if vel is not None:
                pt.velocities = vel
            if acc is not None:
                pt.accelerations = acc
            msg.points.append(pt)
        self.traj_pub.publish(msg)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def bridge(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NodeProcess]:
    log = Path(tmp_path_factory.mktemp('bridge')) / 'sim_bridge.log'
    proc = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                        '-p', 'robot:=default', '-p', 'real_time_factor:=1.0'], log)
    yield proc
    code = proc.stop()
    assert code == 0, log.read_text()        # the runtime: 0 on SIGINT, always


@pytest.fixture(scope='module')
def client(bridge: NodeProcess) -> Iterator[Client]:
    c = Client()
    wait_for(lambda: c.js is not None, 60, step=c.spin, what='/joint_states')
    yield c
    c.close()


def _reset(client: Client) -> None:
    res = client.call(client.reset_client, ResetSim.Request())
    assert res.success, res.message
    client.wait_sim(0.1)


def test_publishes_every_state_topic(client: Client) -> None:
    wait_for(lambda: len(client.seen) == 9, 20, step=client.spin, what='all state topics')
    js = client.js
    assert js is not None and 'R_ELBOW_P' in js.name and 'R_GRIPPER' in js.name
    assert len(js.position) == len(js.velocity) == len(js.effort) == len(js.name)
    grip = client.seen[topics.gripper_state('right')]
    assert grip.hand == 'right' and 0.0 < grip.opening < 0.1
    obj = client.seen[topics.OBJECT_POSE]
    assert obj.header.frame_id == 'world' and obj.pose.position.z > 1.0
    assert abs(client.seen[topics.IMU].linear_acceleration.z - 9.81) < 0.1  # fixed base


def test_object_and_goal_poses_at_the_perception_rate(client: Client) -> None:
    """The object and goal poses come at ``perception_rate`` (100 Hz), the state at 500 Hz."""
    stamps: dict[str, list[float]] = {topics.OBJECT_POSE: [], topics.JOINT_STATES: []}
    subs = [client.node.create_subscription(
        cls, topic, lambda m, t=topic: stamps[t].append(conv.stamp_to_sec(m.header.stamp)), 100)
        for topic, cls in ((topics.OBJECT_POSE, PoseStamped), (topics.JOINT_STATES, JointState))]
    try:
        wait_for(lambda: len(stamps[topics.OBJECT_POSE]) >= 30, 30, step=client.spin,
                 what='30 object poses')
    finally:
        for sub in subs:
            client.node.destroy_subscription(sub)
    obj = np.diff(stamps[topics.OBJECT_POSE])
    js = np.diff(stamps[topics.JOINT_STATES])
    assert obj.min() > 0.0095, obj                    # never faster than 100 Hz
    assert np.median(obj) < 0.0105, obj               # and 100 Hz when nothing is lost
    assert js.min() < 0.0025, js                      # the state: 500 Hz


def test_throttled_copies_carry_every_fifth_state_message(client: Client) -> None:
    """``<topic>_throttle``: the state topic's own messages at ``throttle_rate`` (100 Hz);
    the segmenter and the teleoperation's pose readers choose it (:mod:`throttle`)."""
    from rclpy.serialization import deserialize_message

    from lfd_ros.nodes import throttle
    serialized: list[bytes] = []     # the 500 Hz topic, kept serialized: decoding 500 messages
    copy: list[tuple[float, list[float]]] = []   # a second falls behind on a loaded machine
    subs = [client.node.create_subscription(
        JointState, topics.JOINT_STATES, serialized.append, 1000, raw=True),
        client.node.create_subscription(
        JointState, topics.throttled(topics.JOINT_STATES),
        lambda m: copy.append((conv.stamp_to_sec(m.header.stamp), list(m.position))), 1000)]
    try:
        wait_for(lambda: len(copy) >= 40, 30, step=client.spin, what='40 throttled states')
    finally:
        for sub in subs:
            client.node.destroy_subscription(sub)
    gaps = np.diff([t for t, _ in copy])
    assert gaps.min() > 0.0095 and np.median(gaps) < 0.0105, gaps
    raw = {conv.stamp_to_sec(m.header.stamp): list(m.position)
           for m in (deserialize_message(b, JointState) for b in serialized)}
    both = [(t, q) for t, q in copy if t in raw]
    # the same samples as the topic's (a loaded machine's reader may miss some of the 500 Hz)
    assert len(both) >= 10, (len(both), len(copy), len(raw))
    assert all(raw[t] == q for t, q in both)
    chosen = throttle.source(client.node, topics.JOINT_STATES)
    assert chosen == topics.throttled(topics.JOINT_STATES), chosen
    assert throttle.source(client.node, topics.JOINT_STATES, False) == topics.JOINT_STATES
    # a topic with no throttled copy (the perception poses are at 100 Hz already)
    assert throttle.source(client.node, topics.OBJECT_POSE, wait=1.0) == topics.OBJECT_POSE


def test_linear_trajectory_and_unnamed_joints_hold(client: Client) -> None:
    _reset(client)
    shoulder = client.position('R_SHOULDER_P')
    start = client.position('R_ELBOW_P')
    client.send(['R_ELBOW_P'], [(1.0, [-0.9], None, None)])
    client.wait_sim(0.5)
    mid = client.position('R_ELBOW_P')
    client.wait_sim(1.0)
    assert client.position('R_ELBOW_P') == pytest.approx(-0.9, abs=0.01)
    assert -0.9 + 0.05 < mid < start - 0.05          # on its way at half time
    assert client.position('R_SHOULDER_P') == pytest.approx(shoulder, abs=0.01)


@pytest.mark.parametrize(('vel', 'acc'), [([0.0], None), ([0.0], [0.0])])
def test_cubic_and_quintic_reach_the_point(client: Client, vel: list[float],
                                           acc: list[float] | None) -> None:
    _reset(client)
    client.send(['R_ELBOW_Y'], [(0.5, [0.4], [0.3], None if acc is None else [0.0]),
                                (1.0, [0.6], vel, acc)])
    client.wait_sim(1.5)
    assert client.position('R_ELBOW_Y') == pytest.approx(0.6, abs=0.01)


@pytest.mark.parametrize(('bad', 'reason'), [('non_increasing', 'must increase strictly'),
                                             ('unknown_joint', "unknown joints ['NO_SUCH_JOINT']"),
                                             ('mixed_velocities', 'velocities must be given')])
def test_invalid_trajectory_is_rejected_whole(bridge: NodeProcess, client: Client, bad: str,
                                              reason: str) -> None:
    _reset(client)
    before = client.position('R_ELBOW_P')
    if bad == 'non_increasing':
        client.send(['R_ELBOW_P', 'R_WRIST_R'], [(0.5, [-0.9, 0.5], None, None),
                                                 (0.5, [-0.8, 0.6], None, None)])
    elif bad == 'unknown_joint':
        client.send(['R_ELBOW_P', 'NO_SUCH_JOINT'], [(0.5, [-0.9, 0.5], None, None)])
    else:
        client.send(['R_ELBOW_P'], [(0.5, [-0.9], [0.0], None), (1.0, [-0.8], None, None)])
    client.wait_sim(1.2)
    assert client.position('R_ELBOW_P') == pytest.approx(before, abs=0.005)
    assert 'trajectory rejected: ' in bridge.output() and reason in bridge.output()


def test_new_trajectory_replaces_the_running_one(client: Client) -> None:
    _reset(client)
    client.send(['R_SHOULDER_R', 'R_ELBOW_P'], [(4.0, [-1.1, -0.9], None, None)])
    client.wait_sim(0.5)
    client.send(['R_SHOULDER_R'], [(0.5, [-0.5], None, None)])
    client.wait_sim(0.3)
    elbow = client.position('R_ELBOW_P')
    client.wait_sim(1.5)
    assert client.position('R_SHOULDER_R') == pytest.approx(-0.5, abs=0.01)
    # the replaced trajectory's other joint stopped where it was (held)
    assert client.position('R_ELBOW_P') == pytest.approx(elbow, abs=0.01)


def test_future_stamp_starts_later(client: Client) -> None:
    _reset(client)
    before = client.position('R_ELBOW_P')
    client.send(['R_ELBOW_P'], [(0.3, [-0.9], None, None)], stamp=client.clock + 1.0)
    client.wait_sim(0.7)
    assert client.position('R_ELBOW_P') == pytest.approx(before, abs=0.005)
    client.wait_sim(1.0)
    assert client.position('R_ELBOW_P') == pytest.approx(-0.9, abs=0.01)


def test_cartesian_teleop_reaches_a_target(client: Client) -> None:
    _reset(client)
    hand = client.seen[topics.hand_pose('right')].pose
    target = PoseStamped()
    target.header.frame_id = 'world'
    target.pose.position.x = hand.position.x + 0.08
    target.pose.position.y = hand.position.y
    target.pose.position.z = hand.position.z + 0.05
    target.pose.orientation = hand.orientation
    client.target_pub.publish(target)
    client.wait_sim(1.5)
    now = client.seen[topics.hand_pose('right')].pose.position
    err = np.linalg.norm([now.x - target.pose.position.x, now.y - target.pose.position.y,
                          now.z - target.pose.position.z])
    assert err < 0.005


def test_reset_moves_the_stick_and_rejects_bad_poses(client: Client) -> None:
    req = ResetSim.Request()
    req.parameters.object_pose.position.x, req.parameters.object_pose.position.y = 0.4, -0.3
    req.parameters.object_pose.position.z = 1.1
    req.parameters.object_pose.orientation.w = 1.0
    assert client.call(client.reset_client, req).success
    client.wait_sim(0.2)
    pos = client.seen[topics.OBJECT_POSE].pose.position
    assert pos.x == pytest.approx(0.4, abs=1e-3) and pos.y == pytest.approx(-0.3, abs=1e-3)
    req.parameters.object_pose.position.x = 5.0
    res = client.call(client.reset_client, req)
    assert not res.success and 'off the table' in res.message


def test_pause_stops_the_clock(client: Client) -> None:
    import time

    def spin_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            client.spin()
    assert client.call(client.pause_client, SetBool.Request(data=True)).success
    spin_for(0.5)                      # drain what was published before the pause
    t0 = client.clock
    spin_for(0.5)
    assert client.clock - t0 < 1e-6
    assert client.call(client.pause_client, SetBool.Request(data=False)).success
    client.wait_sim(0.2)



def test_real_time_factor_changes_at_run_time(client: Client) -> None:
    """``real_time_factor`` set while running: 0.05 runs at a twentieth of the wall clock, a
    negative value is refused with a reason (its descriptor's range, >= 0: rclpy's "out of
    range" names it), 0 (as fast as possible) runs faster than 0.05.
    (Faster than real time is not asserted: a loaded test machine may not get there. At a
    load of 15-20 on the 2 cores the unpaced simulation still made 0.25 x real time, which is
    why the paced factor is 0.05, not 0.25.)"""
    import time

    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    cli = client.node.create_client(SetParameters, '/sim_bridge/set_parameters')

    def set_rtf(value: float) -> Any:
        req = SetParameters.Request(parameters=[ParameterMsg(
            name='real_time_factor', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                          double_value=value))])
        return client.call(cli, req).results[0]

    def sim_rate(seconds: float) -> float:
        client.spin()
        t0, w0 = client.clock, time.monotonic()
        while time.monotonic() - w0 < seconds:
            client.spin()
        return (client.clock - t0) / (time.monotonic() - w0)
    bad = set_rtf(-1.0)
    assert not bad.successful and 'real_time_factor out of range' in bad.reason, bad.reason
    assert set_rtf(0.05).successful
    sim_rate(0.3)
    slow = sim_rate(2.0)
    assert 0.01 < slow < 0.07, slow
    assert set_rtf(0.0).successful
    sim_rate(0.3)
    fast = sim_rate(2.0)
    assert fast > 1.3 * slow, (fast, slow)
    assert set_rtf(1.0).successful
