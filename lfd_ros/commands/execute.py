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


def set_poses(parameters: Any, params: dict[str, Any]) -> None:
    """Set the object and goal poses of ``parameters`` (lfd_msgs/TaskParameters) that
    ``params`` holds (``object_pose``, ``goal_pose``: ``[x, y, z, qw, qx, qy, qz]``)."""
    from lfd_ros.nodes import conversions as conv
    for key in ('object_pose', 'goal_pose'):
        if key in params:
            setattr(parameters, key, conv.array_to_pose(params[key],
                                                        type(getattr(parameters, key))))


def _reset_sim(node: Any, reset: Any, params: dict[str, Any]) -> None:
    """Reset the simulation with the poses of ``params``."""
    from lfd_msgs.srv import ResetSim
    req = ResetSim.Request(ready=True)
    set_poses(req.parameters, params)
    from lfd_ros.client import call
    reply = call(node, reset, req, 30.0)
    if not reply.success:
        raise CommandError(f'simulation reset failed: {reply.message}')


def _watch_world(node: Any, hand: str) -> tuple[Any, dict[str, Any]]:
    """The latest state of the stick and the gripper of ``hand`` from their topics, and the
    goal pose (``{'pose': None}`` until one comes)."""
    from geometry_msgs.msg import PoseStamped

    from lfd_msgs.msg import GripperState

    from lfd_ros.nodes import conversions as conv
    from lfd_ros.sim.episode import GripperSample, LatestState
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
    return world, goal_pose


def _goal(args: argparse.Namespace, params: dict[str, Any]) -> Any:
    """The ExecuteTask goal: the poses given, else the stick's current pose."""
    from lfd_msgs.action import ExecuteTask
    goal = ExecuteTask.Goal(task=args.task, duration_scale=args.duration_scale)
    set_poses(goal.parameters, params)
    if 'object_pose' not in params:
        goal.use_current_object_pose = True
    return goal


def _execute(node: Any, client: Any, goal: Any, timeout: float) -> Any:
    """Send ``goal``, print each skill as it starts; the result."""
    shown = {'skill': ''}

    def feedback(msg: Any) -> None:
        fb = msg.feedback
        if fb.current_skill != shown['skill']:
            print(f'  [{fb.skill_index + 1}/{fb.skill_count}] {fb.current_skill}')
            shown['skill'] = fb.current_skill

    from lfd_ros.client import goal_result, send_goal
    handle = send_goal(node, client, goal, accept_timeout=10.0, feedback=feedback)
    if not handle.accepted:
        raise CommandError('the skill server rejected the goal')
    return goal_result(node, handle, timeout).result


def _judge(node: Any, episode: Any, world: Any) -> int:
    """The episode's outcome after 0.5 s more of the topics, printed: 0 success, 1 failure."""
    import rclpy
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    episode.observe(world)
    out = episode.outcome()
    print(f'outcome: {"success" if out.success else "failure"}: {out.message}')
    return 0 if out.success else 1


def run(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.node import Node

    from lfd_msgs.action import ExecuteTask
    from lfd_msgs.srv import ResetSim

    from lfd_ros.sim.episode import Episode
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
            _reset_sim(node, reset, params)
        world, goal_pose = _watch_world(node, hand)
        deadline = time.monotonic() + 3.0
        while in_sim and not world.has_object() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        goal = _goal(args, params)
        episode = None
        place = params.get('goal_pose', goal_pose['pose'])
        if in_sim and world.has_object() and place is not None:
            episode = Episode(hand=hand, rest_z=scene_config(robot).rest_z)
            episode.initialize(world, TaskConfig('execute', tuple(world.object_pose()),
                                                 tuple(place), 0))
            # the episode watches the stick at every message, not only at the feedback
            node.create_timer(0.02, lambda: episode.observe(world))
        result = _execute(node, client, goal, args.timeout)
        if not result.success and not result.skill_names:
            raise CommandError(f'execution failed: {result.message}')
        for line in skill_lines(result):
            print(line)
        print(f'executed: {result.message}' if result.success else
              f'execution failed: {result.message}')
        code = 0 if result.success else 1
        if episode is not None:       # judged (and printed) whatever the skills' judgement
            judged = _judge(node, episode, world)
            code = code or judged
        return code
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
