"""The skill server subscribes to the robot's state only while it reads it (issue 12): an idle
server is no reader of the 500 Hz streams; a plan subscribes, plans from the measured state and
the stream is released after ``state_idle_timeout``."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from conftest import wait_for
from sensor_msgs.msg import JointState

from lfd_msgs.srv import PlanSkill

from lfd_ros import topics
from lfd_ros.client import call

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_skill_server import robot_task  # noqa: E402


def test_state_streams_only_while_read(tmp_path: Path, start_node, ros_node) -> None:
    from lfd_ros.io.skill_store import SkillStore
    task, _, _ = robot_task()
    library = tmp_path / 'lib.db'
    SkillStore(library).save_task(task)
    proc = start_node('lfd_ros.nodes.skill_server', '--ros-args', '-p', f'library:={library}',
                      '-p', 'state_idle_timeout:=1.0', '-p', 'execution_enabled:=false')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.01)  # noqa: E731
    plan = node.create_client(PlanSkill, topics.PLAN_SKILL)
    wait_for(lambda: plan.service_is_ready() or not proc.alive(), 60, step=spin,
             what='the plan service')
    assert proc.alive(), proc.output()
    pub = node.create_publisher(JointState, topics.JOINT_STATES, 10)
    deadline = time.monotonic() + 2.0            # discovery done: nobody reads the state
    while time.monotonic() < deadline:
        spin()
        assert node.count_subscribers(topics.JOINT_STATES) == 0

    # the robot's state, as a driver publishes it (100 Hz), with the elbow away from home
    elbow = -1.2
    timer = node.create_timer(0.01, lambda: pub.publish(JointState(
        name=['R_ELBOW_P'], position=[elbow])))
    reply = call(node, plan, PlanSkill.Request(skill=task.skills[0].name))
    assert reply.success, reply.message
    first = reply.trajectory.points[0].positions
    k = list(reply.trajectory.joint_names).index('R_ELBOW_P')
    assert abs(first[k] - elbow) < 1e-6, first          # planned from the measured state
    assert node.count_subscribers(topics.JOINT_STATES) == 1
    node.destroy_timer(timer)
    # unread for state_idle_timeout (1 s): released
    wait_for(lambda: node.count_subscribers(topics.JOINT_STATES) == 0, 10, step=spin,
             what='the skill server releasing /joint_states')
    reply = call(node, plan, PlanSkill.Request(skill=task.skills[0].name))
    assert reply.success, reply.message                 # no state now: planned from home
    assert abs(reply.trajectory.points[0].positions[k] - elbow) > 1e-3
    assert np.isfinite(reply.trajectory.points[-1].positions).all()
    assert proc.alive(), proc.output()
