"""The real lfd_ros graph under node faults (issue 14, item 3): a harness for
``test/nodes/test_faults.py`` and ``benchmarks/bench_faults.py``.

:class:`FaultGraph` launches ``launch/graph.launch.yaml`` as users do (``lfd launch``: every node
``respawn``), on this session's DDS domain, with a skill library and a bag root of its own, and
watches the graph from a client node of its own context:

- every node's DDS heartbeat (``/lfd/heartbeat/<node>``, liveliness events, as the monitor
  watches them) and the monitor's ``/lfd/graph_status``;
- the arm's joint positions and the sim time (``/joint_states``, a depth-1 subscription: the
  latest sample only), the trajectory outcomes of sim_bridge and the recorder's status.

:meth:`kill` sends SIGKILL to a node's current process (its pid from the launcher's output);
:meth:`recovered` says when the graph was healthy again after it: the node's heartbeat lost and
back (a new process), every heartbeat alive, and a graph status with every node ok received
after that. Nothing here sleeps to wait: every wait polls a condition against a deadline.
"""

from __future__ import annotations

import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT / 'test' / 'nodes'))
sys.path.insert(0, str(ROOT / 'test' / 'core' / 'skills'))

from lfd_ros import topics  # noqa: E402
from lfd_ros.client import ClientTimeoutError, call, latched_qos, wait_for  # noqa: E402

#: every node of launch/graph.launch.yaml
NODES = ('sim_bridge', 'recorder', 'segmenter', 'feature_scorer', 'skill_server', 'lfd_monitor')
#: the nodes the monitor reports (its expected_nodes in the launch file)
REPORTED = tuple(n for n in NODES if n != 'lfd_monitor')
HEALTHY_S = 5.0         # issue 14's target: healthy again within 5 s of a SIGKILL
LOST_S = 1.0            # and at most 1 s of a recording lost

T = TypeVar('T')


@dataclass(frozen=True)
class Recovery:
    """How the graph came back after one SIGKILL (monotonic seconds after the kill)."""

    node: str
    lost: float             # the test saw the node's heartbeat run out
    reported: float | None  # the monitor reported the node in error (None: not seen)
    back: float             # the new process's heartbeat alive
    healthy: float          # every heartbeat alive and the monitor's status all ok


def snapshot_library(path: Path) -> tuple[str, list[tuple[str, ...]]]:
    """``PRAGMA integrity_check`` and every row's identity of the skill store (name, checksum
    of each task and skill), read-only."""
    con = sqlite3.connect(f'file:{path}?mode=ro', uri=True, timeout=10.0)
    try:
        check = con.execute('PRAGMA integrity_check').fetchone()[0]
        rows = [('task', *r) for r in con.execute(
            'SELECT name, checksum FROM tasks ORDER BY name')]
        rows += [('skill', *r) for r in con.execute(
            'SELECT name, task, idx, checksum FROM skills ORDER BY name')]
    finally:
        con.close()
    return str(check), [tuple(map(str, r)) for r in rows]


