"""``lfd skills``: list the tasks and skills of the skill library (offline)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lfd_ros.commands import CommandError
from lfd_ros.io.skill_store import DEFAULT_PATH, SkillStore

NAME = 'skills'
HELP = 'list the tasks and skills of the skill library'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('task', nargs='?', default='', help='only this task')
    parser.add_argument('--library', type=Path, default=DEFAULT_PATH)


def run(args: argparse.Namespace) -> int:
    if not args.library.expanduser().exists():
        raise CommandError(f'{args.library}: no skill library (learn a task with lfd learn)')
    store = SkillStore(args.library)
    tasks = store.list_tasks(args.task)
    if args.task and not tasks:
        raise CommandError(f'unknown task {args.task!r}; the library has '
                           f'{store.task_names() or "no tasks"}')
    for problem in store.problems():
        print(f'warning: {problem}', file=sys.stderr)
    if not tasks:
        print(f'{store.path}: no tasks')
    for t in tasks:
        when = time.strftime('%Y-%m-%d %H:%M', time.localtime(t.learned_at))
        print(f'{t.name} ({t.robot}, {t.n_demonstrations} demonstrations, learned {when})')
        for s in t.skills:
            print(f'  {s["index"]}: {s["name"]:32s} {s["space"]:9s} frame={s["frame"]:6s} '
                  f'{s["duration"]:5.2f} s  {s["n_basis"]} basis')
    return 0
