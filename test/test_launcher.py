"""The launcher: descriptions, clean shutdown on Ctrl-C, and a dying node reported (exit 1)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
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


LAUNCHED: list[subprocess.Popen[str]] = []


def launch(*args: str, log: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, '-m', 'lfd_ros.cli', 'launch', *args],
                            stdout=log.open('w'), stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    LAUNCHED.append(proc)
    return proc


@pytest.fixture(autouse=True)
def _stop_launchers() -> Iterator[None]:
    """A failed test leaves no graph behind: its launchers get SIGTERM (which stops the nodes)."""
    yield
    while LAUNCHED:
        proc = LAUNCHED.pop()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()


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


def in_graph(ros_node: object, name: str) -> Callable[[], bool]:
    """A predicate: the node ``name`` is in the ROS graph (it has finished starting)."""
    import rclpy

    def check() -> bool:
        rclpy.spin_once(ros_node, timeout_sec=0.05)
        return name in ros_node.get_node_names()  # type: ignore[attr-defined]
    return check


def publishing(ros_node: object) -> Callable[[], bool]:
    """A predicate: a running monitor has published /lfd/graph_status to this test (a live
    process, not a participant of an earlier one still in DDS discovery)."""
    import rclpy

    from lfd_msgs.msg import GraphStatus

    from lfd_ros import topics
    got: list[GraphStatus] = []
    ros_node.create_subscription(GraphStatus, topics.GRAPH_STATUS,  # type: ignore[attr-defined]
                                 got.append, 10)

    def check() -> bool:
        rclpy.spin_once(ros_node, timeout_sec=0.05)
        return bool(got)
    return check


def test_ctrl_c_stops_every_node_cleanly(tmp_path: Path, ros_node: object) -> None:
    out = tmp_path / 'launch.out'
    proc = launch(str(ROOT / 'launch' / 'monitor.launch.yaml'), '--log-dir',
                  str(tmp_path / 'logs'), log=out)
    wait_for(lambda: 'started lfd_monitor' in out.read_text(), 30, what='the node to start')
    wait_for(publishing(ros_node), 30, what='the monitor publishing its graph status')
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

    paths = sorted((ROOT / 'launch').glob('*.launch.yaml'))
    assert len(paths) >= 3
    for path in paths:
        assert yaml.safe_load(path.read_text()).keys() == {'launch'}   # the ROS 2 format
        desc = load_description(path)
        for node in desc.nodes:
            module = node.command[-1]
            assert (ROOT / (module.replace('.', '/') + '.py')).exists(), (path, module)


def test_ros2_yaml_launch_format() -> None:
    """The ROS 2 YAML launch format: arg/var substitution (typed), param, remap, namespace,
    env, respawn; an lfd_ros executable runs as its console script's module."""
    data = {'launch': [
        {'arg': {'name': 'robot', 'default': 'default'}},
        {'arg': {'name': 'rate', 'default': '2.5'}},
        {'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor', 'name': 'mon', 'namespace': '/r',
                  'respawn': 'true', 'respawn_delay': 0.5,
                  'param': [{'name': 'period', 'value': '$(var rate)'},
                            {'name': 'label', 'value': 'robot-$(var robot)'},
                            {'name': 'expected_nodes', 'value': ['a', '$(var robot)']}],
                  'remap': [{'from': '/x', 'to': '/y'}],
                  'env': [{'name': 'LFD_X', 'value': '$(var robot)'}]}}]}
    desc = parse_description(data, source='t.launch.yaml', launch_args={'robot': 'jvrc1'})
    node = desc.nodes[0]
    assert desc.name == 't' and node.name == 'mon' and node.respawn and node.respawn_delay == 0.5
    assert node.command[-1] == 'lfd_ros.nodes.monitor'
    assert node.parameters == {'period': 2.5, 'label': 'robot-jvrc1',
                               'expected_nodes': ['a', 'jvrc1']}
    assert node.env == {'LFD_X': 'jvrc1'}
    assert node.argv()[node.argv().index('--ros-args'):] == [
        '--ros-args', '-r', '__node:=mon', '-r', '__ns:=/r', '-p', 'period:=2.5',
        '-p', 'label:=robot-jvrc1', '-p', 'expected_nodes:=["a", "jvrc1"]', '-r', '/x:=/y']


