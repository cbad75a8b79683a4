"""Teleoperation latency with the graph running (issue 15's target: command to applied target
<= 20 ms at p99).

Starts the whole graph with the device node (``lfd launch launch/teleop.launch.yaml``: monitor,
sim_bridge at real time, recorder, segmenter, feature_scorer, skill_server, lfd_teleop_device),
starts a recording (the recorder writes every sim topic meanwhile), and then, ``--trials`` times
per device node, with the hand at rest, publishes a ``sensor_msgs/Joy`` sample (deadman held,
left stick pushed, +x or -x) and keeps the stick there for 0.3 s at 50 Hz, then releases it
(after each trial: 0.5 s, then until the hand is at rest, at most 5 s).

``--baseline REV`` runs, beside the checkout's device node, the device node of git revision REV
(its ``lfd_ros/nodes/teleop_device.py``, ``teleop_hand.py`` and ``lfd_ros/core/teleop_input.py``,
extracted to a temporary directory) on its own Joy topic; the trials alternate between the two
nodes (A+ A- B+ B-), so both are measured against the same graph under the same machine load.

Every time is a wall-clock time of this machine (all processes share it): the Joy's publication
here, the DDS source timestamp of each target (when the device node published it), the time
sim_bridge applied each target (``/lfd/sim/teleop_applied``, sensor_msgs/TimeReference: the
target's source timestamp and the wall time it was applied), the DDS source timestamp of each
``/lfd/right_hand/twist``. Per trial, from the Joy's publication:

- to target published: the first target the device node published after it;
- to applied: the first target sim_bridge applied after it;
- **to applied target carrying the command** (the issue's figure): the first applied target that
  moves the hand along the command, i.e. at least ``--moved`` (0.25 mm, a quarter of what 0.1
  m/s asks per 10 ms command period) beyond the hand's measured pose at the Joy's publication;
  a target that only holds the hand where it is is not the command applied;
- to hand moving: the first twist sim_bridge published with the hand's velocity along the
  command above 5 mm/s (the target applied by IK, the joint ramp, the PD control and the physics
  response).

And from the release of the deadman (a Joy with every button and axis 0): to the first target
applied after it (the stop target), and to the first twist below 5 mm/s (the issue's test:
stopped within 0.1 s).

Reference: the 20 ms target (p99 of "applied target carrying the command").
Run: ``. ./lfd_env.sh && python benchmarks/bench_teleop.py [--baseline REV]``
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = Path(__file__).resolve().parents[1]
TARGET_MS = 20.0
HOLD_S, REST_S, JOY_PERIOD_S = 0.3, 0.5, 0.02
TARGET_TOPIC = '/lfd/teleop/right_hand/target'
BASELINE_JOY = '/lfd_bench/joy_baseline'


def uptime() -> str:
    return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()


def extract_baseline(rev: str, into: Path) -> Path:
    """The device node of git revision ``rev`` as a script in ``into`` importing its own
    teleop_input (and its own teleop_hand, in revisions that have one; the rest of lfd_ros is
    the checkout's)."""
    into.mkdir(parents=True, exist_ok=True)

    def show(path: str) -> str | None:
        out = subprocess.run(['git', 'show', f'{rev}:{path}'], cwd=ROOT, capture_output=True,
                             text=True)
        return None if out.returncode else out.stdout
    files = {}
    for path in ('lfd_ros/nodes/teleop_device.py', 'lfd_ros/core/teleop_input.py'):
        text = show(path)
        if text is None:
            sys.exit(f'--baseline {rev}: cannot read {path}')
        files[path] = text

    def local(text: str) -> str:
        return (text.replace('from lfd_ros.core.teleop_input import',
                             'from teleop_input_baseline import')
                .replace('from lfd_ros.nodes.teleop_hand import',
                         'from teleop_hand_baseline import'))
    (into / 'teleop_input_baseline.py').write_text(files['lfd_ros/core/teleop_input.py'])
    hand = show('lfd_ros/nodes/teleop_hand.py')
    if hand is not None:
        (into / 'teleop_hand_baseline.py').write_text(local(hand))
    node = files['lfd_ros/nodes/teleop_device.py']
    if 'from lfd_ros.core.teleop_input import' not in node:
        sys.exit(f'--baseline {rev}: its teleop_device.py does not import lfd_ros.core.'
                 'teleop_input as expected')
    script = into / 'teleop_device_baseline.py'
    script.write_text(local(node))
    return script


def percentiles(xs: list[float]) -> str:
    a = np.asarray(xs, float)
    if not len(a):
        return 'no sample'
    return (f'p50 {np.median(a):5.1f}  p99 {np.percentile(a, 99):5.1f}  max {a.max():5.1f} ms'
            f'  (n={len(a)})')


class Probe:
    """This process's node: Joy publishers, and every target, applied report and twist with its
    wall-clock times, recorded by an executor in a background thread."""

    def __init__(self) -> None:
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from sensor_msgs.msg import Joy, TimeReference

        from lfd_ros.nodes import conversions as conv
        self.conv = conv
        self.Joy = Joy
        self.PoseStamped = PoseStamped
        self.node = Node('bench_teleop')
        self.lock = threading.Lock()
        self.targets: list[tuple[int, float]] = []     # (source ns, x)
        self.applied: dict[int, int] = {}              # target source ns -> applied ns
        self.twists: list[tuple[int, float]] = []      # (source ns, vx)
        self._hand_x: float | None = None
        n = self.node
        n.create_subscription(PoseStamped, TARGET_TOPIC, self._target, 200)
        n.create_subscription(TimeReference, '/lfd/sim/teleop_applied', self._applied, 200)
        n.create_subscription(TwistStamped, '/lfd/right_hand/twist', self._twist, 1000)
        # the hand pose at a Joy's publication: taken on demand (not spun)
        import rclpy
        self.pose_node = rclpy.create_node('_bench_teleop_pose', use_global_arguments=False,
                                           start_parameter_services=False,
                                           enable_rosout=False)
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.pose_sub = self.pose_node.create_subscription(    # best effort: see teleop_device
            PoseStamped, '/lfd/right_hand/pose', lambda *_: None,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self.joy = {'current': n.create_publisher(Joy, '/joy', 10),
                    'baseline': n.create_publisher(Joy, BASELINE_JOY, 10)}
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        with contextlib.suppress(Exception):  # shut down under the spin
            self.executor.spin()

    def _target(self, msg: Any, info: dict[str, int]) -> None:
        with self.lock:
            self.targets.append((int(info['source_timestamp']), float(msg.pose.position.x)))

    def _applied(self, msg: Any) -> None:
        with self.lock:
            self.applied[self.conv.stamp_to_ns(msg.time_ref)] = \
                self.conv.stamp_to_ns(msg.header.stamp)

    def _twist(self, msg: Any, info: dict[str, int]) -> None:
        with self.lock:
            self.twists.append((int(info['source_timestamp']), float(msg.twist.linear.x)))
            del self.twists[:-5000]

    def hand_x(self) -> float | None:
        """The hand's x in the latest pose received (the hand is at rest when read)."""
        from rclpy.serialization import deserialize_message

        from lfd_ros.client import take_latest
        raw = take_latest(self.pose_sub)
        if raw is not None:
            self._hand_x = float(deserialize_message(raw, self.PoseStamped).pose.position.x)
        return self._hand_x

    def wait_rest(self, timeout: float = 5.0) -> bool:
        """Until the hand is at rest: the last 50 ms of twists below 2 mm/s along x, the
        latest one fresh (sim_bridge publishing). False at ``timeout``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            now = time.time_ns()
            with self.lock:
                recent = [v for s, v in self.twists if now - s < 50_000_000]
            if len(recent) >= 10 and max(abs(v) for v in recent) < 0.002:
                return True
            time.sleep(0.01)
        return False

    def trial(self, device: str, sign: float, moved: float) -> dict[str, float]:
        """One push of the stick; the latencies (ms) found, by name."""
        out: dict[str, float] = {'rest': float(self.wait_rest())}
        axes, buttons = [0.0] * 8, [0] * 8
        axes[1], buttons[4] = sign, 1
        pub = self.joy[device]
        x0 = self.hand_x()
        t0 = time.time_ns()
        end = time.monotonic() + HOLD_S
        while time.monotonic() < end:
            pub.publish(self.Joy(axes=axes, buttons=buttons))
            time.sleep(JOY_PERIOD_S)
        t1 = time.time_ns()
        pub.publish(self.Joy(axes=[0.0] * 8, buttons=[0] * 8))
        time.sleep(REST_S)
        with self.lock:
            targets = [(s, x) for s, x in self.targets if s >= t0]
            applied = sorted((a, s) for s, a in self.applied.items() if s >= t0)
            twists = [(s, v) for s, v in self.twists if s >= t0]
            self.targets.clear()
            self.applied.clear()
        if targets:
            out['published'] = (targets[0][0] - t0) / 1e6
        if applied:
            out['applied'] = (applied[0][0] - t0) / 1e6
        if x0 is not None and targets:
            out['first_ahead_mm'] = sign * (targets[0][1] - x0) * 1e3
        if x0 is not None:
            carrying = [s for s, x in targets if sign * (x - x0) >= moved]
            if carrying:
                out['published_carrying'] = (carrying[0] - t0) / 1e6
                a = [a for a, s in applied if s >= carrying[0]]
                if a:
                    out['applied_carrying'] = (a[0] - t0) / 1e6
                    out['sim_part'] = (a[0] - carrying[0]) / 1e6
        moving = [s for s, v in twists if sign * v > 0.005]
        if moving:
            out['moving'] = (moving[0] - t0) / 1e6
        released = [a for a, s in applied if s >= t1]
        if released:
            out['released'] = (released[0] - t1) / 1e6
        if moving:      # the hand stopped: its first twist below 5 mm/s after the release
            stopped = [s for s, v in twists if s >= t1 and abs(v) < 0.005]
            if stopped:
                out['stopped'] = (stopped[0] - t1) / 1e6
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--trials', type=int, default=40, help='pushes of the stick per device node')
    ap.add_argument('--baseline', default='', metavar='REV',
                    help='also measure the device node of this git revision, interleaved')
    ap.add_argument('--per-trial', action='store_true', help="print every trial's figures")
    ap.add_argument('--moved', type=float, default=0.00025,
                    help='m beyond the hand for a target to carry the command')
    args = ap.parse_args()
    import rclpy

    from lfd_msgs.srv import StartRecording, StopRecording

    tmp = Path(tempfile.mkdtemp(prefix='bench_teleop_'))
    baseline_script = extract_baseline(args.baseline, tmp / 'baseline') if args.baseline \
        else None
    print(f'start: [{uptime()}]', flush=True)
    graph = subprocess.Popen(
        [sys.executable, '-m', 'lfd_ros.cli', 'launch', 'launch/teleop.launch.yaml',
         '--log-dir', str(tmp / 'logs'), '--set', f'recorder.bag_root={tmp / "bags"}',
         '--set', f'segmenter.bag_roots=[{tmp / "bags"}]',
         '--set', f'feature_scorer.bag_roots=[{tmp / "bags"}]',
         '--set', f'skill_server.bag_roots=[{tmp / "bags"}]',
         '--set', f'skill_server.library={tmp / "library.sqlite"}'],
        cwd=ROOT, stdout=(tmp / 'launch.log').open('wb'), stderr=subprocess.STDOUT)
    base = None
    if baseline_script is not None:
        base = subprocess.Popen(
            [sys.executable, str(baseline_script), '--ros-args', '-r',
             '__node:=teleop_device_baseline', '-p', 'hand:=right', '-p', 'robot:=default',
             '-p', f'joy_topic:={BASELINE_JOY}', '-p', 'twist_topic:=""'],
            cwd=ROOT, stdout=(tmp / 'baseline.log').open('wb'), stderr=subprocess.STDOUT)
    rclpy.init()
    probe = Probe()
    start = probe.node.create_client(StartRecording, '/lfd/recorder/start')
    stop = probe.node.create_client(StopRecording, '/lfd/recorder/stop')
    devices = ['current'] + (['baseline'] if base is not None else [])

    def call(client: Any, req: Any) -> Any:
        fut = client.call_async(req)
        end = time.monotonic() + 30
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.01)
        return fut.result()
    try:
        deadline = time.monotonic() + 240
        while not (probe.twists and start.service_is_ready()
                   and all(probe.joy[d].get_subscription_count() for d in devices)):
            if time.monotonic() > deadline or graph.poll() is not None or (
                    base is not None and base.poll() is not None):
                # (lfd launch refuses a domain another lfd graph runs on: its one line says so)
                tail = (tmp / 'launch.log').read_text(errors='replace').strip()[-2000:]
                sys.exit(f'the graph did not come up (logs in {tmp}): {tail}')
            time.sleep(0.1)
        time.sleep(3.0)
        res = call(start, StartRecording.Request(task='bench_teleop'))
        print('recording:', getattr(res, 'bag_path', res), flush=True)
        results: dict[str, list[dict[str, float]]] = {d: [] for d in devices}
        for k in range(args.trials * len(devices)):
            # A+ A- B+ B-: each node's last target is where the hand is when its turn comes
            device = devices[(k // 2) % len(devices)]
            sign = 1.0 if k % 2 == 0 else -1.0
            results[device].append(probe.trial(device, sign, args.moved))
            if args.per_trial:
                print(f'{device} {sign:+.0f}', ' '.join(f'{k} {v:.1f}' for k, v in
                                                       results[device][-1].items()), flush=True)
        call(stop, StopRecording.Request())
        print(f'end: [{uptime()}]')
        names = (('published', 'Joy -> target published (device node)'),
                 ('published_carrying', 'Joy -> published target carrying the command'),
                 ('applied', 'Joy -> target applied (sim_bridge)'),
                 ('applied_carrying', 'Joy -> applied target carrying the command [issue]'),
                 ('sim_part', '  of which: that target published -> applied'),
                 ('moving', 'Joy -> hand moving > 5 mm/s (sim_bridge twist)'),
                 ('released', 'deadman released -> stop target applied'),
                 ('stopped', 'deadman released -> hand below 5 mm/s (issue: 0.1 s)'))
        for device in devices:
            label = 'this checkout' if device == 'current' else f'baseline {args.baseline}'
            rest = sum(r['rest'] for r in results[device])
            print(f'{label} ({args.trials} trials, {rest:.0f} from the hand at rest; n = trials '
                  'where it happened within the 0.8 s of the trial):')
            for key, name in names:
                xs = [r[key] for r in results[device] if key in r]
                print(f'  {name:54s} {percentiles(xs)}')
            xs = [r['applied_carrying'] for r in results[device] if 'applied_carrying' in r]
            if xs:
                p99 = float(np.percentile(xs, 99))
                print(f'  p99 / {TARGET_MS:.0f} ms target = {p99 / TARGET_MS:.2f}')
    finally:
        probe.executor.shutdown(timeout_sec=1.0)
        probe.node.destroy_node()
        probe.pose_node.destroy_node()
        rclpy.try_shutdown()
        for proc in (base, graph):
            if proc is None:
                continue
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()


if __name__ == '__main__':
    main()
