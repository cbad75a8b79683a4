"""lfd_teleop_device over real DDS against a real sim_bridge: Joy and Twist move the hand, the
deadman release and a silent device stop it, the gripper button toggles the gripper."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped  # noqa: E402
from sensor_msgs.msg import Joy  # noqa: E402

from lfd_msgs.msg import GripperState  # noqa: E402

from lfd_ros import topics  # noqa: E402
from lfd_ros.nodes import conversions as conv  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


class Pad:
    """Test side: a gamepad and a SpaceMouse publishing, and the hand watched."""

    def __init__(self) -> None:
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(f'teleop_device_test_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.joy_pub = self.node.create_publisher(Joy, '/joy', 10)
        self.stamped_pub = self.node.create_publisher(TwistStamped, '/servo/delta_twist_cmds', 10)
        self.bags = Path()
        self.device: NodeProcess | None = None
        self.twist_pub = self.node.create_publisher(Twist, '/spacenav/twist', 10)
        self.hand: list[tuple[float, np.ndarray]] = []
        self.grip: GripperState | None = None
        self.targets = 0
        self.node.create_subscription(PoseStamped, topics.hand_pose('right'), self._hand, 50)
        self.node.create_subscription(GripperState, topics.gripper_state('right'),
                                      lambda m: setattr(self, 'grip', m), 10)
        self.node.create_subscription(PoseStamped, topics.teleop_target('right'),
                                      lambda m: setattr(self, 'targets', self.targets + 1), 50)

    def _hand(self, msg: PoseStamped) -> None:
        self.hand.append((conv.stamp_to_sec(msg.header.stamp), conv.pose_to_array(msg.pose)[:3]))
        del self.hand[:-4000]

    def spin(self, seconds: float = 0.02) -> None:
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=0.005)
            if time.monotonic() >= end:
                return

    def joy(self, axes: list[float], buttons: list[int], seconds: float,
            rate: float = 50.0) -> None:
        """Publish a Joy sample at ``rate`` for ``seconds`` (as the joy driver does)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = Joy(axes=[float(a) for a in axes], buttons=buttons)
            self.joy_pub.publish(msg)
            self.spin(1.0 / rate)

    def now(self) -> np.ndarray:
        return self.hand[-1][1].copy()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Pad]:
    d = Path(tmp_path_factory.mktemp('teleop_device'))
    bridge = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'robot:=default', '-p', 'real_time_factor:=1.0',
                          '-p', 'rate:=100.0'], d / 'sim_bridge.log')
    device = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.teleop_device', '--ros-args',
                          '-p', f'mapping:={ROOT / "config" / "teleop_gamepad.yaml"}',
                          '-p', 'timeout:=0.2', '-p', 'task:=pad_test',
                          '-p', 'twist_stamped_topic:=/servo/delta_twist_cmds'],
                         d / 'teleop_device.log')
    recorder = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.recorder', '--ros-args',
                            '-p', f'bag_root:={d / "bags"}'], d / 'recorder.log')
    pad = Pad()
    pad.bags = d / 'bags' / 'pad_test'
    pad.device = device
    try:
        wait_for(lambda: len(pad.hand) > 10, 90, step=pad.spin, what='the hand pose')
        wait_for(lambda: pad.joy_pub.get_subscription_count() > 0
                 and pad.twist_pub.get_subscription_count() > 0, 60, step=pad.spin,
                 what='the teleop device node')
        # ready when the device has the hand pose: until then a motion has nothing to start
        # from (each tick tries again), and a loaded start-up was seen to lose the first
        # ~0.7 s of the first motion. The deadman held with the sticks at rest gives a target
        # at the hand's own pose (it does not move the hand).
        wait_for(lambda: pad.targets > 0, 60, step=lambda: pad.joy(AXES0, DEADMAN, 0.05),
                 what="the teleop device's first target")
        pad.joy(AXES0, [0] * 8, 0.1)
        yield pad
    finally:
        pad.close()
        for proc in (device, recorder, bridge):
            code = proc.stop()
            assert code == 0, proc.output()[-3000:]


