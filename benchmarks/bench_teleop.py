"""Teleoperation latency with the graph running (issue 15's target: command to applied target
<= 20 ms at p99).

Starts the whole graph with the device node (``lfd launch launch/teleop.launch.yaml``: monitor,
sim_bridge at real time, recorder, segmenter, feature_scorer, skill_server, lfd_teleop_device),
starts a recording (the recorder writes every sim topic meanwhile), and then, ``--trials`` times,
with the hand at rest, publishes a ``sensor_msgs/Joy`` sample (deadman held, left stick pushed,
alternately +x and -x) and keeps the stick there for 0.3 s at 50 Hz, then releases it. Per trial:

- command -> target: from publishing the first Joy sample to receiving the first
  ``/lfd/teleop/right_hand/target`` after it (Joy -> lfd_teleop_device -> DDS);
- command -> hand moving: to the first ``/lfd/right_hand/twist`` from sim_bridge with the hand's
  velocity along the command above 5 mm/s (the target applied by IK in the sim loop, the PD
  control and one physics response, and the state back over DDS).

Reference: the 20 ms target. Run: ``. ./lfd_env.sh && python benchmarks/bench_teleop.py``
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = Path(__file__).resolve().parents[1]
TARGET_MS = 20.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--trials', type=int, default=60)
    args = ap.parse_args()
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from lfd_msgs.srv import StartRecording, StopRecording
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import Joy

    tmp = Path(tempfile.mkdtemp(prefix='bench_teleop_'))
    graph = subprocess.Popen(
        [sys.executable, '-m', 'lfd_ros.cli', 'launch', 'launch/teleop.launch.yaml',
         '--log-dir', str(tmp / 'logs'), '--set', f'recorder.bag_root={tmp / "bags"}',
         '--set', f'segmenter.bag_roots=[{tmp / "bags"}]',
         '--set', f'feature_scorer.bag_roots=[{tmp / "bags"}]',
         '--set', f'skill_server.bag_roots=[{tmp / "bags"}]',
         '--set', f'skill_server.library={tmp / "library.sqlite"}'],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('bench_teleop')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    state: dict[str, list[float]] = {'target': [], 'twist': []}
    vx: list[tuple[float, float]] = []
    node.create_subscription(PoseStamped, '/lfd/teleop/right_hand/target',
                             lambda m: state['target'].append(time.perf_counter()), 50)

    def twist(m: TwistStamped) -> None:
        vx.append((time.perf_counter(), m.twist.linear.x))
        del vx[:-2000]
    node.create_subscription(TwistStamped, '/lfd/right_hand/twist', twist, 100)
    joy = node.create_publisher(Joy, '/joy', 10)
    start = node.create_client(StartRecording, '/lfd/recorder/start')
    stop = node.create_client(StopRecording, '/lfd/recorder/stop')

    def spin(seconds: float) -> None:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.001)

    def call(client: object, req: object) -> object:
        fut = client.call_async(req)  # type: ignore[attr-defined]
        while not fut.done():
            ex.spin_once(timeout_sec=0.01)
        return fut.result()
    try:
        deadline = time.monotonic() + 180
        while not (vx and joy.get_subscription_count() and start.service_is_ready()):
            if time.monotonic() > deadline or graph.poll() is not None:
                sys.exit(f'the graph did not come up (logs in {tmp / "logs"})')
            spin(0.1)
        spin(3.0)
        print('recording:', call(start, StartRecording.Request(task='bench_teleop')).bag_path)
        to_target, to_motion = [], []
        for k in range(args.trials):
            sign = 1.0 if k % 2 == 0 else -1.0
            axes = [0.0] * 8
            axes[1] = sign
            buttons = [0] * 8
            buttons[4] = 1
            state['target'].clear()
            t0 = time.perf_counter()
            end = t0 + 0.3
            moved = None
            while time.perf_counter() < end:
                joy.publish(Joy(axes=axes, buttons=buttons))
                t_next = time.perf_counter() + 0.02
                while time.perf_counter() < t_next:
                    ex.spin_once(timeout_sec=0.001)
                    if moved is None:
                        for t, v in vx[-50:]:
                            if t > t0 and sign * v > 0.005:
                                moved = t
                                break
            first = [t for t in state['target'] if t >= t0]
            if first:
                to_target.append((first[0] - t0) * 1e3)
            if moved is not None:
                to_motion.append((moved - t0) * 1e3)
            joy.publish(Joy(axes=[0.0] * 8, buttons=[0] * 8))
            spin(0.5)
        call(stop, StopRecording.Request())
        for name, xs in (('command -> target (DDS, lfd_teleop_device)', to_target),
                         ('command -> hand moving (sim_bridge applied it)', to_motion)):
            a = np.asarray(xs)
            if not len(a):
                print(f'{name}: no sample')
                continue
            p99 = float(np.percentile(a, 99))
            print(f'{name}: n={len(a)}/{args.trials} median {np.median(a):.1f} ms, '
                  f'p99 {p99:.1f} ms, max {a.max():.1f} ms; p99 / {TARGET_MS:.0f} ms target '
                  f'= {p99 / TARGET_MS:.2f}')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        graph.send_signal(signal.SIGINT)
        try:
            graph.wait(30)
        except subprocess.TimeoutExpired:
            graph.kill()
    print('uptime:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())


if __name__ == '__main__':
    main()
