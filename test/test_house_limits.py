"""Issue #13, item 7: nodes only wire and convert. Checked on the source (an ast walk):

- every node module of ``lfd_ros/nodes`` (a module that defines its node's ``COMPONENT =
  runtime.Component(...)``, which its ``main`` runs) is at most ``NODE_FILE_MAX`` lines; its
  other logic lives in helper modules beside it or in the ROS-free ``lfd_ros/core`` and
  ``lfd_ros/sim``;
- every function of ``lfd_ros`` (methods and nested functions too) is at most
  ``FUNCTION_MAX`` lines, from its ``def`` to its end, docstring included.

The allow-lists below name exactly what is over a limit today, each with its reason; an entry
that is no longer over its limit (or no longer exists) fails too, so that the lists only shrink.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / 'lfd_ros'
NODE_FILE_MAX = 250
FUNCTION_MAX = 60

#: the node modules as ``setup.py`` registers them (a test keeps the detection honest)
NODE_MODULES = ('feature_scorer', 'monitor', 'recorder', 'segmenter', 'sim_bridge',
                'skill_server', 'teleop_demonstrator', 'teleop_device')

#: node files allowed over NODE_FILE_MAX lines: path (relative to the repository) -> reason
FILE_ALLOWED: dict[str, str] = {}

#: functions allowed over FUNCTION_MAX lines: 'path:qualified name' -> reason
FUNCTION_ALLOWED: dict[str, str] = {}


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _runs_a_node(tree: ast.Module) -> bool:
    """Whether the module assigns ``COMPONENT = runtime.Component(...)`` at its top level."""
    for stmt in tree.body:
        if (isinstance(stmt, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'COMPONENT' for t in stmt.targets)
                and isinstance(stmt.value, ast.Call)
                and isinstance(stmt.value.func, ast.Attribute)
                and stmt.value.func.attr == 'Component'):
            return True
    return False


def node_files() -> list[Path]:
    return sorted(p for p in (PKG / 'nodes').glob('*.py')
                  if _runs_a_node(ast.parse(p.read_text(), filename=str(p))))


def functions(tree: ast.AST, prefix: str = '') -> Iterator[tuple[str, int]]:
    """(qualified name, lines from ``def`` to the end) of every function under ``tree``."""
    for child in ast.iter_child_nodes(tree):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = prefix + child.name
            assert child.end_lineno is not None
            yield name, child.end_lineno - child.lineno + 1
            yield from functions(child, name + '.')
        elif isinstance(child, ast.ClassDef):
            yield from functions(child, prefix + child.name + '.')
        else:
            yield from functions(child, prefix)


def function_lengths() -> dict[str, int]:
    out: dict[str, int] = {}
    for path in sorted(PKG.rglob('*.py')):
        for name, n in functions(ast.parse(path.read_text(), filename=str(path))):
            key = f'{_rel(path)}:{name}'
            out[key] = max(n, out.get(key, 0))
    return out


def test_the_node_modules_are_found() -> None:
    assert [p.stem for p in node_files()] == list(NODE_MODULES)


def test_node_files_are_short() -> None:
    lengths = {_rel(p): len(p.read_text().splitlines()) for p in node_files()}
    over = {f: n for f, n in lengths.items() if n > NODE_FILE_MAX and f not in FILE_ALLOWED}
    assert not over, (f'node modules over {NODE_FILE_MAX} lines (move what is not ROS wiring '
                      f'into a helper module beside the node, or the core): {over}')
    stale = [f for f in FILE_ALLOWED if lengths.get(f, 0) <= NODE_FILE_MAX]
    assert not stale, f'FILE_ALLOWED entries no longer over the limit: remove {stale}'


def test_functions_are_short() -> None:
    lengths = function_lengths()
    over = {f: n for f, n in lengths.items() if n > FUNCTION_MAX and f not in FUNCTION_ALLOWED}
    assert not over, (f'functions over {FUNCTION_MAX} lines (split them into well-named '
                      f'helpers): {over}')
    stale = [f for f in FUNCTION_ALLOWED if lengths.get(f, 0) <= FUNCTION_MAX]
    assert not stale, f'FUNCTION_ALLOWED entries no longer over the limit: remove {stale}'


def test_the_walk_counts_from_def_to_end() -> None:
    tree = ast.parse('class A:\n    def f(self):\n        """Doc."""\n\n        def g():\n'
                     '            pass\n        return 1\n')
    assert dict(functions(tree)) == {'A.f': 6, 'A.f.g': 2}
