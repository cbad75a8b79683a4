"""Shutdown soak: start and SIGINT every node N times; exits by code and the time to exit.

Each node runs as its own process (``python -m lfd_ros.nodes.<node>``, started as the launcher
starts it: :func:`lfd_ros.launcher.popen`) over real DDS. Cycle ``i``
stops it in one of three phases, in turn:

- ``startup``: SIGINT at a random moment between the process start and (about) the moment its
  node appears in the ROS graph (imports, parameters, MuJoCo loading, ...);
- ``idle``: once it is in the graph, after a random 0-0.5 s;
- ``busy``: once it is in the graph and working, after a random 0.2-1.0 s of work: sim_bridge
  stepping with subscribers to its state, the recorder recording a topic this benchmark
  publishes at 200 Hz, the services (skill_server, monitor, feature_scorer, segmenter) called
  every 20 ms, the teleop device fed at 100 Hz; the load goes on during the stop.
  (teleop_demonstrator has no work without a simulation and a recorder: its busy phase is idle.)

Printed per node: exits by code, the time from SIGINT to the exit (median, 95th percentile,
max) and how many logs held a traceback or rclpy's "exception was never retrieved". The
reference is the exit-code convention of :mod:`lfd_ros.nodes.runtime`: 100 % exit 0.

    python benchmarks/bench_shutdown.py --cycles 100 [--nodes sim_bridge,recorder] [--seed 1]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lfd_ros.launcher import popen

ROOT = Path(__file__).resolve().parents[1]
NODES = ('monitor', 'segmenter', 'feature_scorer', 'recorder', 'skill_server', 'sim_bridge',
         'teleop_device', 'teleop_demonstrator')
PHASES = ('startup', 'idle', 'busy')
BAD_OUTPUT = ('Traceback', 'never retrieved', 'Segmentation fault')


def node_args(node: str, tmp: Path) -> list[str]:
    """The ``--ros-args`` of a node in this benchmark (private files under ``tmp``)."""
    params = {
        'recorder': [f'bag_root:={tmp / "bags"}', "topics:=['/bench/joint_states']",
                     'perceive_parameters:=false'],
        'skill_server': [f'library:={tmp / "skills.db"}'],
    }.get(node, [])
    args = ['--ros-args', '-r', f'__node:=bench_{node}']
    for p in params:
        args += ['-p', p]
    return args


@dataclass
class Cycle:
    phase: str
    code: int
    exit_s: float
    bad_output: bool


@dataclass
class NodeResult:
    node: str
    cycles: list[Cycle] = field(default_factory=list)
    ready_s: list[float] = field(default_factory=list)


class Client:
    """This benchmark's rclpy node: sees the graph and loads the node under test."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f'bench_shutdown_{os.getpid()}')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def in_graph(self, name: str) -> bool:
        return name in {n for n, _ns in self.node.get_node_names_and_namespaces()}

    def load(self, node: str) -> Callable[[], None]:
        """Start loading ``node``; returns the function that ends the load."""
        from geometry_msgs.msg import PoseStamped, Twist
        from sensor_msgs.msg import JointState

        from lfd_msgs.srv import GetHealth, ListSkills, ScoreFeatures, SegmentBag, StartRecording

        from lfd_ros import topics
        n = self.node
        made: list[object] = []
        timers: list[object] = []
        if node == 'sim_bridge':
            for msg_type, topic in ((JointState, topics.JOINT_STATES),
                                    (PoseStamped, topics.OBJECT_POSE),
                                    (PoseStamped, topics.hand_pose('right'))):
                made.append(n.create_subscription(msg_type, topic, lambda _m: None, 10))
        elif node == 'recorder':
            pub = n.create_publisher(JointState, '/bench/joint_states', 100)
            made.append(pub)
            msg = JointState(name=['a', 'b'], position=[0.0, 1.0])
            timers.append(n.create_timer(0.005, lambda: pub.publish(msg)))
            client = n.create_client(StartRecording, topics.RECORDER_START)
            made.append(client)
            client.call_async(StartRecording.Request(task='bench'))
        elif node == 'teleop_device':
            twist = n.create_publisher(Twist, '/spacenav/twist', 10)
            pose = n.create_publisher(PoseStamped, topics.hand_pose('right'), 10)
            made += [twist, pose]
            timers.append(n.create_timer(0.01, lambda: (twist.publish(Twist()),
                                                        pose.publish(PoseStamped()))))
        else:
            service = {'skill_server': (ListSkills, topics.LIST_SKILLS),
                       'monitor': (GetHealth, topics.HEALTH),
                       'feature_scorer': (ScoreFeatures, topics.SCORE_FEATURES),
                       'segmenter': (SegmentBag, topics.SEGMENT_BAG)}.get(node)
            if service is not None:
                srv, name = service
                client = n.create_client(srv, name)
                made.append(client)
                request = (ScoreFeatures.Request(task_folder='/nonexistent/bench')
                           if srv is ScoreFeatures else srv.Request())
                timers.append(n.create_timer(0.02, lambda: client.call_async(request)))

        def end() -> None:
            for t in timers:
                n.destroy_timer(t)
            for entity in made:
                for destroy in (n.destroy_subscription, n.destroy_publisher, n.destroy_client):
                    try:
                        destroy(entity)  # type: ignore[arg-type]
                        break
                    except Exception:  # noqa: BLE001 - not that kind of entity
                        continue
        return end

    def close(self) -> None:
        self.running = False
        self.thread.join()
        self.executor.shutdown(timeout_sec=0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def one_cycle(client: Client, node: str, phase: str, rng: random.Random, tmp: Path,
              log: Path, startup_estimate: float) -> tuple[Cycle, float | None]:
    """Start ``node``, stop it with SIGINT in ``phase``; the cycle and the time it took to
    appear in the graph (None when stopped before)."""
    cmd = [sys.executable, '-m', f'lfd_ros.nodes.{node}', *node_args(node, tmp)]
    name = f'bench_{node}'
    # the previous cycle's node out of this client's graph first: else "in the graph" below
    # is true at once (seen for feature_scorer: "in the graph after 0.00 s"), and the idle and
    # busy phases stop a node that is still starting
    gone = time.monotonic() + 30.0
    while client.in_graph(name) and time.monotonic() < gone:
        time.sleep(0.05)
    with log.open('wb') as fh:
        t0 = time.monotonic()
        proc = popen(cmd, stdout=fh, stderr=subprocess.STDOUT, cwd=ROOT,
                     env=dict(os.environ, PYTHONUNBUFFERED='1'))
        ready = None
        end_load: Callable[[], None] | None = None
        if phase == 'startup':
            time.sleep(rng.uniform(0.0, startup_estimate))
        else:
            deadline = t0 + 60.0
            while not client.in_graph(name) and proc.poll() is None and \
                    time.monotonic() < deadline:
                time.sleep(0.02)
            ready = time.monotonic() - t0
            if phase == 'busy':
                end_load = client.load(node)
                time.sleep(rng.uniform(0.2, 1.0))
            else:
                time.sleep(rng.uniform(0.0, 0.5))
        t_sig = time.monotonic()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(120.0)     # a stop during the imports waits for them
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
        exit_s = time.monotonic() - t_sig
        if end_load is not None:
            end_load()
    text = log.read_text(errors='replace')
    return Cycle(phase, code, exit_s, any(b in text for b in BAD_OUTPUT)), ready


def soak(node: str, cycles: int, rng: random.Random, client: Client, keep: Path) -> NodeResult:
    result = NodeResult(node)
    with tempfile.TemporaryDirectory(prefix=f'bench_shutdown_{node}_') as tmp:
        for i in range(cycles):
            phase = PHASES[i % len(PHASES)]
            estimate = statistics.median(result.ready_s) if result.ready_s else 2.0
            log = Path(tmp) / f'{node}-{i}.log'
            cycle, ready = one_cycle(client, node, phase, rng, Path(tmp), log, estimate)
            if ready is not None:
                result.ready_s.append(ready)
            result.cycles.append(cycle)
            print(f'  {node} cycle {i + 1}/{cycles} {phase}: exit {cycle.code} after '
                  f'{cycle.exit_s:.2f} s{" (bad output)" if cycle.bad_output else ""}',
                  flush=True)
            if cycle.code != 0 or cycle.bad_output:
                keep.mkdir(parents=True, exist_ok=True)
                (keep / log.name).write_bytes(log.read_bytes())
    return result


def report(result: NodeResult) -> dict[str, object]:
    codes = Counter(c.code for c in result.cycles)
    times = sorted(c.exit_s for c in result.cycles)
    p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
    by_phase = {p: dict(Counter(c.code for c in result.cycles if c.phase == p))
                for p in PHASES}
    clean = codes.get(0, 0)
    phase_times = {p: sorted(c.exit_s for c in result.cycles if c.phase == p) for p in PHASES}
    per_phase = ', '.join(f'{p} {statistics.median(t):.2f}/{t[-1]:.2f}'
                          for p, t in phase_times.items() if t)
    print(f'{result.node:20s} {clean}/{len(result.cycles)} exit 0 ({100 * clean / len(times):.0f} '
          f'% of the reference 100 %); codes {dict(codes)}; by phase {by_phase}; time to exit '
          f'median {statistics.median(times):.2f} s, p95 {p95:.2f} s, max {times[-1]:.2f} s '
          f'(median/max by phase: {per_phase} s); bad output in '
          f'{sum(c.bad_output for c in result.cycles)} logs; in the graph after '
          f'{statistics.median(result.ready_s) if result.ready_s else float("nan"):.2f} s '
          f'(median)', flush=True)
    return {'node': result.node, 'cycles': len(result.cycles), 'codes': dict(codes),
            'by_phase': by_phase, 'exit_median_s': statistics.median(times), 'exit_p95_s': p95,
            'exit_max_s': times[-1],
            'exit_by_phase_s': {p: [statistics.median(t), t[-1]] for p, t in phase_times.items()
                                if t},
            'bad_output': sum(c.bad_output for c in result.cycles)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--cycles', type=int, default=100, help='start/stop cycles per node')
    parser.add_argument('--nodes', default=','.join(NODES), help='comma-separated node modules')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--allow-shared-domain', action='store_true',
                        help='run even when an lfd graph runs on this ROS_DOMAIN_ID')
    parser.add_argument('--keep', default='bench_shutdown_logs',
                        help='directory for the logs of cycles that did not exit cleanly')
    parser.add_argument('--json', default='', help='also write the figures to this file')
    args = parser.parse_args()
    nodes = [n for n in args.nodes.split(',') if n]
    unknown = sorted(set(nodes) - set(NODES))
    if unknown or args.cycles < 1:
        print(f'bench_shutdown: unknown nodes {unknown} (known: {list(NODES)}) or --cycles '
              f'{args.cycles} < 1', file=sys.stderr)
        return 2
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from lfd_ros.domain import SharedDomainError, check_domain
    try:
        check_domain(allow_shared=args.allow_shared_domain, what='bench_shutdown')
    except SharedDomainError as err:
        print(f'bench_shutdown: {err}', file=sys.stderr)
        return 2
    print(f'uptime: {subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()}')
    rng = random.Random(args.seed)
    client = Client()
    rows = []
    try:
        for node in nodes:
            rows.append(report(soak(node, args.cycles, rng, client, Path(args.keep))))
    finally:
        client.close()
    print(f'uptime: {subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()}')
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0 if all(r['codes'] == {0: r['cycles']} for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
