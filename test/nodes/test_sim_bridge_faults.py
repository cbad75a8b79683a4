"""sim_bridge faults over real DDS: divergence is detected, reported and reset (its own module,
so that no other bridge shares the DDS domain)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from test_sim_bridge import Client  # noqa: E402

from lfd_ros import topics  # noqa: E402
from lfd_ros.nodes import conversions as conv  # noqa: E402


def test_divergence_is_reported_and_reset(tmp_path: Path) -> None:
    """With a low divergence threshold a fast move counts as divergence: the bridge logs it,
    resets, keeps its clock monotonic and keeps publishing a sane state."""
    proc = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                        '-p', 'max_velocity:=3.0', '-p', 'real_time_factor:=1.0'],
                       tmp_path / 'bridge.log')
    c = Client()
    try:
        wait_for(lambda: c.js is not None, 60, step=c.spin, what='/joint_states')
        home = c.position('R_ELBOW_P')
        clocks: list[float] = []
        c.node.create_subscription(Clock, topics.CLOCK,
                                   lambda m: clocks.append(conv.stamp_to_sec(m.clock)), 50)
        c.send(['R_ELBOW_P'], [(0.05, [-0.9], None, None)])
        wait_for(lambda: 'diverged' in proc.output(), 60, step=c.spin, what='divergence log')
        wait_for(lambda: abs(c.position('R_ELBOW_P') - home) < 0.01, 30, step=c.spin,
                 what='the arm back at home after the reset')
        assert np.all(np.isfinite(np.asarray(c.js.position)))
        assert all(b >= a for a, b in zip(clocks, clocks[1:], strict=False))           # monotonic
        assert proc.alive()
    finally:
        c.close()
        proc.stop()
