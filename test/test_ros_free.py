"""The core (lfd_ros/core, lfd_ros/sim) never imports rclpy: checked on the source and at
import."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / 'lfd_ros'
ROS_FREE = ('core', 'sim')
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'launch', 'lfd_msgs')


def ros_free_files() -> list[Path]:
    return sorted(p for sub in ROS_FREE for p in (PKG / sub).rglob('*.py'))


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split('.')[0])
    return found


@pytest.mark.parametrize('path', ros_free_files(), ids=lambda p: str(p.relative_to(PKG)))
def test_source_does_not_import_ros(path: Path) -> None:
    bad = imported_modules(path) & set(ROS_MODULES)
    assert not bad, f'{path.relative_to(PKG)} imports {sorted(bad)}'


def test_importing_the_core_loads_no_rclpy() -> None:
    modules = sorted('lfd_ros.' + str(p.relative_to(PKG).with_suffix('')).replace('/', '.')
                     .removesuffix('.__init__') for p in ros_free_files())
    code = ('import importlib, sys\n'
            f'for m in {modules!r}:\n'
            '    importlib.import_module(m)\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] in '
            f'{ROS_MODULES!r}))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == '[]', out.stdout


def test_the_checker_sees_an_rclpy_import(tmp_path: Path) -> None:
    sample = tmp_path / 'bad.py'
    sample.write_text('import os\nfrom rclpy.node import Node\n')
    assert 'rclpy' in imported_modules(sample)
