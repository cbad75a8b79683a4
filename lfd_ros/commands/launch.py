"""``lfd launch DESCRIPTION.yaml``: start a part of the graph and supervise it."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import yaml

from lfd_ros.commands import CommandError
from lfd_ros.domain import check_domain
from lfd_ros.launcher import Graph, compose, load_description

NAME = 'launch'
HELP = 'start nodes from a ROS 2 YAML launch file (launch/*.launch.yaml); Ctrl-C stops them'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('description', type=Path,
                        help='launch file (ROS 2 YAML launch format, e.g. '
                             'launch/graph.launch.yaml)')
    parser.add_argument('launch_args', nargs='*', metavar='NAME:=VALUE',
                        help='launch arguments, as for ros2 launch (e.g. robot:=jvrc1)')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='override a node parameter (repeatable); VALUE is YAML')
    parser.add_argument('--log-dir', type=Path, default=None,
                        help='where node logs go (default: log/<name>-<time>/)')
    parser.add_argument('--compose', nargs='?', const='', default=None, metavar='NODE,NODE',
                        help='run these nodes (default: every lfd_ros node but sim_bridge, '
                             'teleop_demonstrator and skill_server) in one process with one '
                             'executor, '
                             'as a ROS 2 component container does')
    parser.add_argument('--allow-shared-domain', action='store_true',
                        help='start even when another lfd graph runs on this ROS_DOMAIN_ID '
                        '(by default the launch refuses: two graphs on one domain mix their '
                        'topics)')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='stop after this many seconds (default: run until Ctrl-C)')


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    overrides: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not node or not param:
            msg = f'--set {item!r}: expected NODE.PARAM=VALUE'
            raise CommandError(msg)
        overrides.setdefault(node, {})[param] = yaml.safe_load(value)
    return overrides


def parse_launch_args(items: list[str]) -> dict[str, str]:
    """``['robot:=jvrc1']`` -> ``{'robot': 'jvrc1'}``.

    Raises:
        CommandError: an item is not NAME:=VALUE.
    """
    out = {}
    for item in items:
        name, sep, value = item.partition(':=')
        if not sep or not name:
            msg = f'launch argument {item!r}: expected NAME:=VALUE (e.g. robot:=jvrc1)'
            raise CommandError(msg)
        out[name] = value
    return out


def run(args: argparse.Namespace) -> int:
    description = load_description(args.description, overrides=parse_overrides(args.set),
                                   launch_args=parse_launch_args(args.launch_args) or None)
    if args.compose is not None:
        names = [n for n in args.compose.split(',') if n] or None
        description = compose(description, names)
    check_domain(allow_shared=args.allow_shared_domain, what='lfd launch',
                 nodes=[n.name for n in description.nodes])
    log_dir = args.log_dir or Path('log') / f'{description.name}-{time.strftime("%Y%m%d-%H%M%S")}'
    graph = Graph(description, log_dir)
    graph.start()
    end = time.monotonic() + args.duration if args.duration > 0 else None
    return graph.run(until=(lambda: time.monotonic() > end) if end is not None else None)
