"""The one runtime of every node's ``main()``: start, spin, stop on a signal, exit with a code.

:func:`run` builds the node, spins its executor in a background thread, runs the node's own loop
(or waits) in the main thread, and on SIGINT/SIGTERM stops everything in order, in the main
thread: the loop ends, the spinner finishes its callbacks in flight and is joined, the node's
``on_stop`` hook runs (e.g. the recorder closes its bag), the nodes are destroyed, the executor
and the context are shut down, and ``main()`` returns normally (``sys.exit(code)``; never
``os._exit``).

rclpy's own signal handlers are off (``SignalHandlerOptions.NO``): they shut the context down
from the signal handler while other threads are in ``rcl_wait``, ``take`` or ``publish``, which
is what crashed ``sim_bridge`` at shutdown (SIGSEGV). Here the handler only records the stop
and wakes the executor; nothing is shut down under a thread that still uses it.

Exit codes (the one convention of every node, also in the README):

- ``0`` (:data:`EXIT_OK`): a clean stop: SIGINT or SIGTERM (at any moment, also during
  start-up), or the node's own work finished (``sim_bridge``'s ``duration``, the
  demonstrator's last demonstration);
- ``1`` (:data:`EXIT_ERROR`): an unexpected error (its traceback is printed);
- ``2`` (:data:`EXIT_CONFIG`): a bad parameter, configuration or ROS argument; one readable
  line on stderr, ``<node>: invalid configuration: <what>``;
- ``3`` (:data:`EXIT_FAILED`): the node's own work finished and reported failure
  (``teleop_demonstrator``: a demonstration did not achieve the task).

A signal that arrives while Python is still importing the node's modules is held too
(:mod:`lfd_ros.nodes` installs a recording handler first thing in a node process), so only a
signal within the interpreter's own start-up, before any project code runs, ends a node with
the default disposition.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

import lfd_ros.nodes as _nodes_package
from lfd_ros.errors import LfdError
from lfd_ros.nodes import heartbeat, params

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_CONFIG = 2
EXIT_FAILED = 3

#: exceptions of a node's constructor that mean a bad parameter or configuration (exit 2)
CONFIG_ERRORS: tuple[type[BaseException], ...] = (ParameterException, ValueError, LfdError)

N = TypeVar('N', bound=Node)


class StopRequest:
    """The stop of a node process: set once (by a signal, the loop's end or an error).

    ``is_set()`` and ``wait()`` as :class:`threading.Event` (a node may keep it as its
    ``stopping`` event); ``reason`` names what stopped it (``'SIGINT'``, ``'SIGTERM'``, ...).
    A plain flag, no lock: a signal handler sets it, and the main thread may be anywhere then
    (an :class:`threading.Event` set from a handler deadlocks when the handler interrupts the
    main thread inside that Event's own lock).
    """

    def __init__(self) -> None:
        self._flag = False
        self.reason = ''
        self.error: BaseException | None = None
        self._wake: list[Callable[[], None]] = []

    def is_set(self) -> bool:
        return self._flag

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until set (polled every 20 ms) or ``timeout`` s; whether it is set."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._flag and (deadline is None or time.monotonic() < deadline):
            time.sleep(0.02)
        return self._flag

    def request(self, reason: str) -> None:
        """Set it and wake whoever waits on ROS (e.g. an executor); only the first request
        counts (a second signal during the shutdown must not touch a destroyed executor)."""
        if self._flag:
            return
        self.reason = reason
        self._flag = True
        for wake in list(self._wake):
            with contextlib.suppress(Exception):  # the waiter polls the flag anyway
                wake()

    def on_request(self, wake: Callable[[], None]) -> None:
        """Call ``wake()`` when the stop is requested (e.g. ``executor.wake``: thread-safe)."""
        self._wake.append(wake)
        if self._flag:
            wake()

    def install_signal_handlers(self) -> None:
        """SIGINT/SIGTERM request the stop (Python runs the handler in the main thread between
        bytecodes); a signal already received during the imports counts."""
        def on_signal(signum: int, _frame: object) -> None:
            self.request(signal.Signals(signum).name)

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, on_signal)
        for name in _nodes_package.early_stop_signals():
            self.request(name)


def in_flight(executor: Executor) -> int:
    """How many of the executor's callbacks (tasks) have not finished (rclpy Jazzy keeps each
    dispatched callback as a task in ``_tasks`` until it is done)."""
    lock = getattr(executor, '_tasks_lock', None)
    tasks = getattr(executor, '_tasks', [])
    if lock is None:
        return 0
    with lock:
        return sum(1 for task, _entity, _node in tasks if not task.done())


class Spinner(threading.Thread):
    """Spins ``executor`` until ``stop`` is requested, then until its callbacks in flight are
    done (at most ``drain_timeout`` s: an action being aborted still answers its client).

    An exception out of a callback requests the stop with that error (exit 1).
    """

    def __init__(self, executor: Executor, stop: StopRequest, *, period: float = 0.1,
                 drain_timeout: float = 5.0) -> None:
        super().__init__(name='ros-spinner', daemon=True)
        self.executor = executor
        self.stop = stop
        self.period = period
        self.drain_timeout = drain_timeout
        self.drained = True
        stop.on_request(executor.wake)

    def run(self) -> None:
        try:
            while not self.stop.is_set():
                self.executor.spin_once(timeout_sec=self.period)
            deadline = time.monotonic() + self.drain_timeout
            while in_flight(self.executor) and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.05)
            self.drained = not in_flight(self.executor)
        except BaseException as err:  # noqa: BLE001 - handed to the main thread (exit 1)
            self.stop.error = self.stop.error or err
            self.stop.request('an error in a callback')


def freeze_heap() -> None:
    """Move every object alive now (the modules, the robot model, the node) to the garbage
    collector's permanent generation (:func:`gc.freeze`), once the node is built.

    A full (generation 2) collection traverses every tracked object: in a built node that is
    ~65 000 of them and took 24.6 ms (the teleop device node, measured), long enough to delay a
    teleop command by 50-75 ms on a loaded machine. Frozen, a full collection only traverses
    what was allocated since; what the node allocates later is collected as before.
    """
    gc.collect()
    gc.freeze()


def main_thread(loop: Callable[[], int | None] | None, stop: StopRequest) -> int:
    """The main thread's work while the spinner spins: the node's ``loop()`` (its return value
    is the exit code, None: 0), else waiting for ``stop``; an exception is printed and gives
    exit 1 (the same orderly stop follows)."""
    try:
        if loop is not None:
            return (loop() or EXIT_OK) if not stop.is_set() else EXIT_OK
        while not stop.is_set():
            time.sleep(0.05)     # a signal interrupts it; the handler sets the flag
    except Exception:  # noqa: BLE001 - reported, then the same orderly stop (exit 1)
        traceback.print_exc()
        return EXIT_ERROR
    return EXIT_OK


def make_executor(threads: int) -> Executor:
    """A single-threaded executor (``threads`` 1) or a multi-threaded one."""
    return SingleThreadedExecutor() if threads <= 1 else MultiThreadedExecutor(threads)


class NodeRuntime(Generic[N]):
    """One node process's life (see the module doc); :func:`run` is the usual entry."""

    def __init__(self, factory: Callable[[], N], name: str, *, threads: int = 1,
                 loop: Callable[[N, StopRequest], int | None] | None = None,
                 on_start: Callable[[N, StopRequest], None] | None = None,
                 on_stop: Callable[[N, str], None] | None = None,
                 helper_nodes: Callable[[N], Iterable[Node]] | None = None,
                 drain_timeout: float = 5.0) -> None:
        self.factory = factory
        self.on_start = on_start
        self.name = name
        self.threads = threads
        self.loop = loop
        self.on_stop = on_stop
        self.helper_nodes = helper_nodes
        self.drain_timeout = drain_timeout
        self.stop = StopRequest()

    def run(self, args: list[str] | None = None) -> int:
        self.stop.install_signal_handlers()
        if self.stop.is_set():
            return EXIT_OK          # stopped during the imports: nothing ran yet
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as err:  # noqa: BLE001 - rcl's parse error of --ros-args
            print(f'{self.name}: invalid configuration: ROS arguments: {err}', file=sys.stderr)
            return EXIT_CONFIG
        try:
            return self._run_initialized()
        finally:
            rclpy.try_shutdown()

    def _run_initialized(self) -> int:
        if self.stop.is_set():
            return EXIT_OK
        try:
            node = self.factory()
        except CONFIG_ERRORS as err:
            line = ' '.join(str(err).split())
            print(f'{self.name}: invalid configuration: {line}', file=sys.stderr)
            return EXIT_CONFIG
        unknown = params.undeclared_overrides(node)
        if unknown:
            node.get_logger().warning(f'ignoring values of parameters it does not have: {unknown}')
        # the node's DDS heartbeat: the monitor sees it die within a lease (nodes/heartbeat.py)
        heartbeat_pub = heartbeat.announce(node)
        if self.on_start is not None:
            self.on_start(node, self.stop)
        executor = make_executor(self.threads)
        freeze_heap()
        executor.add_node(node)
        spinner = Spinner(executor, self.stop, drain_timeout=self.drain_timeout)
        spinner.start()
        loop = self.loop
        code = main_thread(None if loop is None else lambda: loop(node, self.stop), self.stop)
        self.stop.request(self.stop.reason or 'finished')
        return self._stop(node, executor, spinner, code, heartbeat_pub)

    def _stop(self, node: N, executor: Executor, spinner: Spinner, code: int,
              heartbeat_pub: Publisher) -> int:
        spinner.join(self.drain_timeout + 5.0)
        if spinner.is_alive():
            print(f'{self.name}: a callback did not finish within {self.drain_timeout + 5:g} s '
                  'of the stop; leaving without destroying the node', file=sys.stderr)
            return EXIT_ERROR
        if not spinner.drained:
            node.get_logger().warning('stopping with callbacks still in flight')
        if self.stop.error is not None:
            traceback.print_exception(self.stop.error)
            code = EXIT_ERROR
        if self.on_stop is not None:
            try:
                self.on_stop(node, self.stop.reason)
            except Exception:  # noqa: BLE001 - the nodes are still destroyed in order
                traceback.print_exc()
                code = EXIT_ERROR
        helpers = list(self.helper_nodes(node)) if self.helper_nodes is not None else []
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0)
        pool = getattr(executor, '_executor', None)     # MultiThreadedExecutor's threads
        if pool is not None:
            pool.shutdown(wait=True)
        for helper in helpers:
            helper.destroy_node()
        node.destroy_publisher(heartbeat_pub)
        node.destroy_node()
        return code


