"""``lfd execute``'s parts without a graph: the poses of a request, the action's goal."""

from __future__ import annotations

import argparse

import numpy as np

from lfd_msgs.action import ExecuteTask
from lfd_msgs.msg import TaskParameters

from lfd_ros.commands import execute
from lfd_ros.nodes import conversions as conv

OBJECT = [0.3, -0.1, 0.8, 1.0, 0.0, 0.0, 0.0]
GOAL = [0.35, 0.1, 0.8, 0.0, 0.0, 0.0, 1.0]


def test_set_poses_sets_only_the_given_poses() -> None:
    msg = TaskParameters()
    execute.set_poses(msg, {'goal_pose': GOAL})
    np.testing.assert_allclose(conv.pose_to_array(msg.goal_pose), GOAL)
    assert msg.object_pose == TaskParameters().object_pose
    execute.set_poses(msg, {'object_pose': OBJECT, 'goal_pose': GOAL})
    np.testing.assert_allclose(conv.pose_to_array(msg.object_pose), OBJECT)


def test_goal_uses_the_current_object_pose_without_one() -> None:
    args = argparse.Namespace(task='stick_grasp', duration_scale=1.5)
    goal = execute._goal(args, {'goal_pose': GOAL})
    assert isinstance(goal, ExecuteTask.Goal)
    assert goal.task == 'stick_grasp' and goal.duration_scale == 1.5
    assert goal.use_current_object_pose
    np.testing.assert_allclose(conv.pose_to_array(goal.parameters.goal_pose), GOAL)
    goal = execute._goal(args, {'object_pose': OBJECT, 'goal_pose': GOAL})
    assert not goal.use_current_object_pose
    np.testing.assert_allclose(conv.pose_to_array(goal.parameters.object_pose), OBJECT)
