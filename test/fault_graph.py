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
import threading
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
from lfd_ros.nodes.segmenter_live import stamp_s  # noqa: E402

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


def load_factor() -> float:
    """How many times slower than an idle machine a process runs now: the 1-minute load
    average per core, at least 1."""
    return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))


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


class _Sleeper:
    """The ``spinner`` of :mod:`lfd_ros.client` waits here: the client's executor spins in
    its own thread (:class:`FaultGraph`), so a wait only sleeps between polls."""

    @staticmethod
    def spin_once(timeout_sec: float) -> None:
        time.sleep(min(timeout_sec, 0.01))


_SLEEP = _Sleeper()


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
        self.raw_node = Node('test_faults_samples', context=self.context)
        self.alive: dict[str, bool] = {}
        self.events: list[tuple[float, str, bool]] = []       # (t, node, alive)
        self.statuses: list[tuple[float, dict[str, str]]] = []  # (t, node -> state)
        self._q_raw: bytes | None = None        # the latest joint state, serialized
        self.q_stamp = 0.0                      # its sim time
        self.q_received = 0.0                   # monotonic time it was taken
        # (monotonic time, sim time, serialized joint state) of each sample taken, recorded
        # while a list (:meth:`arm_samples` decodes them)
        self.samples: list[tuple[float, float, bytes]] | None = None
        self.outcomes: list[tuple[float, Any]] = []
        self.recorder: Any = None
        self.feedback: list[tuple[float, Any]] = []
        self.kills: list[tuple[float, str]] = []
        self.down_at_kill: dict[float, bool] = {}   # kill time -> its heartbeat was not alive
        self._subscribe()
        # the client's callbacks run in a thread of their own, all the time: a wait of the
        # test (polling a condition, taking the samples, reading a bag) never holds them up,
        # and each spin serves every ready callback, not one per poll of the test
        self._spinning = True
        self._spin_thread = threading.Thread(target=self._spin, name='fault_graph_spin',
                                             daemon=True)
        self._spin_thread.start()

    # ---------------------------------------------------------------- watching
    def _subscribe(self) -> None:
        from rclpy.action import ActionClient
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Empty

        from lfd_msgs.action import ExecuteTask
        from lfd_msgs.msg import GraphStatus, RecorderStatus, TrajectoryOutcome
        from lfd_msgs.srv import ListSkills, StartRecording, StopRecording

        from lfd_ros.nodes import heartbeat
        n = self.node
        for name in NODES:
            def changed(event: Any, name: str = name) -> None:
                alive = event.alive_count > 0
                now = time.monotonic()
                if alive and self.alive.get(name) and event.not_alive_count_change > 0:
                    # one event for a writer lost and a new one alive (this client starved
                    # through a kill and a respawn): the loss, then the new writer
                    self.events.append((now, name, False))
                    self.events.append((now, name, True))
                if self.alive.get(name) != alive:
                    self.alive[name] = alive
                    self.events.append((now, name, alive))
            n.create_subscription(Empty, topics.heartbeat(name), lambda _m: None, heartbeat.QOS,
                                  event_callbacks=SubscriptionEventCallbacks(liveliness=changed))
        n.create_subscription(GraphStatus, topics.GRAPH_STATUS, lambda m: self.statuses.append(
            (time.monotonic(), {s.node: s.state for s in m.nodes})), latched_qos(5))
        # the arm's joint states (500 Hz): on a node no executor spins, taken serialized in
        # bulk by each wait (:meth:`take_samples`), every one of them kept for the
        # measurements of the held arm: a callback for each would cost this client more CPU
        # than it gets on a loaded machine (at nice 19 beside CPU-bound processes) and delay
        # every other callback, and a depth-1 subscription would keep only a few samples
        self.sample_sub = self.raw_node.create_subscription(
            JointState, topics.JOINT_STATES, lambda _m: None,
            QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self._joint_state_type = JointState
        n.create_subscription(TrajectoryOutcome, '/lfd/joint_trajectory/outcome',
                              lambda m: self.outcomes.append((time.monotonic(), m)), 10)
        n.create_subscription(RecorderStatus, topics.RECORDER_STATUS,
                              lambda m: setattr(self, 'recorder', m), 1)
        self._clients: dict[str, Any] = {}
        self._types = {topics.RECORDER_START: StartRecording, topics.RECORDER_STOP: StopRecording,
                       topics.LIST_SKILLS: ListSkills}
        self.action = ActionClient(n, ExecuteTask, topics.EXECUTE_TASK)

    def take_samples(self) -> None:
        """Take every pending joint state: the latest one is :attr:`q` (taken now), each one
        is kept in :attr:`samples` while it is a list. Nothing is deserialized here (150 us a
        sample on the loaded 2-core machine: 500 samples a second were more CPU than this
        client at nice 19 got beside CPU-bound processes, and it fell minutes behind); the
        sim time is read from the serialized header
        (:func:`lfd_ros.nodes.segmenter_live.stamp_s`)."""
        sub = self.sample_sub
        pending = []
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                break
            pending.append(taken[0])
        if not pending:
            return
        now = time.monotonic()
        if self.samples is not None:
            self.samples.extend((now, stamp_s(raw), raw) for raw in pending)
        self._q_raw, self.q_stamp, self.q_received = pending[-1], stamp_s(pending[-1]), now

    @property
    def q(self) -> np.ndarray | None:
        """The arm's joint positions in the latest joint state (None: none yet)."""
        return None if self._q_raw is None else self.arm_q(self._q_raw)

    def arm_q(self, raw: bytes) -> np.ndarray | None:
        """The arm's joint positions in a serialized joint state (None: not all of them)."""
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(raw, self._joint_state_type)
        pos = dict(zip(msg.name, msg.position, strict=False))
        if not all(j in pos for j in self.arm):
            return None
        return np.array([pos[j] for j in self.arm])

    def arm_samples(self, samples: list[tuple[float, float, bytes]]
                    ) -> list[tuple[float, float, np.ndarray]]:
        """(monotonic time, sim time, q) of each sample holding the arm's joints."""
        out = []
        for t, stamp, raw in samples:
            q = self.arm_q(raw)
            if q is not None:
                out.append((t, stamp, q))
        return out

    def start_samples(self) -> None:
        """Keep the arm samples from now on (those pending are dropped)."""
        self.samples = None
        self.take_samples()
        self.samples = []

    def _spin(self) -> None:
        """The client's callbacks, until :meth:`close` (the spin thread)."""
        while self._spinning:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - the context shut down under it (close)
                if self._spinning:
                    raise

    def wait(self, predicate: Callable[[], T], timeout: float, what: str) -> T:
        """Poll ``predicate`` (spinning the client) until truthy; ClientTimeoutError after
        ``timeout`` s times :func:`load_factor` (a deadline for a quiet machine: on a loaded
        one every process of the graph runs that many times slower), with the launcher's
        output when the launcher itself has exited."""
        timeout *= load_factor()
        def taking() -> T:
            self.take_samples()
            return predicate()
        try:
            return wait_for(taking, timeout, what=what, step=0.01)
        except ClientTimeoutError:
            if self.proc.poll() is not None:
                msg = f'the launcher exited ({self.proc.returncode}): {self.out.read_text()}'
                raise AssertionError(msg) from None
            msg = f'timed out after {timeout:.1f} s waiting for {what}; {self.state()}'
            raise ClientTimeoutError(msg) from None

    def state(self) -> str:
        """What the client sees now (for a timeout's message): heartbeats, the latest arm
        sample's age, feedback, outcomes and the last liveliness events."""
        now = time.monotonic()
        fb = self.feedback[-1][1] if self.feedback else None
        last_fb = ('none' if fb is None else f'skill {fb.skill_index} progress '
                   f'{fb.progress:.2f} {now - self.feedback[-1][0]:.1f} s ago')
        events = ', '.join(f'{n} {"up" if a else "down"} {now - t:.1f} s ago'
                           for t, n, a in self.events[-6:])
        age = 'never' if self._q_raw is None else f'{now - self.q_received:.1f} s ago'
        return (f'alive {self.alive}; latest joint state {age} (sim {self.q_stamp:.2f}); '
                f'samples {None if self.samples is None else len(self.samples)}; feedback '
                f'{last_fb}; outcomes {len(self.outcomes)}; events: {events}; load '
                f'{os.getloadavg()[0]:.1f}')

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
        self.kills.append((t, name))
        self.down_at_kill[t] = not self.alive.get(name)
        return t

    def late_heartbeats(self) -> list[tuple[str, float]]:
        """Heartbeats lost without a kill (a process starved past its lease on a loaded
        machine): (node, seconds until it was back; inf: not back)."""
        out = []
        for i, (t, name, alive) in enumerate(self.events):
            if alive or any(n == name and k <= t <= k + 3.0 for k, n in self.kills):
                continue
            back = next((t2 for t2, n2, a2 in self.events[i + 1:] if n2 == name and a2),
                        float('inf'))
            out.append((name, back - t))
        return out

    def recovered(self, name: str, killed: float) -> Recovery | None:
        """How the graph came back after ``name`` was killed at ``killed`` (None: not yet).

        Healthy: the node's heartbeat lost and back, every heartbeat alive, and a graph status
        with every node ok received after the monitor reported the death (after the new
        monitor's heartbeat, when the monitor itself was killed)."""
        lost = next((t for t, n, a in self.events if t >= killed and n == name and not a), None)
        if lost is None and self.down_at_kill.get(killed):
            lost = killed       # killed while its heartbeat was late: no new loss to see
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
    def call(self, service: str, request: Any, *, timeout: float = 30.0) -> Any:
        """Call a service with this client's long-lived client of it. A killed server lingers
        in discovery (until its DDS lease runs out) and a request sent before the respawned
        server is discovered goes to the dead one alone: :func:`lfd_ros.client.call` re-sends
        it once the new server is in the graph. The recorder's start and stop are re-sent too
        (``resend=True``): a re-sent request goes only to a server the first one did not
        reach, and of two replies the earliest request's wins."""
        client = self._clients.get(service)
        if client is None:
            client = self._clients[service] = self.node.create_client(
                self._types[service], service)
        return call(self.node, client, request, timeout * load_factor(), spinner=_SLEEP,
                    resend=True)

    def list_skills(self) -> list[tuple[str, tuple[str, ...]]]:
        from lfd_msgs.srv import ListSkills
        res = self.call(topics.LIST_SKILLS, ListSkills.Request())
        assert res.success, res.message
        return sorted((t.name, tuple(s.name for s in t.skills)) for t in res.tasks)

    def start_recording(self, demo_id: str) -> Path:
        from lfd_msgs.srv import StartRecording
        res = self.call(topics.RECORDER_START, StartRecording.Request(task='faults',
                                                                       demo_id=demo_id))
        assert res.success, res.message
        return Path(res.bag_path)

    def stop_recording(self) -> Any:
        from lfd_msgs.srv import StopRecording
        return self.call(topics.RECORDER_STOP, StopRecording.Request())

    def recording(self, bag: Path, more_than: int = 0) -> bool:
        """The recorder's status: recording ``bag`` with more than ``more_than`` messages."""
        s = self.recorder
        return bool(s is not None and s.recording and Path(s.bag_path) == bag
                    and s.messages > more_than)

    def in_spin_thread(self, fn: Callable[[], T], what: str) -> T:
        """``fn()`` run by the client's spin thread (its result): rclpy's ActionClient files a
        request's sequence number after sending it, without a lock, so a send from another
        thread loses an answer that the spin thread takes first ("Ignoring unexpected goal
        response": seen on the loaded machine)."""
        task = self.executor.create_task(fn)
        self.wait(task.done, 30, what=what)
        return task.result()  # type: ignore[no-any-return]

    def execute(self, goal: Any) -> tuple[Any, Any]:
        """Send an ExecuteTask goal (accepted); its handle and result future. Sent once (an
        answer that came late would start a second execution), from the spin thread
        (:meth:`in_spin_thread`), with a deadline for a quiet machine times the load factor."""
        self.feedback = []

        def keep(msg: Any) -> None:
            self.feedback.append((time.monotonic(), msg.feedback))
        self.wait(self.action.server_is_ready, 30, what='the action server')
        future = self.in_spin_thread(
            lambda: self.action.send_goal_async(goal, feedback_callback=keep), 'the goal sent')
        handle = self.wait(lambda: future.done() and future.result(), 30,
                           what='the goal to be accepted')
        assert handle.accepted
        return handle, self.in_spin_thread(handle.get_result_async, 'the result requested')

    def fresh_q(self, after: float, timeout: float = 10.0) -> tuple[float, np.ndarray]:
        """The first arm sample taken after monotonic time ``after``: (its sim time, q)."""
        self.wait(lambda: self.q_received > after and self.q is not None, timeout,
                  what='a joint state')
        q = self.q
        assert q is not None
        return self.q_stamp, q

    def close(self) -> int:
        """Stop the graph (SIGINT to the launcher) and the client; the launcher's exit code."""
        self._spinning = False
        self._spin_thread.join(10)
        try:
            self.executor.shutdown(timeout_sec=0)
            self.node.destroy_node()
            self.raw_node.destroy_node()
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


# ------------------------------------------------------------------------------- scenarios
# each kills one node in one situation and measures; the test asserts, the benchmark prints

ABORTED = 6                 # action_msgs/GoalStatus.STATUS_ABORTED
DURATION_SCALE = 3.0        # the task 3x slower than demonstrated: skills of 2-4 s to kill in
#: skill_server killed during its first skill: 6x slower (a 4.6 s first skill), so the kill
#: lands while the trajectory runs even when this client lags the graph by seconds (a loaded
#: machine: the trajectory had ended before the kill, nothing was left to hold)
SERVER_KILL_SCALE = 6.0


@dataclass(frozen=True)
class RecorderKill:
    """The recorder killed mid-recording."""

    recovery: Recovery
    lost: float             # s of the recording lost: the sim time of the newest joint state
                            # just before the kill - that of the repaired bag's last one
    lost_upper: float       # the same from the first joint state taken after the kill (an
                            # upper bound: includes this client's own delay)
    kept: int               # joint states in the repaired bag
    repaired: bool          # the bag says it was repaired


@dataclass(frozen=True)
class SimKill:
    """sim_bridge killed during an execution."""

    recovery: Recovery
    aborted: float          # s from the kill to the action's result
    status: int             # the goal's final status
    success: bool
    message: str


@dataclass(frozen=True)
class ServerKill:
    """skill_server killed during an execution."""

    recovery: Recovery
    held: float             # s from the kill to sim_bridge's hold (its outcome message)
    moved: float            # rad the arm moved (max over joints) in the 0.5 s before the kill
    stopping: float         # rad it moved (max over joints) in the first HOLD_SETTLE_S of sim
                            # time after the hold (coming to rest from its speed)
    drift: float            # rad it moved (max over joints) in the second of sim time after
    samples: int            # joint states in that second


HOLD_SETTLE_S = 0.1         # s of sim time a held arm has to come to rest


def execution_goal(task_name: str, p: np.ndarray, scale: float = DURATION_SCALE) -> Any:
    """An ExecuteTask goal for object and goal poses near the hand position ``p`` (the
    synthetic task of test_skill_server.robot_task, reachable), slowed by ``scale``."""
    from lfd_msgs.action import ExecuteTask
    g = ExecuteTask.Goal(task=task_name, duration_scale=scale)
    for pose, (dx, dy) in ((g.parameters.object_pose, (0.09, 0.0)),
                           (g.parameters.goal_pose, (0.13, 0.1))):
        pose.position.x, pose.position.y, pose.position.z = p[0] + dx, p[1] + dy, p[2]
        pose.orientation.w = 1.0
    return g


def kill_recorder_while_recording(g: FaultGraph, demo_id: str,
                                  timeout: float = 90.0) -> RecorderKill:
    """Start a recording, SIGKILL the recorder after 1.5 s, wait for the graph and the
    repaired bag; what was lost."""
    from lfd_ros.io.bags import custom_data, read_bag
    bag = g.start_recording(demo_id)
    g.wait(lambda: g.recording(bag, 500), 30, what='the recording under way')
    g.wait(lambda: g.recorder.duration > 1.5, 30, what='1.5 s recorded')
    before, _ = g.fresh_q(time.monotonic())     # the newest sample, taken just now
    killed = g.kill('recorder')
    after, _ = g.fresh_q(killed)
    rec = g.wait_recovered('recorder', killed, timeout)
    g.wait(lambda: (bag / 'metadata.yaml').exists(), 30, what='the killed bag repaired')
    stamps = [m.data.header.stamp.sec + m.data.header.stamp.nanosec * 1e-9
              for m in read_bag(bag, topics=[topics.JOINT_STATES])]
    repaired = bool(custom_data(bag).get('recording', {}).get('repaired'))
    last = stamps[-1] if stamps else -float('inf')
    return RecorderKill(rec, before - last, after - last, len(stamps), repaired)


def kill_while_recording(g: FaultGraph, name: str, bag: Path,
                         timeout: float = 90.0) -> Recovery:
    """SIGKILL ``name`` while ``bag`` records; the recovery, once the recording went on
    (200 more messages)."""
    killed = g.kill(name)
    rec = g.wait_recovered(name, killed, timeout)
    n = g.recorder.messages
    g.wait(lambda: g.recording(bag, n + 200), 30,
           what=f'the recording going on after killing {name}')
    return rec


def _wait_running(g: FaultGraph, result: Any, skill: int, at_least: float) -> None:
    """Until the feedback shows skill ``skill`` running with ``at_least`` of the task done;
    AssertionError when the execution ends first."""
    def running() -> bool:
        return result.done() or any(fb.skill_index == skill and fb.progress >= at_least
                                    for _t, fb in g.feedback)
    g.wait(running, 60, what=f'skill {skill} of the execution running')
    if result.done():
        out = result.result()
        msg = f'the execution ended before it ran: {out.status} {out.result.message}'
        raise AssertionError(msg)


def kill_sim_while_executing(g: FaultGraph, goal: Any, timeout: float = 90.0) -> SimKill:
    """Start an execution, SIGKILL sim_bridge while its first skill runs; its end."""
    result = start_execution(g, goal)
    _wait_running(g, result, 0, 0.05)
    killed = g.kill('sim_bridge')
    g.wait(result.done, 30, what='the execution to end')
    aborted = time.monotonic() - killed
    out = result.result()
    rec = g.wait_recovered('sim_bridge', killed, timeout)
    return SimKill(rec, aborted, int(out.status), bool(out.result.success), out.result.message)


def start_execution(g: FaultGraph, goal: Any, tries: int = 20) -> Any:
    """Send ``goal`` until an execution runs (a server that has not yet seen a respawned
    sim_bridge refuses it: 'not running'; one that sees the respawn only after the goal came
    aborts it before anything moved: 'died and started again ... while planning', seen with a
    CPU-bound competitor); its result future."""
    for _attempt in range(tries):
        _handle, result = g.execute(goal)
        g.wait(lambda r=result: r.done() or g.feedback, 60, what='the execution to start')
        if not result.done():
            return result
        refused = result.result().result.message
        late_respawn = 'started again' in refused and 'while planning' in refused
        assert 'not running' in refused or 'no sim_bridge' in refused or late_respawn, refused
        pause = time.monotonic() + 0.5
        g.wait(lambda p=pause: time.monotonic() > p, 5, what='a moment')
    msg = f'no execution started in {tries} tries'
    raise AssertionError(msg)


def kill_server_while_executing(g: FaultGraph, goal: Any, timeout: float = 90.0) -> ServerKill:
    """Start an execution, SIGKILL skill_server 0.5 s into its first skill's motion; how the
    arm was held."""
    result = start_execution(g, goal)
    _wait_running(g, result, 0, 0.05)
    g.start_samples()
    g.wait(lambda: len(g.samples) > 5 and g.samples[-1][1] - g.samples[0][1] > 0.5, 10,
           what='half a second (sim time) of the moving arm')
    n_outcomes = len(g.outcomes)
    killed = g.kill('skill_server')

    def held() -> tuple[float, float] | None:
        """(monotonic time received, sim time held) of sim_bridge's hold."""
        return next(((t, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
                     for t, m in g.outcomes[n_outcomes:]
                     if 'skill_server' in m.message and not m.arrived), None)
    try:
        t_held, sim_held = g.wait(held, 10, what='sim_bridge holding the arm')
        end = sim_held + HOLD_SETTLE_S + 1.0
        g.wait(lambda: g.samples[-1][1] > end, 20, what='a second of the held arm')
    finally:
        raw, g.samples = g.samples, None
    samples = g.arm_samples(raw or [])
    before = [q for t, _s, q in samples if t <= killed]
    at_hold = [q for _t, s, q in samples if s <= sim_held]
    settling = np.array([q for _t, s, q in samples
                         if sim_held < s <= sim_held + HOLD_SETTLE_S])
    after = np.array([q for _t, s, q in samples if sim_held + HOLD_SETTLE_S < s <= end])
    rec = g.wait_recovered('skill_server', killed, timeout)
    q_hold = at_hold[-1] if at_hold else after[0]
    return ServerKill(rec, t_held - killed, float(np.max(np.abs(before[-1] - before[0]))),
                      float(np.max(np.abs(settling - q_hold))) if len(settling) else 0.0,
                      float(np.max(np.abs(after - after[0]))), len(after))
