"""Start a part of the lfd_ros graph from a launch file, as processes with their logs.

ROS ``launch`` is not installable from PyPI, so this is the project's own launcher. It reads the
ROS 2 YAML launch format (``launch/*.launch.yaml``, see :mod:`lfd_ros.launch_yaml`), so the same
files run with ``ros2 launch lfd_ros graph.launch.yaml`` on a native Jazzy install. It also reads
the project's earlier description format (``nodes:``), which names the nodes, their parameters
and remappings::

    name: graph
    nodes:
      - name: lfd_monitor              # ROS node name (and log file name)
        module: lfd_ros.nodes.monitor  # or `executable: lfd_monitor` (a console script)
        parameters: {period: 1.0}
        remappings: {/joint_states: /robot/joint_states}
        required: true                 # default: its death stops the graph
        respawn: false                 # true: restarted when it dies (respawn_delay seconds)

Each node runs as ``python -m MODULE --ros-args -r __node:=NAME -p k:=v ...`` with its output in
``LOG_DIR/NAME.log``. SIGINT/SIGTERM stops every node (SIGINT, then SIGTERM, then SIGKILL after a
grace period). A node with ``respawn`` is restarted when it exits (its log continues, the launcher
says so), unless it exited with status 2 (a bad parameter: restarting cannot help); any other
required node that exits stops the graph and the launcher exits non-zero, naming the node, its exit
status and the tail of its log.

No rclpy here: the launcher only manages processes.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lfd_ros.errors import LfdError
from lfd_ros.launch_yaml import LaunchFileError, is_ros2_launch, to_description
from lfd_ros.nodes import STOP_SIGNALS, is_node_command

#: a node's exit status for a bad parameter or configuration: restarting it cannot help, so a
#: ``respawn`` node that exits with it stops the graph like any required node
CONFIG_ERROR_EXIT = 2


class LaunchError(LfdError):
    """A launch description is invalid, or a node of the graph failed."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a launch description."""

    name: str
    command: tuple[str, ...]
    parameters: dict[str, Any] = field(default_factory=dict)
    remappings: dict[str, str] = field(default_factory=dict)
    required: bool = True
    env: dict[str, str] = field(default_factory=dict)
    namespace: str = ''
    respawn: bool = False
    respawn_delay: float = 0.0
    members: tuple[NodeSpec, ...] = ()     # a container's nodes (:func:`compose`)

    def module(self) -> str | None:
        """The module of a ``python -m MODULE`` node, else None."""
        if len(self.command) == 3 and self.command[1] == '-m':
            return self.command[2]
        return None

    def ros_args(self) -> list[str]:
        """Its ``--ros-args``: name, namespace, parameters, remappings."""
        return self.argv()[len(self.command):]

    def argv(self) -> list[str]:
        if self.members:        # lfd_ros.nodes.container: each node with its own arguments
            args = list(self.command)
            for member in self.members:
                args += ['--node', str(member.module()), *member.ros_args()]
            return args
        args = [*self.command, '--ros-args', '-r', f'__node:={self.name}']
        if self.namespace:
            args += ['-r', f'__ns:={self.namespace}']
        for key, value in self.parameters.items():
            args += ['-p', f'{key}:={param_text(value)}']
        for src, dst in self.remappings.items():
            args += ['-r', f'{src}:={dst}']
        return args


@dataclass(frozen=True)
class LaunchDescription:
    name: str
    nodes: tuple[NodeSpec, ...]


