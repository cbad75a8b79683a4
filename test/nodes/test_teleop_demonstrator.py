"""teleop_demonstrator + sim_bridge over real DDS: one demonstration, phases and outcome."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402

from lfd_msgs.msg import DemoOutcome, DemoPhase  # noqa: E402

from lfd_ros import topics  # noqa: E402
from lfd_ros.sim.task import PHASES  # noqa: E402


def test_one_demonstration_over_dds(tmp_path: Path) -> None:
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    bridge = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'real_time_factor:=1.0', '-p', 'ready:=true'],
                         tmp_path / 'bridge.log')
    context = Context()
    rclpy.init(context=context)
    node = Node(f'teleop_test_{os.getpid()}', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    phases: list[DemoPhase] = []
    outcomes: list[DemoOutcome] = []
    node.create_subscription(DemoPhase, topics.DEMO_PHASE, phases.append, 10)
    node.create_subscription(DemoOutcome, topics.DEMO_OUTCOME, outcomes.append, 10)
    demo = None
    try:
        wait_for(lambda: node.count_publishers(topics.CLOCK) > 0, 60,
                 step=lambda: ex.spin_once(timeout_sec=0.05), what='sim_bridge')
        demo = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.teleop_demonstrator',
                            '--ros-args', '-p', 'count:=1', '-p', 'recorder:=never'],
                           tmp_path / 'demo.log')
        wait_for(lambda: outcomes or not demo.alive(), 240,
                 step=lambda: ex.spin_once(timeout_sec=0.05), what='the demo outcome')
        assert outcomes, demo.output()
        # the demonstrator may publish 'approach' before its publisher has matched this
        # test's subscription (discovery of a just-started process): a missed first phase
        # is discovery, any other gap or reordering is a defect
        k = len(PHASES) - len(phases)
        assert k <= 1, [p.phase for p in phases]
        assert [p.phase for p in phases] == list(PHASES)[k:]
        assert [p.index for p in phases] == list(range(k, len(PHASES)))
        assert all(p.demo_id == 'demo_000' for p in phases)
        out = outcomes[0]
        assert out.success, out.message
        assert out.max_lift >= 0.05 and out.place_error <= 0.03
        wait_for(lambda: not demo.alive(), 30, what='the demonstrator to exit')
        assert demo.proc.returncode == 0
        line = [ln for ln in demo.output().splitlines() if ln.startswith('lfd-outcome: ')]
        assert json.loads(line[0].split(': ', 1)[1])['success'] is True
    finally:
        if demo is not None:
            demo.stop()
        assert bridge.stop() in (0, -2, 130)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
