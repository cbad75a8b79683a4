"""The launcher: descriptions, clean shutdown on Ctrl-C, and a dying node reported (exit 1)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from lfd_ros.launcher import LaunchError, parse_description

ROOT = Path(__file__).resolve().parent.parent

from conftest import wait_for  # noqa: E402


def write(tmp_path: Path, data: object) -> Path:
    path = tmp_path / 'graph.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def launch(*args: str, log: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, '-m', 'lfd_ros.cli', 'launch', *args],
                            stdout=log.open('w'), stderr=subprocess.STDOUT, text=True, cwd=ROOT)


def test_description_errors_name_the_problem() -> None:
    with pytest.raises(LaunchError, match='non-empty list "nodes"'):
        parse_description({'nodes': []})
    with pytest.raises(LaunchError, match='exactly one of "module" or "executable"'):
        parse_description({'nodes': [{'name': 'a'}]})
    with pytest.raises(LaunchError, match="unknown keys \\['param'\\]"):
        parse_description({'nodes': [{'name': 'a', 'module': 'm', 'param': {}}]})
    with pytest.raises(LaunchError, match="repeated: \\['a'\\]"):
        parse_description({'nodes': [{'name': 'a', 'module': 'm'}, {'name': 'a', 'module': 'm'}]})
    with pytest.raises(LaunchError, match="not in the description: \\['b'\\]"):
        parse_description({'nodes': [{'name': 'a', 'module': 'm'}]}, overrides={'b': {'x': 1}})


def test_arguments_of_a_node() -> None:
    desc = parse_description({'nodes': [{
        'name': 'mon', 'executable': 'lfd_monitor',
        'parameters': {'period': 0.5, 'expected_nodes': ['a', 'b'], 'flag': True},
        'remappings': {'/x': '/y'}}]}, overrides={'mon': {'period': 2.0}})
    assert desc.nodes[0].argv() == [
        'lfd_monitor', '--ros-args', '-r', '__node:=mon', '-p', 'period:=2.0',
        '-p', 'expected_nodes:=["a", "b"]', '-p', 'flag:=true', '-r', '/x:=/y']


def test_ctrl_c_stops_every_node_cleanly(tmp_path: Path) -> None:
    out = tmp_path / 'launch.out'
    proc = launch(str(ROOT / 'launch_scripts' / 'monitor.yaml'), '--log-dir',
                  str(tmp_path / 'logs'), log=out)
    wait_for(lambda: 'started lfd_monitor' in out.read_text(), 30, what='the node to start')
    time.sleep(1.0)  # let the node finish initializing before the interrupt
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0, out.read_text()
    text = out.read_text()
    assert 'stopped: lfd_monitor=0' in text, text
    assert (tmp_path / 'logs' / 'lfd_monitor.log').exists()


def test_a_dying_node_is_reported_and_the_launcher_fails(tmp_path: Path) -> None:
    # the monitor refuses a non-numeric period and exits: a real node with a bad configuration
    path = write(tmp_path, {'name': 'crash', 'nodes': [
        {'name': 'healthy', 'module': 'lfd_ros.nodes.monitor'},
        {'name': 'broken', 'module': 'lfd_ros.nodes.monitor',
         'parameters': {'period': 'soon'}}]})
    out = tmp_path / 'launch.out'
    proc = launch(str(path), '--log-dir', str(tmp_path / 'logs'), log=out)
    assert proc.wait(60) == 1, out.read_text()
    text = out.read_text()
    assert 'node broken died with exit status' in text, text
    assert 'period' in text  # the tail of the node's log explains why
    assert 'stopped:' not in text


def test_shipped_descriptions_are_valid() -> None:
    from lfd_ros.launcher import load_description

    for path in sorted((ROOT / 'launch_scripts').glob('*.yaml')):
        desc = load_description(path)
        for node in desc.nodes:
            module = node.command[-1]
            assert (ROOT / (module.replace('.', '/') + '.py')).exists(), (path, module)
