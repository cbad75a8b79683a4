"""``lfd learn``: learn a task's skills from its demonstration bags into the skill library.

Offline (no ROS graph needed): the bags are read (``lfd_ros.io.demos``); each demonstration's
task parameters are perceived from the recorded object poses (``--object-topic``, default
``/lfd/object/pose``: the object's pose when grasped and when released; typed parameters in the
metadata are annotations, with a warning when more than 1 cm away); the segmenter cuts the
skills (``--segmentation bocpd``, the default; ``ground_truth`` cuts at the recorded phases, for
evaluation only); each segment is learned as a Cartesian DMP of the grasping hand, named from
what it does, in the frame where its end varies least; and the task is stored in the SQLite
library (``--library``, default ``~/.lfd_ros/skills.db``; the ``skill_server`` node reads the
same file). ``--features`` gives the feature selection (``--select`` scores the demonstrations
first, as ``lfd score`` does); it says which hand the task is about and what recognition
compares.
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
    parser.add_argument('--hand', default='',
                        help='the hand the skills drive (default: from the feature selection, '
                        'else the hand that grasped the object)')
    parser.add_argument('--rate', type=float, default=100.0, help='feature rate Hz (100)')
    parser.add_argument('--segmentation', choices=('bocpd', 'ground_truth', 'phases'),
                        default='bocpd',
                        help="'bocpd' (default): the segmenter cuts the skills; 'ground_truth' "
                        "(alias 'phases'): the bags' recorded phases, an evaluation option")
    parser.add_argument('--object-topic', action='append', default=None, metavar='TOPIC',
                        help='a PoseStamped topic of an object, repeatable (default '
                        '/lfd/object/pose); the first one that moved is the task object')
    parser.add_argument('--features', nargs='+', default=None, metavar='FEATURE',
                        help='the feature selection to learn with (default: none, the hand '
                        'position)')
    parser.add_argument('--select', action='store_true',
                        help='score the demonstrations first and learn with the selection')
    parser.add_argument('--library', type=Path, default=DEFAULT_PATH)


def run(args: argparse.Namespace) -> int:
    from lfd_ros.core.skills.learning import learn_task
    from lfd_ros.core.skills.task_parameters import DEFAULT_OBJECT_TOPICS
    from lfd_ros.io.demos import load_task
    if args.basis < 2:
        raise CommandError(f'--basis must be >= 2, got {args.basis}')
    if args.features and args.select:
        raise CommandError('give --features or --select, not both')
    for p in args.bags:
        if not p.exists():
            raise CommandError(f'{p}: no such file or directory')
    source = args.bags[0] if len(args.bags) == 1 else list(args.bags)
    demos = load_task(source, rate=args.rate)
    features: list[str] = list(args.features or [])
    if args.select:
        from lfd_ros.core.selection import score_and_select
        features = list(score_and_select(demos, both=False).selection.features)
        print(f'feature selection: {", ".join(features[:8])}'
              + (' ...' if len(features) > 8 else ''))
    task = learn_task(demos, task=args.task or None, n_basis=args.basis,
                      hand=args.hand or None, segmentation=args.segmentation,
                      features=features,
                      object_topics=args.object_topic or list(DEFAULT_OBJECT_TOPICS))
    store = SkillStore(args.library)
    store.save_task(task)
    cut = ('at the ground-truth phases (evaluation option)'
           if task.skills[0].segmentation == 'ground_truth' else 'by the segmenter')
    print(f'learned task {task.name!r} from {task.n_demonstrations} demonstrations into '
          f'{store.path} ({task.hand} hand, skills cut {cut}):')
    for s in task.skills:
        print(f'  {s.index}: {s.name:32s} frame={s.frame:8s} {s.duration:5.2f} s  gripper '
              f'{s.gripper_start:.1f} -> {s.gripper_end:.1f}')
    for w in task.warnings:
        print(f'warning: {w}')
    return 0
