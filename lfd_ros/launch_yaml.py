"""Launch files in the ROS 2 YAML launch format, read without ROS ``launch`` (not on PyPI).

The same file runs with ``ros2 launch lfd_ros graph.launch.yaml`` on a native Jazzy install and
with ``lfd launch launch/graph.launch.yaml`` here. The subset of the format read::

    launch:
      - arg: {name: robot, default: default}          # a launch argument, $(var robot)
      - node:
          pkg: lfd_ros
          exec: sim_bridge                            # the package's executable
          name: sim_bridge                            # node name (default: exec)
          namespace: /robot                           # optional
          respawn: 'true'                             # restart it when it dies
          respawn_delay: 1.0                          # seconds before the restart
          param:
            - {name: robot, value: $(var robot)}
          remap:
            - {from: /joint_states, to: /robot/joint_states}
          env:
            - {name: MUJOCO_GL, value: egl}

Substitutions: ``$(var NAME)`` (a launch argument) and ``$(env NAME [DEFAULT])``. An ``lfd_ros``
executable runs as ``python -m`` its console script's module (so the venv need not be on the
PATH); another package's executable is looked up on the PATH.
"""

from __future__ import annotations

import os
import re
from importlib import metadata
from typing import Any

from lfd_ros.errors import LfdError

PACKAGE = 'lfd_ros'
NODE_KEYS = {'pkg', 'exec', 'name', 'namespace', 'param', 'remap', 'env', 'respawn',
             'respawn_delay', 'output'}
_SUBST = re.compile(r'\$\((var|env)\s+([^)\s]+)(?:\s+([^)]*))?\)')


class LaunchFileError(LfdError, ValueError):
    """A ROS 2 YAML launch file this reader cannot take (named with the entry at fault)."""


def is_ros2_launch(data: Any) -> bool:
    """Whether parsed YAML is a ROS 2 launch file (a mapping with a ``launch`` list)."""
    return isinstance(data, dict) and 'launch' in data


def package_executables() -> dict[str, str]:
    """``{executable: module}`` of this package's console scripts (its entry points)."""
    out = {}
    for ep in metadata.entry_points(group='console_scripts'):
        if ep.value.startswith(f'{PACKAGE}.'):
            out[ep.name] = ep.value.partition(':')[0]
    return out


def _substitute(value: Any, args: dict[str, str], where: str) -> Any:
    """Apply ``$(var ..)`` / ``$(env ..)`` in strings (recursively in lists)."""
    if isinstance(value, list):
        return [_substitute(v, args, where) for v in value]
    if not isinstance(value, str):
        return value

    def one(match: re.Match[str]) -> str:
        kind, name, default = match.group(1), match.group(2), match.group(3)
        if kind == 'var':
            if name not in args:
                msg = f'{where}: $(var {name}) names no launch argument; declared: {sorted(args)}'
                raise LaunchFileError(msg)
            return args[name]
        got = os.environ.get(name, default)
        if got is None:
            msg = f'{where}: $(env {name}) is not set and has no default'
            raise LaunchFileError(msg)
        return got

    whole = _SUBST.fullmatch(value)
    result = _SUBST.sub(one, value)
    if whole is not None and whole.group(1) == 'var':
        return _typed(result)     # a whole-value substitution keeps the argument's YAML type
    return result


def _typed(text: str) -> Any:
    import yaml
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _truth(value: Any, where: str) -> bool:
    if isinstance(value, bool):
        return value
    if str(value).lower() in ('true', 'false'):
        return str(value).lower() == 'true'
    msg = f'{where}: expected true or false, got {value!r}'
    raise LaunchFileError(msg)


def _pairs(raw: Any, keys: tuple[str, str], where: str) -> list[tuple[str, Any]]:
    if raw is None:
        return []
    if not isinstance(raw, list) or not all(isinstance(e, dict) for e in raw):
        msg = f'{where}: expected a list of {{{keys[0]}: .., {keys[1]}: ..}} entries'
        raise LaunchFileError(msg)
    out = []
    for i, entry in enumerate(raw):
        if set(entry) != set(keys):
            msg = (f'{where}[{i}]: expected exactly the keys {list(keys)}, got {sorted(entry)}'
                   + (' (parameter files, "from:", are not supported)' if 'from' in entry
                      and keys[0] == 'name' else ''))
            raise LaunchFileError(msg)
        out.append((str(entry[keys[0]]), entry[keys[1]]))
    return out


