"""Execution over DDS in the simulation: skill_server drives the real sim_bridge (MuJoCo).

Five scripted demonstrations are recorded in-process (the demonstrator FSM of lfd_ros.sim),
learned into a library file with the skills cut by the segmentation (no ground-truth phases:
the skills are named ``segment_N``), and the skill_server (its own process, on sim time) executes
the task for a stick pose between them through the ExecuteTask action; the sim_bridge (its own
process) runs the trajectories. The server's judgement (each skill at its planned end, the
gripper as it says) is checked, and the task's success on the stick pose topic: lifted, set down
near the goal, standing.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import wait_for

from lfd_ros import topics
from lfd_ros.client import call as client_call

rclpy = pytest.importorskip('rclpy')
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'benchmarks'))


def test_execute_task_in_simulation_over_dds(start_node: Callable[..., Any], ros_node: Any,
                                            tmp_path: Path) -> None:
    from bench_skills import record_demo
    from geometry_msgs.msg import PoseStamped
    from rclpy.action import ActionClient

    from lfd_msgs.action import ExecuteTask
    from lfd_msgs.srv import ResetSim

    from lfd_ros.core.skills.learning import learn_task
    from lfd_ros.io.skill_store import SkillStore
    from lfd_ros.nodes import conversions as conv
    from lfd_ros.sim.task import TaskConfig, default_configs
    from lfd_ros.sim.world import SimWorld

    world = SimWorld('default')
    configs = default_configs(world.scene, 9, seed=0)
    demos = [record_demo(world, configs[i])[0] for i in (0, 4, 8, 2, 6)]
    task = learn_task(demos, n_basis=25, segmentation='bocpd')
    library = tmp_path / 'lib.db'
    SkillStore(library).save_task(task)
    # a new pose between the demonstrated ones
    a, b = configs[0], configs[4]
    obj = world.scene.rest_pose(0.5 * (a.object_pose[0] + b.object_pose[0]),
                                0.5 * (a.object_pose[1] + b.object_pose[1]), 0.1)
    goal = world.scene.rest_pose(obj[0], obj[1] + 0.145, 0.0)
    config = TaskConfig('new', obj, goal, 0)

    start_node('lfd_ros.nodes.sim_bridge', '--ros-args', '-p', 'real_time_factor:=1.0',
               '-p', 'rate:=200.0')
    start_node('lfd_ros.nodes.skill_server', '--ros-args', '-p', f'library:={library}',
               '-p', 'use_sim_time:=true')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    reset = node.create_client(ResetSim, topics.SIM_RESET)
    client = ActionClient(node, ExecuteTask, topics.EXECUTE_TASK)
    wait_for(lambda: reset.service_is_ready() and client.server_is_ready(), 90, step=spin,
             what='the sim bridge and the skill server')
    req = ResetSim.Request(ready=True)
    req.parameters.object_pose = conv.array_to_pose(obj, type(req.parameters.object_pose))
    req.parameters.goal_pose = conv.array_to_pose(goal, type(req.parameters.goal_pose))
    reply = client_call(node, reset, req, 30)
    assert reply.success, reply.message
    stick: list[np.ndarray] = []
    node.create_subscription(PoseStamped, topics.OBJECT_POSE,
                             lambda m: stick.append(conv.pose_to_array(m.pose)), 10)
    wait_for(lambda: stick and abs(stick[-1][0] - obj[0]) < 0.01, 30, step=spin,
             what='the stick at its new pose')

    g = ExecuteTask.Goal(task='stick_grasp')
    g.parameters.object_pose = conv.array_to_pose(config.object_pose,
                                                  type(g.parameters.object_pose))
    g.parameters.goal_pose = conv.array_to_pose(config.goal_pose, type(g.parameters.goal_pose))
    feedback: list[Any] = []
    fut = client.send_goal_async(g, feedback_callback=lambda m: feedback.append(m.feedback))
    wait_for(fut.done, 30, step=spin, what='goal acceptance')
    handle = fut.result()
    assert handle.accepted
    res = handle.get_result_async()
    wait_for(res.done, 240, step=spin, what='the execution')
    result = res.result().result
    assert result.success, result.message
    assert result.skills_executed == len(task.skills) >= 4
    assert {f.current_skill for f in feedback} == {s.name for s in task.skills}
    # judged per skill: measured hand within the tolerance of each planned end, the gripper
    # state as each skill's channel ends
    assert list(result.skill_names) == [s.name for s in task.skills]
    assert all(result.end_reached)
    assert max(result.end_position_errors) <= result.position_tolerance
    assert list(result.gripper_measured) == list(result.gripper_expected)
    assert list(result.gripper_expected) == ['closed' if s.gripper_end >= 0.5 else 'open'
                                             for s in task.skills]
    assert {'open', 'closed'} <= set(result.gripper_measured)
    max_z = max(p[2] for p in stick)
    n = len(stick)
    wait_for(lambda: len(stick) > n + 20, 30, step=spin, what='the stick settling')
    final = stick[-1]
    assert max_z - obj[2] > 0.05, f'lifted only {100 * (max_z - obj[2]):.1f} cm'
    assert math.dist(final[:2], goal[:2]) < 0.03, (final, goal)
    assert abs(final[2] - world.scene.rest_z) < 0.02, 'the stick is not standing'