@dataclass(frozen=True)
class Component(Generic[N]):
    """How a node runs: the arguments of :func:`run` without the command line, so that the
    same node runs alone (:meth:`run`, its ``main()``) or composed with others in one process
    (:mod:`lfd_ros.nodes.container`). ``factory(**node_kwargs)`` builds the node (a container
    passes ``cli_args``: the node's own ``--ros-args``)."""

    factory: Callable[..., N]
    name: str
    threads: int = 1
    loop: Callable[[N, StopRequest], int | None] | None = None
    on_start: Callable[[N, StopRequest], None] | None = None
    on_stop: Callable[[N, str], None] | None = None
    helper_nodes: Callable[[N], Iterable[Node]] | None = None
    drain_timeout: float = 5.0

    def main(self, args: list[str] | None = None) -> None:
        """A node module's ``main()`` (its console script): :meth:`run`, then exit with its
        code."""
        sys.exit(self.run(args))

    def run(self, args: list[str] | None = None) -> int:
        """Run it alone until SIGINT/SIGTERM; the exit code (:func:`run`)."""
        return run(self.factory, self.name, args, threads=self.threads, loop=self.loop,
                   on_start=self.on_start, on_stop=self.on_stop,
                   helper_nodes=self.helper_nodes, drain_timeout=self.drain_timeout)


