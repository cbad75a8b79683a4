"""``lfd plan``: plan a skill or a whole task for new poses as a joint trajectory (offline).

The stick and goal are given on the table as ``--object X Y YAW`` and ``--goal X Y [YAW]``;
the plan starts from the robot's home posture (or ``--ready``: the grasping hand at the
teleoperator's ready pose, as in the demonstrations). Writes the joint trajectory as CSV
(``--out``: ``t`` then one column per joint) and prints a summary.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lfd_ros.commands import CommandError
from lfd_ros.io.skill_store import DEFAULT_PATH, SkillStore

if TYPE_CHECKING:
    from lfd_ros.core.skills.planner import TaskPlanner

NAME = 'plan'
HELP = 'plan a skill or a task for new object/goal poses as a joint trajectory'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('name', help='a task, or a skill (task/NN_label)')
    parser.add_argument('--object', nargs=3, type=float, metavar=('X', 'Y', 'YAW'))
    parser.add_argument('--goal', nargs='+', type=float, metavar='X Y [YAW]')
    parser.add_argument('--robot', default='default')
    parser.add_argument('--ready', action='store_true',
                        help='start with the hand at the ready pose (default: home posture)')
    parser.add_argument('--dt', type=float, default=0.01)
    parser.add_argument('--out', type=Path, default=None, metavar='TRAJECTORY.csv')
    parser.add_argument('--library', type=Path, default=DEFAULT_PATH)


def table_parameters(robot: str, obj: list[float] | None, goal: list[float] | None
                     ) -> dict[str, list[float]]:
    """Stick and goal poses resting on the robot's table from planar x, y, yaw."""
    from lfd_ros.sim.robots import load_robot
    from lfd_ros.sim.scene import scene_config
    scene = scene_config(load_robot(robot))
    params: dict[str, list[float]] = {}
    if obj is not None:
        if not all(math.isfinite(v) for v in obj):
            raise CommandError('--object values must be finite')
        params['object_pose'] = list(scene.rest_pose(obj[0], obj[1], obj[2]))
    if goal is not None:
        if len(goal) not in (2, 3) or not all(math.isfinite(v) for v in goal):
            raise CommandError(f'--goal takes X Y [YAW] (finite), got {goal}')
        params['goal_pose'] = list(scene.rest_pose(goal[0], goal[1],
                                                   goal[2] if len(goal) == 3 else 0.0))
    return params


def make_planner(robot_name: str, ready: bool) -> tuple[TaskPlanner, np.ndarray]:
    from lfd_ros.core.kinematics import Kinematics
    from lfd_ros.sim.demonstrator import ready_configuration
    from lfd_ros.sim.description import robot_planner
    from lfd_ros.sim.robots import load_robot
    robot = load_robot(robot_name)
    kin = Kinematics.from_mjcf(str(robot.mjcf_path), ee_frames=dict(robot.ee_site),
                               base_pose=robot.base_pose)
    q = np.array([robot.home.get(n, 0.0) for n in kin.joint_names])
    hand = robot.grasp_hand
    if ready:
        q = ready_configuration(kin, q, hand, robot.arms[hand])
    planner: TaskPlanner = robot_planner(robot, kin, hand)
    return planner, q


def run(args: argparse.Namespace) -> int:
    if not args.library.expanduser().exists():
        raise CommandError(f'{args.library}: no skill library (learn a task with lfd learn)')
    if not args.dt > 0:
        raise CommandError(f'--dt must be > 0, got {args.dt}')
    store = SkillStore(args.library)
    params = table_parameters(args.robot, args.object, args.goal) or None
    planner, q = make_planner(args.robot, args.ready)
    planner.dt = args.dt
    if '/' in args.name:
        plans = [planner.plan_skill(store.find_skill(args.name), q, parameters=params)]
    else:
        plans = planner.plan_task(store.load_task(args.name), q, parameters=params)
    rows, offset = [], 0.0
    for pl in plans:
        print(f'  {pl.skill.name:32s} {len(pl.t):5d} points {pl.joints.t[-1]:6.2f} s'
              + (f'  (retimed x{pl.joints.retime_factor:.2f} for velocity limits)'
                 if pl.joints.retime_factor > 1 else ''))
        rows.append(np.column_stack([pl.joints.t + offset, pl.joints.q]))
        offset += float(pl.joints.t[-1])
    print(f'planned {len(plans)} skill(s), {offset:.2f} s')
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        header = ','.join(['t', *plans[0].joints.joint_names])
        np.savetxt(args.out, np.vstack(rows), delimiter=',', header=header, comments='',
                   fmt='%.8g')
        print(f'wrote {args.out}')
    return 0
