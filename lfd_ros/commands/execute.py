"""``lfd execute``: execute a learned task through the running ``skill_server`` (over DDS).

``lfd execute TASK --object X Y YAW --goal X Y [YAW]``: when a ``sim_bridge`` runs, the
simulation is first reset with the stick and the goal at those poses (``--no-reset`` keeps it as
it is); then the ``/lfd/execute_task`` action is sent, its feedback printed, and, in the
simulation, the outcome judged by the demonstrator's criterion from the stick pose and gripper
topics (lifted >= 5 cm, set down within 3 cm of the goal, released).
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
    import rclpy
    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > deadline:
            raise CommandError(f'timed out after {timeout:.0f} s waiting for {what}')
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def run(args: argparse.Namespace) -> int:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from lfd_msgs.action import ExecuteTask
    from lfd_msgs.msg import GripperState
    from lfd_msgs.srv import ResetSim
    from rclpy.action import ActionClient
    from rclpy.node import Node

    from lfd_ros.nodes import conversions as conv
    from lfd_ros.sim.task import OutcomeMonitor

    params = table_parameters(args.robot, args.object, args.goal)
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
        state: dict[str, Any] = {'object': None, 'goal': None, 'contact': 0}
        node.create_subscription(PoseStamped, topics.OBJECT_POSE, lambda m: state.__setitem__(
            'object', conv.pose_to_array(m.pose)), 10)
        node.create_subscription(PoseStamped, topics.GOAL_POSE, lambda m: state.__setitem__(
            'goal', conv.pose_to_array(m.pose)), 10)
        node.create_subscription(GripperState, topics.gripper_state('right'),
                                 lambda m: state.__setitem__('contact', int(m.in_contact)), 10)
        deadline = time.monotonic() + 3.0
        while in_sim and state['object'] is None and time.monotonic() < deadline:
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
        monitor = None
        if in_sim and state['object'] is not None:
            from lfd_ros.sim.robots import load_robot
            from lfd_ros.sim.scene import scene_config
            rest_z = scene_config(load_robot(args.robot)).rest_z
            monitor = OutcomeMonitor(state['object'], params.get('goal_pose', state['goal']),
                                     rest_z)
        phase = {'label': ''}

        def feedback(msg: Any) -> None:
            fb = msg.feedback
            label = fb.current_skill.rsplit('/', 1)[-1]
            label = label.split('_', 1)[1] if '_' in label else label
            if label != phase['label']:
                print(f'  [{fb.skill_index + 1}/{fb.skill_count}] {fb.current_skill}')
                phase['label'] = label
            if monitor is not None and state['object'] is not None:
                monitor.update(label, state['object'], state['contact'])

        handle = _wait(node, client.send_goal_async(goal, feedback_callback=feedback), 10.0,
                       'the goal to be accepted')
        if not handle.accepted:
            raise CommandError('the skill server rejected the goal')
        result = _wait(node, handle.get_result_async(), args.timeout, 'the execution').result
        if not result.success:
            raise CommandError(f'execution failed: {result.message}')
        print(f'executed: {result.message}')
        if monitor is not None:
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            out = monitor.result(state['object'], state['contact'])
            print(f'outcome: {"success" if out.success else "failure"}: {out.message}')
            return 0 if out.success else 1
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
