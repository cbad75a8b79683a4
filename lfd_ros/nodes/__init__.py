"""lfd_ros.nodes: the ROS 2 nodes; each ``main()`` runs through :mod:`lfd_ros.nodes.runtime`.

In a node process (``python -m lfd_ros.nodes.<node>`` or its console script) this package is
imported before the node's heavy modules (rclpy, MuJoCo, ...), so it holds SIGINT/SIGTERM from
here on: a stop during those imports ends the process at once with exit 0 (nothing runs yet)
instead of a ``KeyboardInterrupt`` traceback. In any other process it does nothing.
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
    """Whether this process is starting one of :data:`NODE_MODULES` as its program."""
    module = _module_run_as_main()
    if module is not None:
        return module in {f'{__name__}.{m}' for m in NODE_MODULES}
    return os.path.basename(sys.argv[0] if sys.argv else '') in set(NODE_MODULES.values())


def early_stop_signals() -> list[str]:
    """The stop signals received during the imports (the runtime then takes them over)."""
    return list(_early)


def _hold(signum: int, _frame: object) -> None:
    """A stop while the node's modules are imported: nothing is running yet, leave (exit 0)."""
    _early.append(signal.Signals(signum).name)
    raise SystemExit(0)


if is_node_process():
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, _hold)