@pytest.mark.parametrize(('data', 'args', 'message'), [
    ({'launch': []}, None, 'non-empty list'),
    ({'launch': [{'group': {}}]}, None, "unsupported entry 'group'"),
    ({'launch': [{'node': {'pkg': 'lfd_ros'}}]}, None, 'needs "pkg" and "exec"'),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'nope'}}]}, None, "no executable 'nope'"),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor', 'args': '-x'}}]}, None,
     "unknown node keys \\['args'\\]"),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor',
                           'param': [{'name': 'p', 'value': '$(var x)'}]}}]}, None,
     '\\$\\(var x\\) names no launch argument'),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor',
                           'param': [{'from': 'params.yaml'}]}}]}, None, 'parameter files'),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor', 'respawn': 'maybe'}}]},
     None, 'expected true or false'),
    ({'launch': [{'node': {'pkg': 'lfd_ros', 'exec': 'lfd_monitor'}}]}, {'robot': 'x'},
     "launch arguments \\['robot'\\] are not declared"),
])
def test_ros2_launch_errors_name_the_entry(data: object, args: dict[str, str] | None,
                                           message: str) -> None:
    with pytest.raises(LaunchError, match=message):
        parse_description(data, source='bad.launch.yaml', launch_args=args)


def test_a_node_killed_is_respawned(tmp_path: Path, ros_node: object) -> None:
    """respawn: a node killed with SIGKILL is started again within 5 s and the graph runs on."""
    path = tmp_path / 'respawn.launch.yaml'
    path.write_text(yaml.safe_dump({'launch': [{'node': {
        'pkg': 'lfd_ros', 'exec': 'lfd_monitor', 'name': 'mon', 'respawn': 'true'}}]}))
    out = tmp_path / 'launch.out'
    proc = launch(str(path), '--log-dir', str(tmp_path / 'logs'), log=out)
    pid_line = wait_for(lambda: [ln for ln in out.read_text().splitlines()
                                 if 'started mon (pid' in ln], 30, what='the node to start')
    pid = int(pid_line[0].split('(pid ')[1].split(')')[0])
    ready = publishing(ros_node)
    wait_for(ready, 30, what='the node publishing')
    killed = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    wait_for(lambda: 'restarted mon' in out.read_text(), 5, what='the node to be restarted')
    assert time.monotonic() - killed < 5
    assert proc.poll() is None, out.read_text()
    # back in the graph: a new process (discovery of the new participant; load may slow it)
    new_pid = int(out.read_text().split('restarted mon (pid ')[1].split(')')[0])
    assert new_pid != pid
    wait_for(lambda: 'mon' in ros_node.get_node_names() and proc.poll() is None  # type: ignore
             and os.path.exists(f'/proc/{new_pid}'), 30, what='the restarted node')
    time.sleep(2.0)   # let the restarted node finish starting before the interrupt
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0, out.read_text()
    assert 'stopped: mon=0' in out.read_text(), out.read_text()


