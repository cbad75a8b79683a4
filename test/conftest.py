"""Shared test set-up: an isolated DDS domain per test session, and node-process fixtures.

Every test session picks its own ``ROS_DOMAIN_ID`` (from its process id) and keeps discovery on
this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``); child processes inherit the
environment. Integration tests start real nodes with :func:`start_node` and wait for them with
deadlines (:func:`wait_for`), never with bare sleeps.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))  # Fast DDS allows 0..232
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MUJOCO_GL', 'egl')
os.environ.setdefault('PYTHONUNBUFFERED', '1')


def wait_for(predicate: Callable[[], object], timeout: float, *, step: Callable[[], None]
             | None = None, what: str = 'condition') -> object:
    """Poll ``predicate`` until it returns a truthy value or ``timeout`` seconds pass.

    ``step`` runs between polls (for example ``lambda: rclpy.spin_once(node, timeout_sec=0.05)``);
    without it, the poll sleeps 20 ms. Raises ``TimeoutError`` naming ``what``.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout:.1f} s waiting for {what}'
            raise TimeoutError(msg)
        if step is not None:
            step()
        else:
            time.sleep(0.02)


class NodeProcess:
    """A node running in its own process, with its output in a log file."""

    def __init__(self, args: list[str], log: Path, env: dict[str, str] | None = None) -> None:
        self.args = args
        self.log_path = log
        self._log = log.open('w')
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env or dict(os.environ), cwd=ROOT)

    def output(self) -> str:
        if not self._log.closed:               # stop() closes it; the file stays readable
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` and wait; kill after ``timeout``. Returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return int(self.proc.returncode)


@pytest.fixture
def start_node(tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Start ``python -m <module> [args]`` (a node) in its own process; stopped at teardown."""
    started: list[NodeProcess] = []

    def _start(module: str, *args: str, env: dict[str, str] | None = None) -> NodeProcess:
        name = module.rsplit('.', 1)[-1]
        proc = NodeProcess([sys.executable, '-m', module, *args],
                           tmp_path / f'{name}-{len(started)}.log', env=env)
        started.append(proc)
        return proc

    yield _start
    for proc in started:
        proc.stop()


@pytest.fixture
def ros_node() -> Iterator[object]:
    """An rclpy node in the test process (default context), destroyed at teardown.

    Spin it with ``rclpy.spin_once(node, timeout_sec=...)`` inside :func:`wait_for`.
    """
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node(f'test_client_{os.getpid()}')
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def jvrc1_dir() -> Path | None:
    """The JVRC1 model directory when it exists (``JVRC1_DIR`` or ../shared), else None."""
    env = os.environ.get('JVRC1_DIR')
    for cand in ([Path(env)] if env else []) + [ROOT.parent / 'shared' / 'robots'
                                                 / 'jvrc_mj_description']:
        if (cand / 'xml').is_dir() or any(cand.glob('**/*.xml')):
            return cand
    return None


needs_jvrc1 = pytest.mark.skipif(jvrc1_dir() is None,
                                 reason='JVRC1 model not found (set JVRC1_DIR or ../shared)')