def _launch_arg(body: Any, where: str, given: dict[str, str], args: dict[str, str]) -> None:
    """Declare the launch argument of an ``arg:`` entry in ``args``: its value given (taken
    out of ``given``), else its default."""
    if not isinstance(body, dict) or 'name' not in body:
        msg = f'{where}: an arg needs a "name"'
        raise LaunchFileError(msg)
    name = str(body['name'])
    if name in given:
        args[name] = given.pop(name)
    elif 'default' in body:
        args[name] = str(body['default'])
    else:
        msg = f'{where}: launch argument {name!r} has no default and was not given'
        raise LaunchFileError(msg)


def _node_entry(body: Any, where: str, args: dict[str, str],
                executables: dict[str, str]) -> dict[str, Any]:
    """The launcher's description of a ``node:`` entry, the launch arguments ``args``
    substituted."""
    if not isinstance(body, dict):
        msg = f'{where}: a node entry must be a mapping'
        raise LaunchFileError(msg)
    unknown = set(body) - NODE_KEYS
    if unknown:
        msg = f'{where}: unknown node keys {sorted(unknown)}; valid: {sorted(NODE_KEYS)}'
        raise LaunchFileError(msg)
    if not body.get('pkg') or not body.get('exec'):
        msg = f'{where}: a node needs "pkg" and "exec"'
        raise LaunchFileError(msg)
    pkg, exe = str(body['pkg']), str(body['exec'])
    name = str(_substitute(body.get('name', exe), args, where))
    where = f'{where} ({name})'
    node: dict[str, Any] = {'name': name}
    if pkg == PACKAGE:
        if exe not in executables:
            msg = f'{where}: {PACKAGE} has no executable {exe!r}; it has {sorted(executables)}'
            raise LaunchFileError(msg)
        node['module'] = executables[exe]
    else:
        node['executable'] = exe
    node['parameters'] = {k: _substitute(v, args, where)
                          for k, v in _pairs(body.get('param'), ('name', 'value'),
                                             f'{where} param')}
    node['remappings'] = {str(_substitute(k, args, where)): str(_substitute(v, args, where))
                          for k, v in _pairs(body.get('remap'), ('from', 'to'),
                                             f'{where} remap')}
    node['env'] = {k: str(_substitute(v, args, where))
                   for k, v in _pairs(body.get('env'), ('name', 'value'), f'{where} env')}
    if body.get('namespace'):
        node['namespace'] = str(_substitute(body['namespace'], args, where))
    if 'respawn' in body:
        node['respawn'] = _truth(_substitute(body['respawn'], args, where),
                                 f'{where} respawn')
    if 'respawn_delay' in body:
        node['respawn_delay'] = float(_substitute(body['respawn_delay'], args, where))
    return node


def to_description(data: Any, source: str, *,
                   launch_args: dict[str, str] | None = None) -> dict[str, Any]:
    """A ROS 2 YAML launch file -> the launcher's description mapping (``nodes:`` list).

    Raises:
        LaunchFileError: an entry is malformed or uses what this reader does not support.
    """
    entries = data.get('launch')
    if not isinstance(entries, list) or not entries:
        msg = f'{source}: "launch" must be a non-empty list of entries'
        raise LaunchFileError(msg)
    args: dict[str, str] = {}
    given = dict(launch_args or {})
    executables = package_executables()
    nodes = []
    for i, entry in enumerate(entries):
        where = f'{source}: launch[{i}]'
        if not isinstance(entry, dict) or len(entry) != 1:
            msg = f'{where}: expected one "arg:" or "node:" entry'
            raise LaunchFileError(msg)
        kind, body = next(iter(entry.items()))
        if kind == 'arg':
            _launch_arg(body, where, given, args)
        elif kind == 'node':
            nodes.append(_node_entry(body, where, args, executables))
        else:
            msg = f'{where}: unsupported entry {kind!r} (this reader takes "arg" and "node")'
            raise LaunchFileError(msg)
    if given:
        msg = (f'{source}: launch arguments {sorted(given)} are not declared; '
               f'declared: {sorted(args)}')
        raise LaunchFileError(msg)
    if not nodes:
        msg = f'{source}: no node entries'
        raise LaunchFileError(msg)
    stem = os.path.basename(source).removesuffix('.yaml').removesuffix('.launch')
    return {'name': stem, 'nodes': nodes}
