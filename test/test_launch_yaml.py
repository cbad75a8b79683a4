"""lfd_ros.launch_yaml's entry readers: a launch argument, a node entry."""

from __future__ import annotations

import pytest

from lfd_ros import launch_yaml
from lfd_ros.launch_yaml import LaunchFileError

EXECUTABLES = {'lfd_monitor': 'lfd_ros.nodes.monitor'}


def test_launch_arg_given_default_or_refused() -> None:
    given, args = {'robot': 'jvrc1'}, {}
    launch_yaml._launch_arg({'name': 'robot', 'default': 'default'}, 'w', given, args)
    launch_yaml._launch_arg({'name': 'rate', 'default': 2}, 'w', given, args)
    assert args == {'robot': 'jvrc1', 'rate': '2'} and given == {}
    with pytest.raises(LaunchFileError, match="w: launch argument 'x' has no default"):
        launch_yaml._launch_arg({'name': 'x'}, 'w', {}, {})
    with pytest.raises(LaunchFileError, match='w: an arg needs a "name"'):
        launch_yaml._launch_arg({'default': 1}, 'w', {}, {})


def test_node_entry() -> None:
    node = launch_yaml._node_entry(
        {'pkg': 'lfd_ros', 'exec': 'lfd_monitor', 'name': 'mon_$(var r)', 'namespace': '/n',
         'param': [{'name': 'period', 'value': '$(var rate)'}],
         'remap': [{'from': '/a', 'to': '/$(var r)'}], 'env': [{'name': 'E', 'value': 1}],
         'respawn': 'false', 'respawn_delay': '0.5'},
        'w', {'r': 'x', 'rate': '2.5'}, EXECUTABLES)
    assert node == {'name': 'mon_x', 'module': 'lfd_ros.nodes.monitor',
                    'parameters': {'period': 2.5}, 'remappings': {'/a': '/x'},
                    'env': {'E': '1'}, 'namespace': '/n', 'respawn': False,
                    'respawn_delay': 0.5}
    other = launch_yaml._node_entry({'pkg': 'demo_nodes_cpp', 'exec': 'talker'}, 'w', {},
                                    EXECUTABLES)
    assert other == {'name': 'talker', 'executable': 'talker', 'parameters': {},
                     'remappings': {}, 'env': {}}


@pytest.mark.parametrize(('body', 'message'), [
    ([], 'w: a node entry must be a mapping'),
    ({'pkg': 'p', 'exec': 'e', 'args': '-x'}, "w: unknown node keys \\['args'\\]"),
    ({'pkg': 'p'}, 'w: a node needs "pkg" and "exec"'),
    ({'pkg': 'lfd_ros', 'exec': 'nope'}, "w \\(nope\\): lfd_ros has no executable 'nope'"),
])
def test_node_entry_refusals_name_the_entry(body: object, message: str) -> None:
    with pytest.raises(LaunchFileError, match=message):
        launch_yaml._node_entry(body, 'w', {}, EXECUTABLES)