class FaultGraph:
    """The launched graph and a client that watches it (module docstring)."""

    def __init__(self, tmp: Path, library: Path, *, arm: list[str]) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.tmp = tmp
        self.library = library
        self.bag_root = tmp / 'bags'
        self.arm = list(arm)
        self.out = tmp / 'launch.out'
        self.proc = subprocess.Popen(  # noqa: S603
            [sys.executable, '-m', 'lfd_ros.cli', 'launch', 'launch/graph.launch.yaml',
             f'library:={library}', f'bag_root:={self.bag_root}', '--log-dir',
             str(tmp / 'logs')],
            stdout=self.out.open('w'), stderr=subprocess.STDOUT, cwd=ROOT)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('test_faults_client', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.alive: dict[str, bool] = {}
        self.events: list[tuple[float, str, bool]] = []       # (t, node, alive)
        self.statuses: list[tuple[float, dict[str, str]]] = []  # (t, node -> state)
        self.q: np.ndarray | None = None        # the arm's latest joint positions
        self.q_stamp = 0.0                      # its sim time
        self.q_received = 0.0                   # monotonic time it was taken
        self.samples: list[tuple[float, np.ndarray]] | None = None  # recorded while a list
        self.outcomes: list[tuple[float, Any]] = []
        self.recorder: Any = None
        self.feedback: list[tuple[float, Any]] = []
        self._subscribe()

    # ---------------------------------------------------------------- watching
    def _subscribe(self) -> None:
        from lfd_msgs.action import ExecuteTask
        from lfd_msgs.msg import GraphStatus, RecorderStatus, TrajectoryOutcome
        from lfd_msgs.srv import ListSkills, StartRecording, StopRecording
        from rclpy.action import ActionClient
        from rclpy.event_handler import SubscriptionEventCallbacks
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Empty

        from lfd_ros.nodes import heartbeat
        n = self.node
        for name in NODES:
            def changed(event: Any, name: str = name) -> None:
                alive = event.alive_count > 0
                if self.alive.get(name) != alive:
                    self.alive[name] = alive
                    self.events.append((time.monotonic(), name, alive))
            n.create_subscription(Empty, topics.heartbeat(name), lambda _m: None, heartbeat.QOS,
                                  event_callbacks=SubscriptionEventCallbacks(liveliness=changed))
        n.create_subscription(GraphStatus, topics.GRAPH_STATUS, lambda m: self.statuses.append(
            (time.monotonic(), {s.node: s.state for s in m.nodes})), latched_qos(5))
        n.create_subscription(JointState, topics.JOINT_STATES, self._joints, 1)
        n.create_subscription(TrajectoryOutcome, '/lfd/joint_trajectory/outcome',
                              lambda m: self.outcomes.append((time.monotonic(), m)), 10)
        n.create_subscription(RecorderStatus, topics.RECORDER_STATUS,
                              lambda m: setattr(self, 'recorder', m), 1)
        self.start_cli = n.create_client(StartRecording, topics.RECORDER_START)
        self.stop_cli = n.create_client(StopRecording, topics.RECORDER_STOP)
        self.list_cli = n.create_client(ListSkills, topics.LIST_SKILLS)
        self.action = ActionClient(n, ExecuteTask, topics.EXECUTE_TASK)

    def _joints(self, msg: Any) -> None:
        pos = dict(zip(msg.name, msg.position, strict=False))
        if not all(j in pos for j in self.arm):
            return
        now = time.monotonic()
        self.q = np.array([pos[j] for j in self.arm])
        self.q_stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.q_received = now
        if self.samples is not None:
            self.samples.append((now, self.q))

    def spin(self) -> None:
        self.executor.spin_once(timeout_sec=0.02)

    def wait(self, predicate: Callable[[], T], timeout: float, what: str) -> T:
        """Poll ``predicate`` (spinning the client) until truthy; ClientTimeoutError after
        ``timeout`` s, with the launcher's output when the launcher itself has exited."""
        try:
            return wait_for(predicate, timeout, spinner=self.executor, what=what)
        except ClientTimeoutError:
            if self.proc.poll() is not None:
                msg = f'the launcher exited ({self.proc.returncode}): {self.out.read_text()}'
                raise AssertionError(msg) from None
            raise

    def all_ok(self, status: dict[str, str]) -> bool:
        return all(status.get(n) == 'ok' for n in REPORTED)

    def healthy(self) -> bool:
        """Every heartbeat alive and the latest graph status all ok."""
        return (all(self.alive.get(n) for n in NODES) and bool(self.statuses)
                and self.all_ok(self.statuses[-1][1]))

    def pid(self, name: str) -> int:
        """The node's current process id (the launcher's latest start line)."""
        found = re.findall(rf'(?:started|restarted) {name} \(pid (\d+)\)', self.out.read_text())
        if not found:
            msg = f'the launcher has not started {name}: {self.out.read_text()}'
            raise AssertionError(msg)
        return int(found[-1])

    # ---------------------------------------------------------------- faults
    def kill(self, name: str) -> float:
        """SIGKILL the node's process; the monotonic time of the kill."""
        pid = self.pid(name)
        t = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        return t

    def recovered(self, name: str, killed: float) -> Recovery | None:
        """How the graph came back after ``name`` was killed at ``killed`` (None: not yet).

        Healthy: the node's heartbeat lost and back, every heartbeat alive, and a graph status
        with every node ok received after the monitor reported the death (after the new
        monitor's heartbeat, when the monitor itself was killed)."""
        lost = next((t for t, n, a in self.events if t >= killed and n == name and not a), None)
        if lost is None:
            return None
        back = next((t for t, n, a in self.events if t > lost and n == name and a), None)
        if back is None or not all(self.alive.get(n) for n in NODES):
            return None
        reported = next((t for t, s in self.statuses if t >= killed and s.get(name) == 'error'),
                        None)
        if name == 'lfd_monitor':
            floor = back
        elif reported is None:
            return None         # the monitor has not reported the death (yet)
        else:
            floor = max(lost, reported)
        ok = next((t for t, s in self.statuses if t >= floor and self.all_ok(s)), None)
        if ok is None:
            return None
        return Recovery(name, lost - killed, None if reported is None else reported - killed,
                        back - killed, max(ok, back) - killed)

    def wait_recovered(self, name: str, killed: float, timeout: float = 60.0) -> Recovery:
        return self.wait(lambda: self.recovered(name, killed), timeout,
                         what=f'the graph healthy again after killing {name}')

    # ---------------------------------------------------------------- clients
    def call(self, client: Any, request: Any, *, timeout: float = 10.0,
             tries: int = 6) -> Any:
        """Call a service, again when no answer comes: a killed server lingers in discovery,
        and a request sent before the new one matched is lost (a request that arrived is
        answered)."""
        for attempt in range(tries):
            try:
                return call(self.node, client, request, timeout, spinner=self.executor)
            except ClientTimeoutError:
                if attempt == tries - 1:
                    raise
        raise AssertionError('unreachable')

    def list_skills(self) -> list[tuple[str, tuple[str, ...]]]:
        from lfd_msgs.srv import ListSkills
        res = self.call(self.list_cli, ListSkills.Request())
        assert res.success, res.message
        return sorted((t.name, tuple(s.name for s in t.skills)) for t in res.tasks)

    def start_recording(self, demo_id: str) -> Path:
        from lfd_msgs.srv import StartRecording
        res = self.call(self.start_cli, StartRecording.Request(task='faults', demo_id=demo_id))
        assert res.success, res.message
        return Path(res.bag_path)

    def stop_recording(self) -> Any:
        from lfd_msgs.srv import StopRecording
        return self.call(self.stop_cli, StopRecording.Request())

    def recording(self, bag: Path, more_than: int = 0) -> bool:
        """The recorder's status: recording ``bag`` with more than ``more_than`` messages."""
        s = self.recorder
        return bool(s is not None and s.recording and Path(s.bag_path) == bag
                    and s.messages > more_than)

    def execute(self, goal: Any) -> tuple[Any, Any]:
        """Send an ExecuteTask goal (accepted); its handle and result future."""
        from lfd_ros.client import send_goal
        self.feedback = []
        handle = send_goal(self.node, self.action, goal, spinner=self.executor,
                           accept_timeout=30.0,
                           feedback=lambda m: self.feedback.append((time.monotonic(),
                                                                    m.feedback)))
        assert handle.accepted
        return handle, handle.get_result_async()

    def fresh_q(self, after: float, timeout: float = 10.0) -> tuple[float, np.ndarray]:
        """The first arm sample taken after monotonic time ``after``: (its sim time, q)."""
        self.wait(lambda: self.q is not None and self.q_received > after, timeout,
                  what='a joint state')
        assert self.q is not None
        return self.q_stamp, self.q

    def close(self) -> int:
        """Stop the graph (SIGINT to the launcher) and the client; the launcher's exit code."""
        try:
            self.executor.shutdown(timeout_sec=0)
            self.node.destroy_node()
        finally:
            import rclpy
            rclpy.try_shutdown(context=self.context)
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                self.proc.wait(30)
        return int(self.proc.returncode)