def run(factory: Callable[[], N], name: str, args: list[str] | None = None, *,
        threads: int = 1, loop: Callable[[N, StopRequest], int | None] | None = None,
        on_start: Callable[[N, StopRequest], None] | None = None,
        on_stop: Callable[[N, str], None] | None = None,
        helper_nodes: Callable[[N], Iterable[Node]] | None = None,
        drain_timeout: float = 5.0) -> int:
    """Run the node ``factory()`` builds until SIGINT/SIGTERM (or its ``loop`` returns); the
    exit code (module doc). ``main()`` does ``sys.exit(run(...))``.

    ``threads``: 1 a single-threaded executor, more a multi-threaded one. ``loop(node, stop)``
    runs in the main thread while the executor spins in another and must return soon after
    ``stop.is_set()``; its return value is the exit code (None: 0). ``on_start(node, stop)``
    runs before the executor starts (e.g. to give the node the stop request).
    ``on_stop(node, reason)`` runs after the executor stopped, before the nodes are destroyed.
    ``helper_nodes(node)``: the node's other nodes (not in the executor), destroyed with it.
    """
    runtime = NodeRuntime(factory, name, threads=threads, loop=loop, on_start=on_start,
                          on_stop=on_stop,
                          helper_nodes=helper_nodes, drain_timeout=drain_timeout)
    return runtime.run(args)
