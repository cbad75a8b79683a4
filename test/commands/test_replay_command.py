"""``lfd replay``: a bag republished over real DDS with /clock, received by a subscriber."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import rclpy
from conftest import wait_for
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from segment_bags import write_stick_grasp_bag

from lfd_msgs.msg import GripperState


def test_replay_republishes_with_clock(tmp_path: Path, ros_node) -> None:
    bag, demo = write_stick_grasp_bag(tmp_path / 'demo_0', seed=2)
    node = ros_node
    poses: list[PoseStamped] = []
    grips: list[GripperState] = []
    clocks: list[Clock] = []
    node.create_subscription(PoseStamped, '/lfd/right_hand/pose', poses.append, 2000)
    node.create_subscription(GripperState, '/lfd/right_hand/gripper', grips.append, 2000)
    node.create_subscription(Clock, '/clock', clocks.append, 2000)
    t0 = time.monotonic()
    # --delay: discovery time before the first message (under a loaded suite 2 s was seen to
    # lose the start of the stream to discovery)
    proc = subprocess.Popen([sys.executable, '-m', 'lfd_ros.cli', 'replay', str(bag), '--rate',
                             '10', '--delay', '5'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        wait_for(lambda: proc.poll() is not None and len(poses) >= demo.n_samples * 0.9, 90,
                 step=lambda: rclpy.spin_once(node, timeout_sec=0.02),
                 what='the replayed poses')
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:           # drain what is still in flight
            rclpy.spin_once(node, timeout_sec=0.02)
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate()[0]
    assert proc.returncode == 0, out
    assert 'replayed' in out and 'at 10x' in out
    elapsed = time.monotonic() - t0
    assert elapsed > demo.duration / 10      # paced, not dumped
    # contents survive the raw republishing: stamps and values as in the bag
    x = demo.column('right_hand/position_x')
    by_stamp = {p.header.stamp.sec * 10**9 + p.header.stamp.nanosec: p for p in poses}
    start_ns = 3 * 10**9
    hits = 0
    for i in range(0, demo.n_samples, 50):
        p = by_stamp.get(start_ns + round(float(demo.t[i]) * 1e9))
        if p is not None:
            hits += 1
            assert abs(p.pose.position.x - x[i]) < 1e-12
    assert hits >= 0.8 * len(range(0, demo.n_samples, 50))
    assert len(grips) >= 0.9 * demo.n_samples
    ticks = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert ticks == sorted(ticks) and len(ticks) >= 0.9 * demo.n_samples
    assert ticks[0] >= start_ns and ticks[-1] <= start_ns + demo.duration * 1e9 + 1


def test_replay_errors(tmp_path: Path) -> None:
    bag, _ = write_stick_grasp_bag(tmp_path / 'demo_0', seed=3)
    for args, what in (([str(bag), '--topics', '/nope'], "no topic(s) ['/nope']"),
                       ([str(tmp_path / 'missing')], 'does not exist')):
        out = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'replay', *args],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and what in out.stderr, out.stderr
