"""``lfd execute``: execute a learned task through the running ``skill_server`` (over DDS).

``lfd execute TASK --object X Y YAW --goal X Y [YAW]``: when a ``sim_bridge`` runs, the
simulation is first reset with the stick and the goal at those poses (``--no-reset`` keeps it as
it is); then the ``/lfd/execute_task`` action is sent, its feedback printed, then each skill's
judged end (the skill server's: hand within tolerance of the planned end, gripper as the skill
says) and, in the simulation, the task's outcome judged by the episode
(:mod:`lfd_ros.sim.episode`) from the stick pose and gripper topics alone, whatever the skills
are named (lifted >= 5 cm while held, set down within 3 cm of the goal, released). Exit 1 when
either judgement fails.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from lfd_ros import topics
from lfd_ros.commands import CommandError
from lfd_ros.commands.plan import table_parameters

NAME = 'execute'
HELP = 'execute a learned task for given object and goal poses (needs a running skill_server)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('task')
    parser.add_argument('--object', nargs=3, type=float, metavar=('X', 'Y', 'YAW'),
                        help='stick on the table (default: its current pose from the topic)')
    parser.add_argument('--goal', nargs='+', type=float, metavar='X Y [YAW]')
    parser.add_argument('--robot', default='default', help='robot of the simulation')
    parser.add_argument('--no-reset', action='store_true', help='do not reset the simulation')
    parser.add_argument('--duration-scale', type=float, default=1.0)
    parser.add_argument('--timeout', type=float, default=120.0)
    parser.add_argument('--wait', type=float, default=10.0,
                        help='seconds to wait for the skill server (default 10)')


def _wait(node: Any, future: Any, timeout: float, what: str) -> Any:
    """The result of ``future``, spinning ``node`` (ClientTimeoutError after ``timeout``)."""
    from lfd_ros.client import wait_for
    wait_for(future.done, timeout, spinner=node, what=what)
    return future.result()


def skill_lines(result: Any) -> list[str]:
    """One line per judged skill of an ExecuteTask result: its end error against the tolerance
    and its gripper state against what the skill says."""
    import math
    lines = []
    for i, name in enumerate(result.skill_names):
        e_p = result.end_position_errors[i]
        e_r = result.end_orientation_errors[i]
        ok = result.end_reached[i] and result.gripper_measured[i] == result.gripper_expected[i]
        lines.append(f'  {"ok  " if ok else "FAIL"} {name}: end {e_p * 1000:.1f} mm / '
                     f'{math.degrees(e_r):.1f} deg from the plan (tolerance '
                     f'{result.position_tolerance * 1000:.0f} mm / '
                     f'{math.degrees(result.orientation_tolerance):.0f} deg), gripper '
                     f'{result.gripper_measured[i]} (the skill says '
                     f'{result.gripper_expected[i]})')
    return lines


def run(args: argparse.Namespace) -> int:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.action import ActionClient
    from rclpy.node import Node

    from lfd_msgs.action import ExecuteTask
    from lfd_msgs.msg import GripperState
    from lfd_msgs.srv import ResetSim

    from lfd_ros.nodes import conversions as conv
    from lfd_ros.sim.episode import Episode, GripperSample, LatestState
    from lfd_ros.sim.robots import load_robot
    from lfd_ros.sim.scene import scene_config
    from lfd_ros.sim.task import TaskConfig

    params = table_parameters(args.robot, args.object, args.goal)
    robot = load_robot(args.robot)
    hand = robot.grasp_hand
    rclpy.init()
    node = Node('lfd_execute')
    try:
        client = ActionClient(node, ExecuteTask, topics.EXECUTE_TASK)
        if not client.wait_for_server(timeout_sec=args.wait):
            raise CommandError('the skill server is not running (start skill_server, and '
                               'sim_bridge for the simulation)')
        reset = node.create_client(ResetSim, topics.SIM_RESET)
        in_sim = reset.wait_for_service(timeout_sec=3.0)
        if in_sim and not args.no_reset:
            req = ResetSim.Request(ready=True)
            if 'object_pose' in params:
                req.parameters.object_pose = conv.array_to_pose(params['object_pose'],
                                                                type(req.parameters.object_pose))
            if 'goal_pose' in params:
                req.parameters.goal_pose = conv.array_to_pose(params['goal_pose'],
                                                              type(req.parameters.goal_pose))
            reply = _wait(node, reset.call_async(req), 30.0, 'the simulation reset')
            if not reply.success:
                raise CommandError(f'simulation reset failed: {reply.message}')
        world = LatestState()
        goal_pose: dict[str, Any] = {'pose': None}

        def object_callback(m: Any) -> None:
            world.set_object(conv.pose_to_array(m.pose))

        def goal_callback(m: Any) -> None:
            goal_pose['pose'] = conv.pose_to_array(m.pose)

        def gripper_callback(m: Any) -> None:
            world.set_gripper(hand, GripperSample(float(m.opening), bool(m.in_contact),
                                                  float(m.grip_force), float(m.command)))

        node.create_subscription(PoseStamped, topics.OBJECT_POSE, object_callback, 10)
        node.create_subscription(PoseStamped, topics.GOAL_POSE, goal_callback, 10)
        node.create_subscription(GripperState, topics.gripper_state(hand), gripper_callback, 10)
        deadline = time.monotonic() + 3.0
        while in_sim and not world.has_object() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        goal = ExecuteTask.Goal(task=args.task, duration_scale=args.duration_scale)
        if 'object_pose' in params:
            goal.parameters.object_pose = conv.array_to_pose(params['object_pose'],
                                                             type(goal.parameters.object_pose))
        else:
            goal.use_current_object_pose = True
        if 'goal_pose' in params:
            goal.parameters.goal_pose = conv.array_to_pose(params['goal_pose'],
                                                           type(goal.parameters.goal_pose))
        episode = None
        place = params.get('goal_pose', goal_pose['pose'])
        if in_sim and world.has_object() and place is not None:
            episode = Episode(hand=hand, rest_z=scene_config(robot).rest_z)
            episode.initialize(world, TaskConfig('execute', tuple(world.object_pose()),
                                                 tuple(place), 0))
        shown = {'skill': ''}

        def feedback(msg: Any) -> None:
            fb = msg.feedback
            if fb.current_skill != shown['skill']:
                print(f'  [{fb.skill_index + 1}/{fb.skill_count}] {fb.current_skill}')
                shown['skill'] = fb.current_skill

        # the episode watches the stick at every message, not only at the feedback
        if episode is not None:
            node.create_timer(0.02, lambda: episode.observe(world))
        handle = _wait(node, client.send_goal_async(goal, feedback_callback=feedback), 10.0,
                       'the goal to be accepted')
        if not handle.accepted:
            raise CommandError('the skill server rejected the goal')
        result = _wait(node, handle.get_result_async(), args.timeout, 'the execution').result
        if not result.success and not result.skill_names:
            raise CommandError(f'execution failed: {result.message}')
        for line in skill_lines(result):
            print(line)
        print(f'executed: {result.message}' if result.success else
              f'execution failed: {result.message}')
        code = 0 if result.success else 1
        if episode is not None:
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            episode.observe(world)
            out = episode.outcome()
            print(f'outcome: {"success" if out.success else "failure"}: {out.message}')
            code = code or (0 if out.success else 1)
        return code
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