AXES0 = [0.0] * 8
DEADMAN = [0, 0, 0, 0, 1, 0, 0, 0]


def test_joy_moves_the_hand_along_the_stick_and_deadman_stops_it(graph: Pad) -> None:
    pad = graph
    forward = list(AXES0)
    forward[1] = 1.0                                  # left stick up: +x at 0.1 m/s
    backward = list(AXES0)
    backward[1] = -1.0
    # the home pose is within ~5 cm of the workspace's reach sphere along +x (the target is
    # clamped there): first 8 cm back, so that the forward motion has room for its 10 cm
    pad.joy(backward, DEADMAN, 0.8)
    pad.joy(AXES0, [0] * 8, 0.1)
    pad.spin(0.3)
    p0 = pad.now()
    pad.joy(forward, DEADMAN, 1.0)
    p1 = pad.now()
    d = p1 - p0
    assert d[0] > 0.05, f'hand moved {d} (expected > 5 cm along +x)'
    assert abs(d[1]) < 0.02 and abs(d[2]) < 0.02, d
    # deadman released, stick still pushed: the hand stops within 0.1 s
    release = pad.hand[-1][0]
    pad.joy(forward, [0] * 8, 0.8)
    after = [p for t, p in pad.hand if t >= release + 0.1]
    assert after, 'no hand pose after the release'
    drift = float(np.linalg.norm(after[-1] - after[0]))
    assert drift < 0.005, f'hand moved {drift * 1000:.1f} mm more than 0.1 s after the release'


def test_without_deadman_the_stick_does_nothing(graph: Pad) -> None:
    pad = graph
    pad.spin(0.3)
    p0 = pad.now()
    side = list(AXES0)
    side[0] = 1.0
    pad.joy(side, [0] * 8, 0.6)
    assert float(np.linalg.norm(pad.now() - p0)) < 0.005


def test_joy_left_stick_left_is_plus_y_and_right_stick_up_plus_z(graph: Pad) -> None:
    pad = graph
    p0 = pad.now()
    axes = list(AXES0)
    axes[0] = 1.0
    axes[4] = 1.0
    pad.joy(axes, DEADMAN, 0.8)
    pad.joy(AXES0, DEADMAN, 0.2)
    d = pad.now() - p0
    assert d[1] > 0.03 and d[2] > 0.03 and abs(d[0]) < 0.02, d


def test_twist_moves_the_hand_and_silence_stops_it(graph: Pad) -> None:
    pad = graph
    pad.spin(0.3)
    p0 = pad.now()
    end = time.monotonic() + 0.8
    while time.monotonic() < end:
        msg = Twist()
        msg.linear.z = -0.08
        pad.twist_pub.publish(msg)
        pad.spin(0.02)
    last = pad.hand[-1][0]
    d = pad.now() - p0
    assert d[2] < -0.03 and abs(d[0]) < 0.02 and abs(d[1]) < 0.02, d
    pad.spin(1.0)                                    # the device falls silent
    later = [p for t, p in pad.hand if t >= last + 0.2 + 0.1]   # timeout 0.2 s + 0.1 s
    assert later
    assert float(np.linalg.norm(later[-1] - later[0])) < 0.005


def test_gripper_button_toggles_the_gripper(graph: Pad) -> None:
    pad = graph
    pad.spin(0.2)
    assert pad.grip is not None and pad.grip.command < 0.5
    press = [1, 0, 0, 0, 0, 0, 0, 0]
    pad.joy(AXES0, press, 0.1)
    pad.joy(AXES0, [0] * 8, 0.1)
    wait_for(lambda: pad.grip is not None and pad.grip.command > 0.5, 5, step=pad.spin,
             what='gripper closed')
    pad.joy(AXES0, press, 0.1)
    pad.joy(AXES0, [0] * 8, 0.1)
    wait_for(lambda: pad.grip is not None and pad.grip.command < 0.5, 5, step=pad.spin,
             what='gripper open')


