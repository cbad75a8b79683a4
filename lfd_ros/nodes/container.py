"""``python -m lfd_ros.nodes.container --node MODULE [--ros-args ...] --node MODULE ...``: several
nodes in one process, with one executor, as a ROS 2 component container runs them.

Each ``MODULE`` is a node module with a ``COMPONENT`` (:class:`lfd_ros.nodes.runtime.Component`);
its ``--ros-args`` (name, parameters, remappings) are that node's own (``cli_args``), as
``ros2 component load`` gives them. ``lfd launch FILE --compose`` writes this command line.

Why: every node process has its own DDS participant and its own Python. Composed, the nodes
share one participant, so a message to several of them (the recorder and the segmenter both
take the 500 Hz state) crosses the process boundary once, and the idle graph has fewer
processes to wake. The price is one GIL: the composed nodes' Python work is serialised, so the
simulation (its real-time loop) stays in a process of its own by default.

One runtime for all (:mod:`lfd_ros.nodes.runtime`): the executor is single-threaded unless a
component asks for threads (then a multi-threaded one with the threads of every component), at
most one component may have a main-thread ``loop``, and SIGINT/SIGTERM stop every node in
order (each ``on_stop`` hook, then the nodes). Exit codes as a single node's: 2 when any
component's configuration is bad (one line naming the node), 1 on an unexpected error.
"""

from __future__ import annotations

import importlib
import sys
import traceback
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from lfd_ros.errors import LfdError
from lfd_ros.nodes import heartbeat, params
from lfd_ros.nodes.runtime import (
    CONFIG_ERRORS,
    EXIT_CONFIG,
    EXIT_ERROR,
    EXIT_OK,
    Component,
    Spinner,
    StopRequest,
    freeze_heap,
    in_flight,
    main_thread,
    make_executor,
)

NAME = 'lfd_container'


class ContainerUsageError(LfdError, ValueError):
    """The container's command line names no node, or a module that is not a component."""


@dataclass(frozen=True)
class Member:
    """One composed node: its module's component and its own ROS arguments."""

    module: str
    component: Component[Any]
    cli_args: tuple[str, ...]

    @property
    def label(self) -> str:
        """The node's name from its ``-r __node:=NAME`` remap, else the component's."""
        args = list(self.cli_args)
        for i, arg in enumerate(args[:-1]):
            if arg == '-r' and args[i + 1].startswith('__node:='):
                return args[i + 1].partition(':=')[2]
        return self.component.name


def split_members(argv: list[str]) -> list[tuple[str, list[str]]]:
    """``['--node', 'm1', '--ros-args', ..., '--node', 'm2']`` -> ``[('m1', [...]), ('m2', [])]``.

    Raises:
        ContainerUsageError: no ``--node``, something before the first one, or a ``--node``
            without a module.
    """
    if not argv or argv[0] != '--node':
        msg = 'usage: python -m lfd_ros.nodes.container --node MODULE [--ros-args ...] ...'
        raise ContainerUsageError(msg)
    out: list[tuple[str, list[str]]] = []
    for arg in argv:
        if arg == '--node':
            out.append(('', []))
        elif not out[-1][0]:
            out[-1] = (arg, [])
        else:
            out[-1][1].append(arg)
    if any(not module for module, _ in out):
        msg = '--node needs a module (e.g. --node lfd_ros.nodes.recorder)'
        raise ContainerUsageError(msg)
    return out


def load_members(argv: list[str]) -> list[Member]:
    """The components named on the command line.

    Raises:
        ContainerUsageError: a module cannot be imported, has no ``COMPONENT``, or more than one
            component has a main-thread loop.
    """
    members = []
    for module, args in split_members(argv):
        try:
            mod = importlib.import_module(module)
        except ImportError as err:
            msg = f'--node {module}: cannot import it ({err})'
            raise ContainerUsageError(msg) from None
        component = getattr(mod, 'COMPONENT', None)
        if not isinstance(component, Component):
            msg = f'--node {module}: not a composable node module (no COMPONENT)'
            raise ContainerUsageError(msg)
        members.append(Member(module, component, tuple(args)))
    loops = [m.label for m in members if m.component.loop is not None]
    if len(loops) > 1:
        msg = (f'at most one composed node may run a main-thread loop; {loops} each do: '
               'run all but one in processes of their own')
        raise ContainerUsageError(msg)
    return members