def test_compose_puts_the_lfd_nodes_but_the_simulation_in_one_container() -> None:
    from lfd_ros.launcher import CONTAINER_NAME, compose, load_description
    desc = load_description(ROOT / 'launch' / 'graph.launch.yaml')
    composed = compose(desc)
    names = [n.name for n in composed.nodes]
    assert names == [CONTAINER_NAME, 'sim_bridge', 'skill_server']   # at the first one's place
    container = composed.nodes[0]
    assert [m.name for m in container.members] == ['lfd_monitor', 'recorder', 'segmenter',
                                                   'feature_scorer']
    assert container.respawn and container.required
    argv = container.argv()
    assert argv[1:3] == ['-m', 'lfd_ros.nodes.container']
    # each node keeps its own name and parameters, after its own --node
    rec = argv.index('lfd_ros.nodes.recorder')
    seg = argv.index('lfd_ros.nodes.segmenter')
    assert argv[rec - 1] == '--node' and '__node:=recorder' in argv[rec:seg]
    assert any(a.startswith('bag_root:=') for a in argv[rec:seg])
    named = compose(desc, ['recorder', 'segmenter'])
    assert [n.name for n in named.nodes] == ['lfd_monitor', 'sim_bridge', CONTAINER_NAME,
                                             'feature_scorer', 'skill_server']
    with pytest.raises(LaunchError, match="no node \\['nope'\\]"):
        compose(desc, ['recorder', 'nope'])
    with pytest.raises(LaunchError, match='at least two'):
        compose(desc, ['recorder'])
    foreign = parse_description({'nodes': [{'name': 'a', 'executable': 'other_tool'},
                                           {'name': 'b', 'module': 'lfd_ros.nodes.monitor'}]})
    with pytest.raises(LaunchError, match="\\['a'\\] are not lfd_ros nodes"):
        compose(foreign, ['a', 'b'])


def test_container_command_line_errors_name_the_problem() -> None:
    from lfd_ros.nodes.container import ContainerUsageError, load_members, split_members
    assert split_members(['--node', 'm1', '--ros-args', '-r', '__node:=x', '--node', 'm2']) == [
        ('m1', ['--ros-args', '-r', '__node:=x']), ('m2', [])]
    with pytest.raises(ContainerUsageError, match='usage'):
        split_members(['m1'])
    with pytest.raises(ContainerUsageError, match='needs a module'):
        split_members(['--node'])
    with pytest.raises(ContainerUsageError, match='not a composable node module'):
        load_members(['--node', 'lfd_ros.topics'])
    with pytest.raises(ContainerUsageError, match='at most one composed node'):
        load_members(['--node', 'lfd_ros.nodes.sim_bridge', '--node',
                      'lfd_ros.nodes.teleop_demonstrator'])
    out = subprocess.run([sys.executable, '-m', 'lfd_ros.nodes.container', '--node',
                          'lfd_ros.nodes.nothing_here'], capture_output=True, text=True,
                         cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "lfd_container: invalid configuration: --node lfd_ros.nodes.nothing_here: cannot "
        "import it (No module named 'lfd_ros.nodes.nothing_here')"]


def test_composed_nodes_run_in_one_process_and_stop_cleanly(tmp_path: Path,
                                                            ros_node: object) -> None:
    """``lfd launch --compose``: the monitor and the segmenter in one process, each a node of
    its own name that works (the monitor publishes, the segmenter answers its reset), one
    process, exit 0 on Ctrl-C for both; a bad parameter of one composed node: exit 2 with its
    name."""
    from std_srvs.srv import Trigger

    from lfd_ros import topics
    path = write(tmp_path, {'name': 'pair', 'nodes': [
        {'name': 'lfd_monitor', 'module': 'lfd_ros.nodes.monitor'},
        {'name': 'segmenter', 'module': 'lfd_ros.nodes.segmenter',
         'parameters': {'bag_roots': [str(tmp_path / 'bags')]}}]})
    out = tmp_path / 'launch.out'
    proc = launch(str(path), '--compose', '--log-dir', str(tmp_path / 'logs'), log=out)
    wait_for(lambda: 'started lfd_container' in out.read_text(), 30, what='the container')
    wait_for(publishing(ros_node), 60, what='the composed monitor publishing')
    wait_for(in_graph(ros_node, 'segmenter'), 30, what='the composed segmenter')
    pid = int(out.read_text().split('started lfd_container (pid ')[1].split(')')[0])
    from lfd_ros.client import call
    reset = ros_node.create_client(Trigger, topics.SEGMENTER_RESET)  # type: ignore
    reply = call(ros_node, reset, Trigger.Request(), 30)
    assert reply.success, reply
    argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    assert b'lfd_ros.nodes.monitor' in argv and b'lfd_ros.nodes.segmenter' in argv
    assert 'segmenter.log' not in [p.name for p in (tmp_path / 'logs').iterdir()]
    proc.send_signal(signal.SIGINT)
    assert proc.wait(60) == 0, out.read_text()
    assert 'stopped: lfd_container=0' in out.read_text(), out.read_text()

    bad = write(tmp_path, {'name': 'bad', 'nodes': [
        {'name': 'lfd_monitor', 'module': 'lfd_ros.nodes.monitor'},
        {'name': 'broken', 'module': 'lfd_ros.nodes.monitor', 'parameters': {'period': 'x'}}]})
    out2 = tmp_path / 'launch2.out'
    proc2 = launch(str(bad), '--compose', '--log-dir', str(tmp_path / 'logs2'), log=out2)
    assert proc2.wait(60) == 1, out2.read_text()
    log = (tmp_path / 'logs2' / 'lfd_container.log').read_text()
    assert 'broken: invalid configuration' in log and 'period' in log, log
    assert 'exit status 2' in out2.read_text()