def test_twist_stamped_moves_the_hand(graph: Pad) -> None:
    pad = graph
    pad.spin(0.3)
    p0 = pad.now()
    end = time.monotonic() + 0.8
    while time.monotonic() < end:
        msg = TwistStamped()
        msg.twist.linear.y = 0.08
        pad.stamped_pub.publish(msg)
        pad.spin(0.02)
    pad.spin(0.3)
    d = pad.now() - p0
    assert d[1] > 0.03 and abs(d[0]) < 0.02 and abs(d[2]) < 0.02, d


def test_record_and_discard_buttons(graph: Pad) -> None:
    pad = graph
    start = [0, 0, 0, 0, 0, 0, 0, 1]
    back = [0, 0, 0, 0, 0, 0, 1, 0]
    from lfd_msgs.srv import StartRecording
    client = pad.node.create_client(StartRecording, '/lfd/recorder/start')
    wait_for(client.service_is_ready, 60, step=pad.spin, what='the recorder')
    pad.spin(1.0)                                   # the device node discovers it too
    pad.joy(AXES0, start, 0.1)                      # Start: record
    pad.joy(AXES0, [0] * 8, 1.5)
    pad.joy(AXES0, start, 0.1)                      # Start again: stop
    pad.joy(AXES0, [0] * 8, 0.2)
    wait_for(lambda: len(list(pad.bags.glob('pad_test_*'))) == 1
             and 'saved' in pad.device.output(), 20, step=pad.spin, what='a saved bag')
    pad.joy(AXES0, back, 0.1)                       # Back: discard it
    pad.joy(AXES0, [0] * 8, 0.2)
    wait_for(lambda: not list(pad.bags.glob('pad_test_*')), 10, step=pad.spin,
             what='the bag discarded')
    assert 'discarded' in pad.device.output()


def test_one_sample_moves_the_target_at_once_and_idle_publishes_nothing(graph: Pad) -> None:
    pad = graph
    xs: list[float] = []
    stamps: list[float] = []

    def target(m: PoseStamped) -> None:
        xs.append(float(m.pose.position.x))
        stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)

    pad.node.create_subscription(PoseStamped, topics.teleop_target('right'), target, 50)
    back = list(AXES0)
    back[1] = -1.0                                    # -x at 0.1 m/s (away from the table)
    pad.joy(back, DEADMAN, 0.3)
    pad.joy(AXES0, [0] * 8, 0.1)                      # released: one stop target
    pad.spin(0.6)
    assert xs, 'no target published'
    rest = xs[-1]
    n = len(xs)
    pad.spin(0.5)
    assert len(xs) == n, f'{len(xs) - n} targets published while the hand is idle'
    # a single sample: the target published for it is already ahead along the stick (it leads
    # by one command period), then the held command is integrated until the 0.2 s timeout
    pad.joy_pub.publish(Joy(axes=back, buttons=DEADMAN))
    wait_for(lambda: len(xs) > n, 10, step=pad.spin, what='a target for the sample')
    assert xs[n] < rest - 0.0005, f'first target {xs[n] - rest:+.4f} m from the rest target'
    pad.spin(0.8)
    # exact, unless the device node stalled: a gap between its ticks longer than the
    # integrator's max_step (0.05 s) is cut to it (a stalled process does not jump the hand),
    # so under load the hand may stop short, never beyond
    gaps = np.diff(stamps[n:]) if len(stamps) > n + 1 else np.zeros(1)
    if gaps.max() < 0.045:
        assert xs[-1] == pytest.approx(rest - 0.1 * 0.2, abs=1e-6), xs[-1] - rest
    else:
        assert rest - 0.1 * 0.2 - 1e-6 <= xs[-1] < rest - 0.0005, (xs[-1] - rest, gaps.max())
    n = len(xs)
    pad.spin(0.3)
    assert len(xs) == n, 'targets published after the timeout'
