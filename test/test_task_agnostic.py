"""No task name in the learner (issue 18): lfd_ros/core, the skill server, recognition and the
main job's learning path hold no string constant naming a task of lfd_ros.sim.tasks, and
import nothing from the task definitions (``lfd_ros.sim.tasks``) or the scripted teleoperators."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / 'lfd_ros'


def learner_files() -> list[Path]:
    return sorted([*(PKG / 'core').rglob('*.py'), *(PKG / 'nodes').glob('skill_server*.py')])


def test_the_learner_names_no_task_and_imports_no_task_definition() -> None:
    from lfd_ros.sim.tasks import TASKS
    names = set(TASKS)
    assert {'stick_grasp', 'box_push'} <= names
    found = []
    for path in learner_files():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and node.value.strip() in names:
                found.append(f'{path.relative_to(PKG)}:{node.lineno}: {node.value!r}')
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(
                    ('lfd_ros.sim.tasks', 'lfd_ros.sim.demonstrator', 'lfd_ros.sim.person_demo')):
                found.append(f'{path.relative_to(PKG)}:{node.lineno}: imports {node.module}')
    assert not found, found
