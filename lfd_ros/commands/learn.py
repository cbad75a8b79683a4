"""``lfd learn``: learn a task's skills from its demonstration bags into the skill library.

Offline (no ROS graph needed): the bags are read (``lfd_ros.io.demos``), segmented by their
ground-truth phases when they all have them, else by the segmenter (``--segmentation phases`` or
``bocpd`` forces one), each segment is learned
as a Cartesian DMP of the grasping hand, and the task is stored in the SQLite library
(``--library``, default ``~/.lfd_ros/skills.db``; the ``skill_server`` node reads the same
file).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from lfd_ros.commands import CommandError
from lfd_ros.io.skill_store import DEFAULT_PATH, SkillStore

NAME = 'learn'
HELP = 'learn a task from demonstration bags (a folder or bag paths) into the skill library'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bags', nargs='+', type=Path, metavar='BAGS',
                        help='a task folder (bags/<task>/) or bag directories')
    parser.add_argument('--task', default='', help='task name (default: from the bags)')
    parser.add_argument('--basis', type=int, default=30, help='basis functions (default 30)')
    parser.add_argument('--hand', default='right', help='grasping hand (default right)')
    parser.add_argument('--rate', type=float, default=100.0, help='feature rate Hz (100)')
    parser.add_argument('--segmentation', choices=('auto', 'phases', 'bocpd'), default='auto',
                        help="'auto' (default): the ground-truth phases when every bag has them, "
                        "else 'bocpd'; or force 'phases' or 'bocpd'")
    parser.add_argument('--library', type=Path, default=DEFAULT_PATH)


def run(args: argparse.Namespace) -> int:
    from lfd_ros.core.skills.learning import learn_task
    from lfd_ros.io.demos import load_task
    if args.basis < 2:
        raise CommandError(f'--basis must be >= 2, got {args.basis}')
    for p in args.bags:
        if not p.exists():
            raise CommandError(f'{p}: no such file or directory')
    source = args.bags[0] if len(args.bags) == 1 else list(args.bags)
    demos = load_task(source, rate=args.rate)
    task = learn_task(demos, task=args.task or None, n_basis=args.basis, hand=args.hand,
                      segmentation=args.segmentation)
    store = SkillStore(args.library)
    store.save_task(task)
    print(f'learned task {task.name!r} from {task.n_demonstrations} demonstrations into '
          f'{store.path}:')
    for s in task.skills:
        print(f'  {s.index}: {s.name:32s} frame={s.frame:6s} {s.duration:5.2f} s  gripper '
              f'{s.gripper_start:.1f} -> {s.gripper_end:.1f}')
    return 0