def param_text(value: Any) -> str:
    """A parameter value as ``--ros-args -p`` parses it (YAML flow syntax)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float, str)):
        return str(value)
    return json.dumps(value)


NODE_KEYS = {'name', 'module', 'executable', 'parameters', 'remappings', 'required', 'env',
             'namespace', 'respawn', 'respawn_delay'}


def parse_description(data: Any, *, source: str = 'description',
                      overrides: dict[str, dict[str, Any]] | None = None,
                      launch_args: dict[str, str] | None = None) -> LaunchDescription:
    """Validate a description mapping (a ROS 2 YAML launch file, or the ``nodes:`` format);
    ``overrides`` maps node name -> extra parameters, ``launch_args`` the launch arguments.

    Raises:
        LaunchError: the description is invalid.
    """
    if is_ros2_launch(data):
        try:
            data = to_description(data, source, launch_args=launch_args)
        except LaunchFileError as err:
            raise LaunchError(str(err)) from None
    elif launch_args:
        msg = f'{source}: launch arguments given, but it is not a ROS 2 launch file'
        raise LaunchError(msg)
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list) or not data['nodes']:
        msg = f'{source}: expected a mapping with a non-empty list "nodes"'
        raise LaunchError(msg)
    overrides = overrides or {}
    nodes = []
    for i, raw in enumerate(data['nodes']):
        where = f'{source}: nodes[{i}]'
        if not isinstance(raw, dict) or not raw.get('name'):
            msg = f'{where}: each node needs a "name"'
            raise LaunchError(msg)
        unknown = set(raw) - NODE_KEYS
        if unknown:
            msg = f'{where}: unknown keys {sorted(unknown)}; valid: {sorted(NODE_KEYS)}'
            raise LaunchError(msg)
        if ('module' in raw) == ('executable' in raw):
            msg = f'{where} ({raw["name"]}): give exactly one of "module" or "executable"'
            raise LaunchError(msg)
        command = ((sys.executable, '-m', str(raw['module'])) if 'module' in raw
                   else (str(raw['executable']),))
        params = dict(raw.get('parameters') or {})
        params.update(overrides.get(raw['name'], {}))
        nodes.append(NodeSpec(name=str(raw['name']), command=command, parameters=params,
                              remappings={str(k): str(v) for k, v in
                                          (raw.get('remappings') or {}).items()},
                              required=bool(raw.get('required', True)),
                              env={str(k): str(v) for k, v in (raw.get('env') or {}).items()},
                              namespace=str(raw.get('namespace') or ''),
                              respawn=bool(raw.get('respawn', False)),
                              respawn_delay=float(raw.get('respawn_delay', 0.0))))
    names = [n.name for n in nodes]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        msg = f'{source}: node names must be unique; repeated: {dupes}'
        raise LaunchError(msg)
    unknown = set(overrides) - set(names)
    if unknown:
        msg = f'{source}: parameters given for nodes not in the description: {sorted(unknown)}'
        raise LaunchError(msg)
    return LaunchDescription(name=str(data.get('name', Path(source).stem)), nodes=tuple(nodes))


#: the lfd_ros nodes not composed unless named: sim_bridge and teleop_demonstrator run a
#: real-time loop in their main thread; the skill server asks for a multi-threaded executor
#: (its executions last seconds), which would then run every composed node's callbacks
#: through rclpy's thread pool
OWN_PROCESS_MODULES = ('lfd_ros.nodes.sim_bridge', 'lfd_ros.nodes.teleop_demonstrator',
                       'lfd_ros.nodes.skill_server')
CONTAINER_NAME = 'lfd_container'


def compose(description: LaunchDescription, names: list[str] | None = None) -> LaunchDescription:
    """The description with the nodes ``names`` (default: every lfd_ros node but those of
    :data:`OWN_PROCESS_MODULES`) in one container process (:mod:`lfd_ros.nodes.container`),
    started where the first of them was. The container is required or respawned when any of
    its nodes is (the longest respawn delay); its log is ``lfd_container.log``.

    Raises:
        LaunchError: a name is not a node of the description, a named node is not an lfd_ros
            node module, two of them set the same environment variable differently, or fewer
            than two nodes would be composed.
    """
    by_name = {n.name: n for n in description.nodes}
    if names is None:
        chosen = [n for n in description.nodes
                  if (m := n.module()) is not None and m.startswith('lfd_ros.nodes.')
                  and m not in OWN_PROCESS_MODULES]
    else:
        unknown = [n for n in names if n not in by_name]
        if unknown:
            msg = f'--compose: no node {unknown} in {description.name}; nodes: {sorted(by_name)}'
            raise LaunchError(msg)
        chosen = [by_name[n] for n in dict.fromkeys(names)]
    foreign = [n.name for n in chosen if not (n.module() or '').startswith('lfd_ros.nodes.')]
    if foreign:
        msg = f'--compose: {foreign} are not lfd_ros nodes; only those can be composed'
        raise LaunchError(msg)
    if len(chosen) < 2:
        msg = f'--compose: {len(chosen)} node(s) to compose; a container needs at least two'
        raise LaunchError(msg)
    env: dict[str, str] = {}
    for spec in chosen:
        clash = [k for k, v in spec.env.items() if env.get(k, v) != v]
        if clash:
            msg = f'--compose: {spec.name} sets {clash} differently from another composed node'
            raise LaunchError(msg)
        env.update(spec.env)
    container = NodeSpec(name=CONTAINER_NAME,
                         command=(sys.executable, '-m', 'lfd_ros.nodes.container'),
                         required=any(n.required for n in chosen), env=env,
                         respawn=any(n.respawn for n in chosen),
                         respawn_delay=max(n.respawn_delay for n in chosen),
                         members=tuple(chosen))
    composed = {n.name for n in chosen}
    nodes = [container if spec.name == chosen[0].name else spec for spec in description.nodes
             if spec.name not in composed or spec.name == chosen[0].name]
    return LaunchDescription(name=description.name, nodes=tuple(nodes))


def load_description(path: str | Path, *, overrides: dict[str, dict[str, Any]] | None = None,
                     launch_args: dict[str, str] | None = None) -> LaunchDescription:
    """Read and validate a launch file.

    Raises:
        LaunchError: unreadable, not YAML, or invalid.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        msg = f'cannot read launch description {path}: {err.strerror}'
        raise LaunchError(msg) from None
    except yaml.YAMLError as err:
        msg = f'{path} is not valid YAML: {err}'
        raise LaunchError(msg) from None
    return parse_description(data, source=str(path), overrides=overrides,
                             launch_args=launch_args)


