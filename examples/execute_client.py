#!/usr/bin/env python3
"""Example: drive lfd_ros from other robot software (rclpy).

Lists the tasks and skills of the skill server's library, then executes a task for given object
and goal poses through the ``/lfd/execute_task`` action, printing the feedback (current skill,
DMP phase, progress) and the result.

    . ./lfd_env.sh
    python examples/execute_client.py                       # list only
    python examples/execute_client.py stick_grasp --object 0.45 -0.15 0.3 --goal 0.40 0.15

The skill server must be running (``make demo`` starts it, or ``skill_server`` by hand).
"""

from __future__ import annotations

import argparse
import math
import sys

import rclpy
from geometry_msgs.msg import Pose
from rclpy.action import ActionClient
from rclpy.node import Node

from lfd_msgs.action import ExecuteTask
from lfd_msgs.srv import ListSkills

from lfd_ros import topics
from lfd_ros.client import ClientTimeoutError, call, goal_result, send_goal


def planar_pose(x: float, y: float, yaw: float = 0.0, z: float = 0.0) -> Pose:
    """A pose on the table: position (x, y, z) and a rotation ``yaw`` about the vertical."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = x, y, z
    pose.orientation.w = math.cos(yaw / 2)
    pose.orientation.z = math.sin(yaw / 2)
    return pose




def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('task', nargs='?', help='task to execute (omit to only list)')
    parser.add_argument('--object', nargs=3, type=float, metavar=('X', 'Y', 'YAW'))
    parser.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'))
    parser.add_argument('--timeout', type=float, default=120.0)
    args = parser.parse_args()

    rclpy.init()
    node = Node('lfd_example_client')
    try:
        lister = node.create_client(ListSkills, topics.LIST_SKILLS)
        try:
            listing = call(node, lister, ListSkills.Request(), 10.0)
        except ClientTimeoutError as err:
            print(f'the skill server is not running: {err}', file=sys.stderr)
            return 1
        for task in listing.tasks:
            print(f'task {task.name} ({task.robot}, {task.n_demonstrations} demonstrations), '
                  f'features: {", ".join(task.features[:4])}')
            for skill in task.skills:
                print(f'  {skill.index}: {skill.name:30s} {skill.space:9s} frame={skill.frame} '
                      f'{skill.duration:.2f} s')
        if not args.task:
            return 0

        goal = ExecuteTask.Goal(task=args.task)
        if args.object:
            x, y, yaw = args.object
            goal.parameters.object_pose = planar_pose(x, y, yaw)
        else:
            goal.use_current_object_pose = True
        if args.goal:
            goal.parameters.goal_pose = planar_pose(*args.goal)
        client = ActionClient(node, ExecuteTask, topics.EXECUTE_TASK)

        def feedback(msg: ExecuteTask.Impl.FeedbackMessage) -> None:
            fb = msg.feedback
            print(f'  [{fb.skill_index + 1}/{fb.skill_count}] {fb.current_skill:30s} '
                  f'phase {fb.phase:5.3f} progress {100 * fb.progress:5.1f} %')

        try:
            handle = send_goal(node, client, goal, accept_timeout=10.0, feedback=feedback)
            if not handle.accepted:
                print('goal rejected', file=sys.stderr)
                return 1
            result = goal_result(node, handle, args.timeout).result
        except ClientTimeoutError as err:
            print(err, file=sys.stderr)
            return 1
        print(f'{"success" if result.success else "failure"}: {result.message} '
              f'({result.skills_executed} skills executed)')
        return 0 if result.success else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