class ContainerRuntime:
    """The life of a container process (module doc)."""

    def __init__(self, members: list[Member]) -> None:
        self.members = members
        self.stop = StopRequest()

    def run(self) -> int:
        self.stop.install_signal_handlers()
        if self.stop.is_set():
            return EXIT_OK
        rclpy.init(args=[NAME], signal_handler_options=SignalHandlerOptions.NO)
        try:
            return self._run_initialized()
        finally:
            rclpy.try_shutdown()

    def _build(self) -> list[tuple[Member, Node]] | None:
        built: list[tuple[Member, Node]] = []
        for member in self.members:
            if self.stop.is_set():
                break
            try:
                node = member.component.factory(cli_args=list(member.cli_args))
            except CONFIG_ERRORS as err:
                line = ' '.join(str(err).split())
                print(f'{member.label}: invalid configuration: {line}', file=sys.stderr)
                for _, done in built:
                    done.destroy_node()
                return None
            unknown = params.undeclared_overrides(node)
            if unknown:
                node.get_logger().warning(
                    f'ignoring values of parameters it does not have: {unknown}')
            built.append((member, node))
        return built

    def _run_initialized(self) -> int:
        built = self._build()
        if built is None:
            return EXIT_CONFIG
        beats = [heartbeat.announce(node) for _, node in built]
        for member, node in built:
            if member.component.on_start is not None:
                member.component.on_start(node, self.stop)
        threads = sum(m.component.threads for m, _ in built) if any(
            m.component.threads > 1 for m, _ in built) else 1
        executor = make_executor(threads)
        for _, node in built:
            executor.add_node(node)
        freeze_heap()
        drain = max((m.component.drain_timeout for m, _ in built), default=5.0)
        spinner = Spinner(executor, self.stop, drain_timeout=drain)
        spinner.start()
        looping = [(m.component.loop, n) for m, n in built if m.component.loop is not None]
        code = main_thread((lambda: looping[0][0](looping[0][1], self.stop)) if looping
                           else None, self.stop)
        self.stop.request(self.stop.reason or 'finished')
        spinner.join(drain + 5.0)
        if spinner.is_alive():
            print(f'{NAME}: a callback did not finish within {drain + 5:g} s of the stop; '
                  'leaving without destroying the nodes', file=sys.stderr)
            return EXIT_ERROR
        if not spinner.drained or in_flight(executor):
            print(f'{NAME}: stopping with callbacks still in flight', file=sys.stderr)
        if self.stop.error is not None:
            traceback.print_exception(self.stop.error)
            code = EXIT_ERROR
        return self._destroy(built, beats, executor, code)

    def _destroy(self, built: list[tuple[Member, Node]], beats: list[Any], executor: Any,
                 code: int) -> int:
        for member, node in built:
            if member.component.on_stop is not None:
                try:
                    member.component.on_stop(node, self.stop.reason)
                except Exception:  # noqa: BLE001 - the others still stop in order
                    traceback.print_exc()
                    code = EXIT_ERROR
        for _, node in built:
            executor.remove_node(node)
        executor.shutdown(timeout_sec=0)
        pool = getattr(executor, '_executor', None)     # MultiThreadedExecutor's threads
        if pool is not None:
            pool.shutdown(wait=True)
        for (member, node), beat in zip(built, beats, strict=True):
            helper_nodes = member.component.helper_nodes
            for helper in (list(helper_nodes(node)) if helper_nodes is not None else []):
                helper.destroy_node()
            node.destroy_publisher(beat)
            node.destroy_node()
        return code


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        members = load_members(args)
    except ContainerUsageError as err:
        print(f'{NAME}: invalid configuration: {err}', file=sys.stderr)
        sys.exit(EXIT_CONFIG)
    sys.exit(ContainerRuntime(members).run())


if __name__ == '__main__':
    main()
