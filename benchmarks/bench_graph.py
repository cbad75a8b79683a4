"""CPU, rate and latency budgets of the live graph (issue 12), measured as users run it.

Starts the graph with ``lfd launch launch/graph.launch.yaml`` (in a scratch directory: its bags,
library and logs go there), finds each node's process among the launcher's children and samples
its CPU time from ``/proc/<pid>/stat`` (utime + stime + cutime + cstime: children included), in
% of one core over each window. Printed, per node and in total:

- ``sim_bridge alone``: the same sim_bridge node and parameters, nothing else (the reference);
- ``idle``: the whole graph, nobody teleoperating, not recording (after the feature scorer has
  scored the shipped samples, as ``lfd demo`` does first, so that the segmenter has a selection);
- ``teleop 50 Hz``: this process sends a PoseStamped on ``/lfd/teleop/<hand>_hand/target`` every
  20 ms (a 1 cm circle around the hand's pose); the simulation reports each command it applies on
  ``/lfd/sim/teleop_applied`` (sensor_msgs/TimeReference: ``time_ref`` = the command's DDS
  source timestamp, ``header.stamp`` = wall time when applied); printed: latency p50 / p99 / max
  and the largest gap between applied commands (targets: p99 <= 5 ms, gap <= 50 ms);
- ``demonstration``: ``teleop_demonstrator`` (``count`` demonstrations, recorder ``always``, as
  ``lfd demos`` and the main job run it) while the recorder records and the segmenter runs live;
  the teleoperator's own CPU is printed beside the total, as in the issue. The row is the CPU
  over the recordings themselves (from the recorder's ``/lfd/recorder/status`` start to its
  stop, read every 0.1 s); the next row is the rest of the teleoperator's run: the scene resets
  between demonstrations and the recorder's work after each stop (its bag closing and the
  perception child process, counted in its cutime). Then, per recorded
  bag: each state topic's message count against the messages its publisher sent over the
  recording (the DDS sequence numbers the recorder stored, else ``rate`` x span), and the
  recorder's own loss count.

Targets (issue 12): idle total <= 60 % with each node other than sim_bridge <= 5 %; a recorded
demonstration <= 100 % total with 100 % of the messages recorded.

Run: ``python benchmarks/bench_graph.py`` (about 3 minutes), ``--robot jvrc1`` for JVRC1,
``--window 10`` for shorter windows, ``--demos 2``, ``--idle-only`` for the first two rows
alone (about a minute),
``--compose`` for the graph as ``lfd launch --compose`` runs it (sim_bridge, the skill server,
and the other nodes in one ``lfd_container`` process: one column for it).
``uptime`` is printed beside every table (the load is part of the figure).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
TICK = os.sysconf('SC_CLK_TCK')
NODES = ('sim_bridge', 'segmenter', 'skill_server', 'recorder', 'feature_scorer', 'lfd_monitor')
#: with --compose: sim_bridge, the skill server, and the other nodes in one process
#: (``lfd launch --compose``)
COMPOSED = ('sim_bridge', 'skill_server', 'lfd_container')
COLUMNS = list(NODES)
APPLIED = '/lfd/sim/teleop_applied'


def uptime() -> str:
    return subprocess.run(['uptime'], capture_output=True, text=True, check=False).stdout.strip()


def cpu_seconds(pid: int) -> float:
    """CPU time (s) of a process and its descendants: its utime + stime + cutime + cstime
    (from /proc/<pid>/stat) plus the same of each live child, so that a child's CPU counts
    while it runs (the recorder's perception children), not when it is reaped."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    total = sum(int(fields[i]) for i in (11, 12, 13, 14)) / TICK
    for child in children(pid):
        with contextlib.suppress(OSError, ValueError):    # ended meanwhile: in cutime now
            total += cpu_seconds(child)
    return total


def children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        with contextlib.suppress(OSError):
            out += [int(c) for c in (task / 'children').read_text().split()]
    return out


def node_name(pid: int) -> str:
    try:
        argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    except OSError:
        return ''
    if b'lfd_ros.nodes.container' in argv:
        return 'lfd_container'
    for arg in argv:
        if arg.startswith(b'__node:='):
            return arg[len(b'__node:='):].decode()
    return ''


class Launch:
    """``lfd launch DESCRIPTION`` as a child process; the node pids by name."""

    def __init__(self, description: Path, workdir: Path, sets: list[str],
                 compose: bool = False, launch_args: tuple[str, ...] = ()) -> None:
        argv = [sys.executable, '-m', 'lfd_ros.cli', 'launch', str(description), *launch_args,
                '--log-dir', str(workdir / 'logs' / description.stem)]
        if compose:
            argv.append('--compose')
        for s in sets:
            argv += ['--set', s]
        self.log = (workdir / f'launch_{description.stem}.log').open('wb')
        self.proc = subprocess.Popen(argv, cwd=workdir, stdout=self.log, stderr=subprocess.STDOUT)
        self.pids: dict[str, int] = {}

    def wait_nodes(self, names: list[str], timeout: float = 60.0) -> dict[str, int]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SystemExit(f'lfd launch exited with {self.proc.returncode}; log: '
                                 f'{self.log.name}')
            self.pids = {n: c for c in children(self.proc.pid) if (n := node_name(c)) in names}
            if all(n in self.pids for n in names):
                return self.pids
            time.sleep(0.2)
        raise SystemExit(f'nodes {names} not all started in {timeout} s: {sorted(self.pids)}')

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(40)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()


def sample(pids: dict[str, int], seconds: float,
           during: Any = None) -> tuple[dict[str, float], float]:
    """% of one core per pid name over ``seconds`` (or while ``during()`` runs)."""
    t0 = time.monotonic()
    c0 = {n: cpu_seconds(p) for n, p in pids.items()}
    last = dict(c0)

    def read() -> None:
        for n, p in pids.items():
            with contextlib.suppress(OSError):  # exited: keep its last reading
                last[n] = cpu_seconds(p)
    if during is None:
        time.sleep(seconds)
    else:
        while during():
            read()
            time.sleep(0.2)
    read()
    dt = time.monotonic() - t0
    return {n: 100.0 * (last[n] - c0[n]) / dt for n in pids}, dt


def sample_split(pids: dict[str, int], during: Any, recording: Any, wait: Any
                 ) -> tuple[dict[str, float], float, dict[str, float], float]:
    """While ``during()``: % of one core per pid name over the intervals where ``recording()``
    was true at both ends of a 0.1 s reading, and over the rest (the resets between
    demonstrations, the recorder's post-stop work); ``wait(s)`` passes the time between
    readings (and spins what updates ``recording``). Returns ``(rec %, rec s, rest %, rest
    s)``."""
    sums = {True: dict.fromkeys(pids, 0.0), False: dict.fromkeys(pids, 0.0)}
    spans = {True: 0.0, False: 0.0}
    prev = {n: cpu_seconds(p) for n, p in pids.items()}
    t_prev, rec_prev = time.monotonic(), bool(recording())
    while True:
        alive = during()
        wait(0.1)
        now = {}
        for n, p in pids.items():
            try:
                now[n] = cpu_seconds(p)
            except OSError:         # exited: keep its last reading
                now[n] = prev[n]
        t, rec = time.monotonic(), bool(recording())
        key = rec and rec_prev
        for n in pids:
            sums[key][n] += now[n] - prev[n]
        spans[key] += t - t_prev
        prev, t_prev, rec_prev = now, t, rec
        if not alive:
            break

    def pct(key: bool) -> dict[str, float]:
        return {n: 100.0 * sums[key][n] / max(spans[key], 1e-9) for n in pids}
    return pct(True), spans[True], pct(False), spans[False]


def row(label: str, cpu: dict[str, float], extra: str = '') -> str:
    cells = [f'{cpu[n]:5.1f} %' if n in cpu else '    -  ' for n in COLUMNS]
    total = sum(v for n, v in cpu.items() if n in COLUMNS)
    return f'| {label:<38} | ' + ' | '.join(cells) + f' | **{total:5.1f} %**{extra} |'


def header() -> str:
    return ('| ' + 'graph from launch/graph.launch.yaml'.ljust(38) + ' | '
            + ' | '.join(COLUMNS) + ' | total (of 200 %) |\n|' + '---|' * (len(COLUMNS) + 2))


# -- ROS side of the benchmark (the bench's own node, never sampled) ---------------------------
class Probe:
    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node('bench_graph')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from lfd_msgs.msg import RecorderStatus
        self._recording = False
        self.node.create_subscription(
            RecorderStatus, '/lfd/recorder/status', self._status,
            QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       reliability=ReliabilityPolicy.RELIABLE))

    def _status(self, msg: Any) -> None:
        self._recording = bool(msg.recording)

    def recording(self) -> bool:
        """Whether the recorder's latest status says it is recording."""
        return self._recording

    def spin_for(self, seconds: float) -> None:
        """Spin this node's callbacks for ``seconds``."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float) -> Any:
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise SystemExit(f'service {name} not available in {timeout} s')
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
            if not future.done():
                raise SystemExit(f'service {name} did not answer in {timeout} s')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def one(self, cls: Any, topic: str, timeout: float = 20.0) -> Any:
        box: list[Any] = []
        sub = self.node.create_subscription(cls, topic, box.append, 10)
        deadline = time.monotonic() + timeout
        while not box and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.1)
        self.node.destroy_subscription(sub)
        if not box:
            raise SystemExit(f'no message on {topic} in {timeout} s')
        return box[0]

    def teleop(self, hand: str, seconds: float, rate: float) -> dict[str, float]:
        """Send targets at ``rate`` Hz for ``seconds``; latency and gaps of the applied ones."""
        from geometry_msgs.msg import PoseStamped
        from sensor_msgs.msg import TimeReference
        start = self.one(PoseStamped, f'/lfd/{hand}_hand/pose')
        applied: list[tuple[int, int]] = []
        sub = self.node.create_subscription(
            TimeReference, APPLIED, lambda m: applied.append(
                (m.time_ref.sec * 10**9 + m.time_ref.nanosec,
                 m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)), 1000)
        pub = self.node.create_publisher(PoseStamped, f'/lfd/teleop/{hand}_hand/target', 10)
        time.sleep(1.0)    # discovery
        spin = threading.Event()

        def spinner() -> None:
            while not spin.is_set():
                self.executor.spin_once(timeout_sec=0.05)
        th = threading.Thread(target=spinner, daemon=True)
        th.start()
        period = 1.0 / rate
        t0 = time.monotonic()
        k = 0
        sent = 0
        while time.monotonic() - t0 < seconds:
            msg = PoseStamped()
            msg.header.frame_id = 'world'
            msg.pose = start.pose
            a = 2 * math.pi * k * period / 4.0
            p = start.pose.position
            msg.pose.position.x = p.x + 0.01 * math.cos(a) - 0.01
            msg.pose.position.y = p.y + 0.01 * math.sin(a)
            pub.publish(msg)
            sent += 1
            k += 1
            time.sleep(max(0.0, t0 + k * period - time.monotonic()))
        time.sleep(0.5)
        spin.set()
        th.join()
        self.node.destroy_subscription(sub)
        self.node.destroy_publisher(pub)
        if not applied:
            return {'sent': sent, 'applied': 0}
        lat = sorted((a - s) / 1e6 for s, a in applied)
        times = sorted(a for _, a in applied)
        gaps = [(b - a) / 1e6 for a, b in zip(times, times[1:], strict=False)]

        def q(p: float) -> float:
            return lat[min(len(lat) - 1, int(p * len(lat)))]
        return {'sent': sent, 'applied': len(applied), 'p50': q(0.5), 'p99': q(0.99),
                'max': lat[-1], 'gap': max(gaps) if gaps else float('nan')}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def bag_completeness(bag: Path, rate: float) -> list[str]:
    """Per state topic: recorded / published over the recording."""
    from lfd_ros.io.bags import bag_info, read_bag
    info = bag_info(bag)
    rec = (info.custom_data.get('recording') or {})
    published = rec.get('published') or {}
    lines = []
    stamps: dict[str, list[int]] = {}
    state = [t for t, (ty, _) in info.topics.items()
             if t not in ('/lfd/demo_phase', '/lfd/demo_outcome')]
    for m in read_bag(bag, topics=state):
        stamps.setdefault(m.topic, []).append(m.timestamp)
    t_first = min(s[0] for s in stamps.values())
    t_last = max(s[-1] for s in stamps.values())
    total_rec = total_pub = 0
    for topic in sorted(stamps):
        n = len(stamps[topic])
        if topic in published:
            exp, how = int(published[topic]), 'published (DDS sequence numbers)'
        else:
            exp, how = int(round((t_last - t_first) / 1e9 * rate)) + 1, f'{rate:g} Hz x bag span'
        total_rec += n
        total_pub += exp
        lines.append(f'    {topic:<28} {n:6d} / {exp:6d} = {100 * n / exp:6.2f} %  ({how})')
    lines.append(f'    all state topics: {total_rec} / {total_pub} = '
                 f'{100 * total_rec / max(total_pub, 1):.2f} %; the recorder counted '
                 f'{rec.get("dropped", "?")} lost; by topic {rec.get("lost") or "-"}')
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--window', type=float, default=20.0, help='seconds per CPU window')
    ap.add_argument('--demos', type=int, default=1, help='scripted demonstrations recorded')
    ap.add_argument('--teleop', type=float, default=15.0, help='seconds of 50 Hz teleop')
    ap.add_argument('--rate', type=float, default=500.0, help="sim_bridge's state rate (Hz)")
    ap.add_argument('--robot', default='default',
                    help="the launch file's robot argument (and the teleoperator's robot)")
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='passed to lfd launch')
    ap.add_argument('--keep', action='store_true', help='keep the scratch directory')
    ap.add_argument('--compose', action='store_true',
                    help='lfd launch --compose: every node but sim_bridge in one process')
    ap.add_argument('--idle-only', action='store_true',
                    help='only sim_bridge alone and the idle graph (no teleop, no recording)')
    args = ap.parse_args()
    description = ROOT / 'launch' / 'graph.launch.yaml'
    work = Path(tempfile.mkdtemp(prefix='bench_graph_'))
    roots = f'["bags", "{ROOT / "bags" / "samples"}"]'    # as the main job: the samples too
    sets = [f'sim_bridge.rate={float(args.rate)!r}', f'feature_scorer.bag_roots={roots}',
            f'segmenter.bag_roots={roots}', *args.set]
    mode = ' --compose' if args.compose else ''
    print(f'# bench_graph: {description.relative_to(ROOT)}{mode}, robot {args.robot}, '
          f'state rate {args.rate:g} Hz, '
          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}, scratch {work}')
    table: list[str] = []

    # 1. sim_bridge alone (the reference)
    data = yaml.safe_load(description.read_text())
    # the ROS 2 YAML launch format: keep the arguments and the sim_bridge node
    data['launch'] = [e for e in data['launch']
                      if 'node' not in e or e['node'].get('name') == 'sim_bridge']
    alone = work / 'sim_alone.yaml'
    alone.write_text(yaml.safe_dump(data))
    robot = (f'robot:={args.robot}',)
    launch = Launch(alone, work, [s for s in sets if s.startswith('sim_bridge.')],
                    launch_args=robot)
    try:
        pids = launch.wait_nodes(['sim_bridge'])
        time.sleep(5.0)
        cpu, _ = sample(pids, args.window)
        table.append(row('sim_bridge alone (reference)', cpu))
        print(f'sim_bridge alone: {cpu["sim_bridge"]:.1f} %   [{uptime()}]')
    finally:
        launch.stop()

    # 2. the whole graph
    if args.compose:
        COLUMNS[:] = COMPOSED
    launch = Launch(description, work, sets, compose=args.compose, launch_args=robot)
    probe = Probe()
    teleop_res: dict[str, float] = {}
    try:
        pids = launch.wait_nodes(list(COLUMNS))
        from lfd_msgs.srv import ScoreFeatures
        samples = ROOT / 'bags' / 'samples' / 'stick_grasp'
        reply = probe.call(ScoreFeatures, '/lfd/score_features',
                           ScoreFeatures.Request(task_folder=str(samples)), 300.0)
        print(f'initial selection from the samples: {reply.success} '
              f'{list(reply.selection.features) or reply.message}')
        time.sleep(5.0)
        cpu, _ = sample(pids, args.window)
        table.append(row('idle: nobody teleoperating, not recording', cpu))
        print(f'idle: {cpu}   [{uptime()}]')

        if not args.idle_only:     # teleop, then recorded demonstrations
            box: dict[str, Any] = {}
            th = threading.Thread(target=lambda: box.update(probe.teleop('right', args.teleop,
                                                                          50.0)))
            th.start()
            cpu, _ = sample(pids, 0, during=th.is_alive)
            th.join()
            teleop_res = box
            table.append(row('teleop at 50 Hz, not recording', cpu))
            print(f'teleop: {teleop_res}   [{uptime()}]')

            log = (work / 'teleop_demonstrator.log').open('wb')
            demo = subprocess.Popen(
                [sys.executable, '-m', 'lfd_ros.nodes.teleop_demonstrator', '--ros-args',
                 '-r', '__node:=teleop_demonstrator', '-p', f'robot:={args.robot}',
                 '-p', f'count:={args.demos}', '-p', 'seed:=0', '-p', 'task:=stick_grasp',
                 '-p', 'recorder:=always'], cwd=work, stdout=log, stderr=subprocess.STDOUT)
            both = dict(pids, teleop_demonstrator=demo.pid)
            time.sleep(3.0)   # its start-up (model loading) is not the demonstration
            cpu, dt_rec, rest, dt_rest = sample_split(
                both, lambda: demo.poll() is None, probe.recording, probe.spin_for)
            log.close()
            table.append(row(f'{args.demos} scripted demonstration(s), recording', cpu,
                             f' + teleoperator {cpu["teleop_demonstrator"]:.0f} %'))
            table.append(row('  between recordings (resets, post-stop work)', rest,
                             f' + teleoperator {rest["teleop_demonstrator"]:.0f} %'))
            print(f'demonstrations ({dt_rec:.1f} s recording, {dt_rest:.1f} s between, exit '
                  f'{demo.returncode}): {cpu}; between: {rest}   [{uptime()}]')
    finally:
        probe.close()
        launch.stop()
    print()
    print(f'[{uptime()}]')
    print(header())
    print('\n'.join(table))
    print()
    if args.idle_only:
        print('teleop and demonstrations: skipped (--idle-only)')
    elif teleop_res.get('applied'):
        t = teleop_res
        print(f'teleop latency (whole graph running, {t["sent"]} commands at 50 Hz, '
              f'{t["applied"]} applied): p50 {t["p50"]:.2f} ms, p99 {t["p99"]:.2f} ms, '
              f'max {t["max"]:.2f} ms; largest gap between applied commands {t["gap"]:.1f} ms '
              '(targets: p99 <= 5 ms, gap <= 50 ms)')
    else:
        print(f'teleop latency: not measured ({teleop_res}; the sim_bridge does not publish '
              f'{APPLIED})')
    bags = sorted((work / 'bags').glob('*/*/metadata.yaml'))
    print(f'recorder completeness ({len(bags)} bag(s)):')
    for meta in bags:
        print(f'  {meta.parent.name}:')
        print('\n'.join(bag_completeness(meta.parent, args.rate)))
    if not args.keep:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
