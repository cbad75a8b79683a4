"""lfd_ros.nodes: the ROS 2 nodes; each ``main()`` runs through :mod:`lfd_ros.nodes.runtime`.

In a node process (``python -m lfd_ros.nodes.<node>`` or its console script) this package is
imported before the node's heavy modules (rclpy, MuJoCo, ...), so it holds SIGINT/SIGTERM from
here on: a stop during those imports is recorded, and the runtime then leaves at once with
exit 0 (nothing ran yet) instead of a ``KeyboardInterrupt`` traceback. A process started with
SIGINT/SIGTERM blocked (:func:`lfd_ros.launcher.popen` does so for node commands) keeps a signal
sent during the interpreter's own start-up pending until this package unblocks it, so it is
honoured too.
In any other process it does nothing.
"""

from __future__ import annotations

import os
import signal
import sys

#: the node modules (and their console scripts) whose ``main()`` is the runtime's
NODE_MODULES = {'feature_scorer': 'feature_scorer', 'monitor': 'lfd_monitor',
                'recorder': 'recorder', 'segmenter': 'segmenter', 'sim_bridge': 'sim_bridge',
                'skill_server': 'skill_server', 'teleop_demonstrator': 'teleop_demonstrator',
                'teleop_device': 'lfd_teleop_device'}
#: every module (and console script) run as a node process: the nodes, and the container that
#: runs several of them in one process (:mod:`lfd_ros.nodes.container`)
PROCESS_MODULES = {**NODE_MODULES, 'container': 'lfd_container'}

_early: list[str] = []


def _module_run_as_main() -> str | None:
    """The ``-m`` module of this process while Python is still locating it (``sys.argv[0]`` is
    ``'-m'`` then, as the Python docs state), else None."""
    if sys.argv[:1] != ['-m']:
        return None
    argv = list(getattr(sys, 'orig_argv', []))
    for i, arg in enumerate(argv[1:], 1):
        if arg == '-m' and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith('-m') and len(arg) > 2:
            return arg[2:]
    return None


def is_node_process() -> bool:
    """Whether this process is starting one of :data:`PROCESS_MODULES` as its program."""
    module = _module_run_as_main()
    if module is not None:
        return module in {f'{__name__}.{m}' for m in PROCESS_MODULES}
    return os.path.basename(sys.argv[0] if sys.argv else '') in set(PROCESS_MODULES.values())


def early_stop_signals() -> list[str]:
    """The stop signals received during the imports (the runtime then takes them over)."""
    return list(_early)


def _hold(signum: int, _frame: object) -> None:
    """A stop while the node's modules are imported: recorded for the runtime, which then
    leaves at once (exit 0). Never raised here: an exception in the middle of an extension
    module's import (rclpy's) comes out as an ImportError traceback."""
    _early.append(signal.Signals(signum).name)


def is_node_command(argv: list[str] | tuple[str, ...]) -> bool:
    """Whether ``argv`` starts one of :data:`PROCESS_MODULES` (``python -m lfd_ros.nodes.X`` or its
    console script): a process that takes over SIGINT/SIGTERM when :data:`STOP_SIGNALS` are
    blocked at its start (:func:`lfd_ros.launcher.popen`)."""
    argv = list(argv)
    if len(argv) >= 3 and argv[1] == '-m':
        return argv[2] in {f'{__name__}.{m}' for m in PROCESS_MODULES}
    return bool(argv) and os.path.basename(argv[0]) in set(PROCESS_MODULES.values())


#: the signals that stop a node
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

if is_node_process():
    for _sig in STOP_SIGNALS:
        signal.signal(_sig, _hold)
    # a launcher may start the process with the stop signals blocked (pending until now, also
    # across the interpreter's own start-up and the ROS wheels' re-exec): from here on they are
    # this package's, then the runtime's
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