def find_description(name: str) -> Path:
    """A shipped launch file by file name: the source tree's ``launch/``, or the installed
    ``share/lfd_ros/launch/``.

    Raises:
        LaunchError: not found.
    """
    candidates = [Path(__file__).resolve().parents[1] / 'launch' / name,
                  Path(sys.prefix) / 'share' / 'lfd_ros' / 'launch' / name]
    for path in candidates:
        if path.exists():
            return path
    msg = f'launch description {name!r} not found (looked in {[str(c) for c in candidates]})'
    raise LaunchError(msg)


def popen(args: list[str], **kwargs: Any) -> subprocess.Popen[bytes]:
    """``subprocess.Popen(args, **kwargs)``; a node command (:func:`lfd_ros.nodes.is_node_command`)
    starts with SIGINT/SIGTERM blocked, so a stop sent while its interpreter still starts stays
    pending until the node takes the signals over (then: a clean stop, exit 0)."""
    if not is_node_command(args):
        return subprocess.Popen(args, **kwargs)  # noqa: S603
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)  # this thread's, inherited
    try:
        return subprocess.Popen(args, **kwargs)  # noqa: S603
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def log_tail(path: Path, lines: int = 8) -> str:
    try:
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return ''


class Graph:
    """The running processes of a launch description."""

    def __init__(self, description: LaunchDescription, log_dir: str | Path, *,
                 say: Callable[[str], None] = print) -> None:
        self.description = description
        self.log_dir = Path(log_dir)
        self.say = say
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.logs: dict[str, Path] = {}
        self.restarts: dict[str, int] = {}
        self._dead_since: dict[str, float] = {}

    def start(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.description.nodes:
            self._start_node(spec, append=False)

    def _start_node(self, spec: NodeSpec, *, append: bool) -> None:
        log = self.log_dir / f'{spec.name}.log'
        env = dict(os.environ, PYTHONUNBUFFERED='1', **spec.env)
        with log.open('ab' if append else 'wb') as fh:
            try:
                proc = popen(spec.argv(), stdout=fh, stderr=subprocess.STDOUT, env=env,
                             start_new_session=True)
            except OSError as err:
                self.stop()
                msg = f'cannot start node {spec.name} ({spec.command[0]}): {err.strerror}'
                raise LaunchError(msg) from None
        self.procs[spec.name] = proc
        self.logs[spec.name] = log
        self.say(f'[launch] {"restarted" if append else "started"} {spec.name} '
                 f'(pid {proc.pid}), log {log}')

    def failed(self) -> tuple[str, int] | None:
        """The first required node without ``respawn`` that has exited, with its status."""
        for spec in self.description.nodes:
            code = self.procs[spec.name].poll()
            if code is not None and spec.required and (not spec.respawn
                                                        or code == CONFIG_ERROR_EXIT):
                return spec.name, code
        return None

    def respawn(self) -> list[str]:
        """Restart each ``respawn`` node that has exited (after its ``respawn_delay``);
        returns the names restarted."""
        restarted = []
        now = time.monotonic()
        for spec in self.description.nodes:
            code = self.procs[spec.name].poll()
            if code is None or not spec.respawn or code == CONFIG_ERROR_EXIT:
                continue
            since = self._dead_since.setdefault(spec.name, now)
            if now - since < spec.respawn_delay:
                continue
            self.say(f'[launch] node {spec.name} died with exit status {code}; restarting it')
            del self._dead_since[spec.name]
            self._start_node(spec, append=True)
            self.restarts[spec.name] = self.restarts.get(spec.name, 0) + 1
            restarted.append(spec.name)
        return restarted

    def stop(self, grace: float = 10.0) -> dict[str, int]:
        """Stop every node: SIGINT, then SIGTERM, then SIGKILL. Returns exit statuses."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for proc in alive:
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(sig)
            deadline = time.monotonic() + (grace if sig != signal.SIGKILL else 5.0)
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)
        return {name: int(p.wait()) for name, p in self.procs.items()}

    def run(self, *, until: Callable[[], bool] | None = None, poll: float = 0.1) -> int:
        """Supervise until Ctrl-C / SIGTERM, ``until()`` is true, or a required node dies.

        Returns 0 on a requested stop, 1 when a required node died (reported with its log).
        """
        stop_requested = False

        def on_signal(signum: int, _frame: object) -> None:
            nonlocal stop_requested
            stop_requested = True

        previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while not stop_requested and not (until is not None and until()):
                dead = self.failed()
                if dead is not None:
                    name, code = dead
                    self.say(f'[launch] node {name} died with exit status {code}; stopping the '
                             f'graph. Last lines of {self.logs[name]}:\n'
                             f'{log_tail(self.logs[name])}')
                    self.stop()
                    return 1
                self.respawn()
                time.sleep(poll)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        codes = self.stop()
        self.say('[launch] stopped: ' + ', '.join(f'{n}={c}' for n, c in codes.items()))
        return 0