def test_a_second_graph_on_the_domain_is_refused(tmp_path: Path, ros_node: object) -> None:
    """``lfd launch`` refuses to start beside a running lfd graph on its ROS_DOMAIN_ID (one
    line: the domain, the nodes and the launch holding the domain's lock; exit 2, nothing
    started); ``--allow-shared-domain`` starts anyway. (``lfd demo`` runs the same check,
    :func:`lfd_ros.domain.check_domain`; it is not started here: when its check missed, a
    timed-out demo left its graph running.)"""
    domain = os.environ['ROS_DOMAIN_ID']
    monitor = str(ROOT / 'launch' / 'monitor.launch.yaml')
    out = tmp_path / 'first.out'
    first = launch(monitor, '--log-dir', str(tmp_path / 'logs1'), log=out)
    wait_for(publishing(ros_node), 60, what='the first graph running')

    out2 = tmp_path / 'second.out'
    second = launch(monitor, '--log-dir', str(tmp_path / 'logs2'), log=out2)
    assert second.wait(60) == 2, out2.read_text()
    lines = out2.read_text().strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith('lfd launch: error: another lfd graph runs on '
                               f'ROS_DOMAIN_ID={domain} (lfd_monitor; lfd launch, '
                               f'pid {first.pid})'), lines
    assert '--allow-shared-domain' in lines[0]
    assert not (tmp_path / 'logs2').exists()          # no node was started

    out3 = tmp_path / 'third.out'
    third = launch(monitor, '--allow-shared-domain', '--log-dir', str(tmp_path / 'logs3'),
                   log=out3)
    wait_for(lambda: 'started lfd_monitor' in out3.read_text() or third.poll() is not None,
             60, what='the third launch starting its node')
    assert third.poll() is None, out3.read_text()
    for proc, text in ((third, out3), (first, out)):
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0, text.read_text()


def test_a_killed_graph_is_not_taken_for_a_running_one(start_node, ros_node: object) -> None:
    """A node killed with SIGKILL stays in the ROS graph (DDS discovery) for seconds, but its
    heartbeat is dead at once: the domain check does not count it."""
    import rclpy

    from lfd_ros.domain import find_lfd_nodes

    name = f'ghost_{os.getpid()}'
    node = start_node('lfd_ros.nodes.monitor', '--ros-args', '-r', f'__node:={name}')
    wait_for(in_graph(ros_node, name), 60, what='the monitor in the graph')
    assert find_lfd_nodes() == [name]
    node.stop(signal.SIGKILL)
    assert find_lfd_nodes() == []
    rclpy.spin_once(ros_node, timeout_sec=0.05)
    # (the point of the test: the killed node is usually still in the graph here)
    print(f'killed node still in the graph: {name in ros_node.get_node_names()}')  # type: ignore
