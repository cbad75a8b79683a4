"""Recorder under the full sensor load of the simulated humanoid, over real DDS.

Load (published from a separate process, QoS as the sim bridge: reliable, depth 10, paced on a
1 kHz monotonic tick): JointState of 44 joints at 1 kHz, 4 WrenchStamped at 1 kHz, Imu at 1 kHz,
2 PoseStamped and 2 TwistStamped at 500 Hz — 8 000 messages/s on 11 topics.

The recorder node runs as ``python -m lfd_ros.nodes.recorder`` in its own process; this process
starts and stops the recording through the services. Printed for each run (without and with zstd
chunk compression):

- recorded / published per topic and in total (target 100 %), and the recorder's own drop count;
- the recorder's CPU while recording, from ``/proc/<pid>/stat`` (utime + stime), in % of one core
  (target < 50 %);
- the bag size per minute of recording.

Reference, same load, same machine, run side by side: ``bare``, a minimal rclpy process with the
same raw subscriptions and executor that only counts messages (no queue, no bag) — the cost of
receiving 8 000 msgs/s in rclpy at all; the recorder's CPU is printed as a ratio of it.

``--pub-depth N`` sets the load publishers' history depth (default 1000, the sim bridge's
``history_depth``). With a reliable KEEP_LAST writer of depth 10 (10 ms at 1 kHz), samples the
recorder process has not acknowledged in time are overwritten on the publisher's side when the
machine is overloaded; the recorder sees them as sequence gaps and counts them (recorded +
dropped = published in the runs so far; 97.96 % recorded in one such run).

Run: ``python benchmarks/bench_recorder.py`` (60 s per run) or ``--duration 20``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
TICK = os.sysconf('SC_CLK_TCK')
SENSORS = ('right_hand', 'left_hand', 'right_foot', 'left_foot')
PUB_DEPTH = [1000]


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, from /proc/<pid>/stat."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def load_topics() -> list[tuple[str, str, int]]:
    """(topic, type, every n-th 1 kHz tick) of the benchmark load."""
    from lfd_ros import topics
    out = [(topics.JOINT_STATES, 'sensor_msgs/msg/JointState', 1)]
    out += [(topics.wrench(s), 'geometry_msgs/msg/WrenchStamped', 1) for s in SENSORS]
    out += [(topics.IMU, 'sensor_msgs/msg/Imu', 1)]
    out += [(topics.hand_pose(h), 'geometry_msgs/msg/PoseStamped', 2) for h in topics.HANDS]
    out += [(topics.hand_twist(h), 'geometry_msgs/msg/TwistStamped', 2) for h in topics.HANDS]
    return out


# -- the publisher process -----------------------------------------------------------------
def publish(duration: float, depth: int) -> None:
    import rclpy

    from lfd_ros.nodes.recorder_streams import import_message
    rclpy.init()
    node = rclpy.create_node('bench_recorder_load')
    pubs = []
    for topic, msgtype, every in load_topics():
        cls = import_message(msgtype)
        msg = cls()
        if msgtype.endswith('JointState'):
            msg.name = [f'JOINT_{i:02d}_NAME' for i in range(44)]
            msg.position = [0.1] * 44
            msg.velocity = [0.2] * 44
            msg.effort = [0.3] * 44
        pubs.append((topic, node.create_publisher(cls, topic, depth), msg, every))
    deadline = time.monotonic() + 20.0
    while any(p.get_subscription_count() == 0 for _, p, _, _ in pubs):
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return
        time.sleep(0.05)
    time.sleep(1.0)  # let the subscriptions' discovery settle on both sides
    print('ready', flush=True)
    sys.stdin.readline()  # 'go' from the driver, once it started the recording
    # sensor-like values (a smooth random walk plus noise, 1 s of distinct samples) so that the
    # compressed size is not that of constant messages
    import numpy as np
    rng = np.random.default_rng(0)
    walk = (np.cumsum(rng.normal(0, 1e-3, (1000, 3, 44)), axis=0)
            + rng.normal(0, 1e-5, (1000, 3, 44)))
    pool = [(w[0].tolist(), w[1].tolist(), w[2].tolist()) for w in walk]
    force = (np.cumsum(rng.normal(0, 1e-2, (1000, 3)), axis=0)
             + rng.normal(0, 1e-3, (1000, 3))).tolist()
    joint_msg = next(m for t, _, m, _ in pubs if t.endswith('joint_states'))
    wrench_msgs = [m for t, _, m, _ in pubs if '/wrench/' in t]
    counts = {t: 0 for t, _, _, _ in pubs}
    clock = node.get_clock()
    t0 = time.monotonic()
    k = 0
    late = 0
    while True:
        target = t0 + k * 1e-3
        now = time.monotonic()
        if target - t0 >= duration:
            break
        if target > now:
            time.sleep(target - now)
        elif now - target > 5e-3:
            late += 1
        stamp = clock.now().to_msg()
        joint_msg.position, joint_msg.velocity, joint_msg.effort = pool[k % 1000]
        for w in wrench_msgs:
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = force[k % 1000]
        for topic, pub, msg, every in pubs:
            if k % every == 0:
                msg.header.stamp = stamp
                pub.publish(msg)
                counts[topic] += 1
        k += 1
    elapsed = time.monotonic() - t0
    time.sleep(0.5)
    print(json.dumps({'counts': counts, 'elapsed': elapsed, 'late_ticks': late}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


# -- the bare reference subscriber -----------------------------------------------------------
def bare(duration: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile

    from lfd_ros.nodes.recorder_streams import import_message
    rclpy.init()
    node = rclpy.create_node('bench_recorder_bare')
    counts: dict[str, int] = {}
    for topic, msgtype, _ in load_topics():
        counts[topic] = 0

        def callback(data: bytes, info: dict[str, int], topic: str = topic) -> None:
            counts[topic] += 1
        node.create_subscription(import_message(msgtype), topic, callback,
                                 QoSProfile(depth=2000), raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.readline(), done.set()), daemon=True).start()
    end = time.monotonic() + duration
    while time.monotonic() < end and not done.is_set():
        executor.spin_once(timeout_sec=0.1)
    print(json.dumps({'counts': counts}), flush=True)


# -- the driver ------------------------------------------------------------------------------
class Driver:
    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from lfd_msgs.msg import RecorderStatus
        from lfd_msgs.srv import StartRecording, StopRecording

        from lfd_ros import topics
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('bench_recorder_driver')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.start_cli = self.node.create_client(StartRecording, topics.RECORDER_START)
        self.stop_cli = self.node.create_client(StopRecording, topics.RECORDER_STOP)
        self.StartRecording, self.StopRecording = StartRecording, StopRecording
        self.status: list[Any] = []
        self.node.create_subscription(RecorderStatus, topics.RECORDER_STATUS,
                                      self.status.append, 10)

    def settle(self, timeout: float = 15.0) -> None:
        """Spin until the recorder's message count stops growing for 1.5 s."""
        deadline = time.monotonic() + timeout
        last, since = -1, time.monotonic()
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            n = self.status[-1].messages if self.status else -1
            if n != last:
                last, since = n, time.monotonic()
            elif time.monotonic() - since > 1.5:
                return

    def call(self, client: Any, request: Any, timeout: float = 60.0) -> Any:
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise TimeoutError('recorder service not available')
            self.executor.spin_once(timeout_sec=0.05)
        future = client.call_async(request)
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError('no response from the recorder')
            self.executor.spin_once(timeout_sec=0.05)
        return future.result()

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.shutdown()


def child(args: list[str], log: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE,
                            stdin=subprocess.PIPE, stderr=log.open('w'), text=True, cwd=ROOT)


def go(pub: subprocess.Popen[str], duration: float) -> dict[str, Any]:
    """Wait for the publisher's 'ready', let it publish, return its counts."""
    assert pub.stdout is not None and pub.stdin is not None
    line = pub.stdout.readline()
    if line.strip() != 'ready':
        raise RuntimeError(f'load publisher failed: {line!r}')
    return {}


def finish(pub: subprocess.Popen[str], duration: float) -> dict[str, Any]:
    assert pub.stdin is not None
    pub.stdin.write('go\n')
    pub.stdin.flush()
    out, _ = pub.communicate(timeout=duration + 60)
    return dict(json.loads(out.strip().splitlines()[-1]))


def run_recorder(driver: Driver, duration: float, compress: bool, work: Path) -> dict[str, Any]:
    root = work / ('zstd' if compress else 'plain')
    log = work / f'recorder-{root.name}.log'
    rec = subprocess.Popen([sys.executable, '-m', 'lfd_ros.nodes.recorder', '--ros-args',
                            '-p', f'bag_root:={root}', '-p', f'compress:={compress}'],
                           stdout=log.open('w'), stderr=subprocess.STDOUT, cwd=ROOT)
    try:
        # the recorder subscribes, at the start, to what it finds on the graph: start the load
        # first, let it be discovered, then start recording, then let the load publish
        pub = child([__file__, '--publish', str(duration), '--pub-depth', str(PUB_DEPTH[0])],
                    work / 'publisher.log')
        deadline = time.monotonic() + 30
        wanted = {t for t, _, _ in load_topics()}
        while not wanted <= {t for t, _ in driver.node.get_topic_names_and_types()}:
            if time.monotonic() > deadline:
                raise TimeoutError('the load topics did not appear on the graph')
            driver.executor.spin_once(timeout_sec=0.1)
        res = driver.call(driver.start_cli, driver.StartRecording.Request(task='bench'))
        if not res.success:
            raise RuntimeError(res.message)
        go(pub, duration)
        cpu0, t0 = cpu_seconds(rec.pid), time.monotonic()
        published = finish(pub, duration)
        driver.settle()  # the last messages in flight
        cpu1, t1 = cpu_seconds(rec.pid), time.monotonic()
        res = driver.call(driver.stop_cli, driver.StopRecording.Request())
        if not res.success:
            raise RuntimeError(res.message)
    finally:
        rec.terminate()
        rec.wait(30)
    bag = Path(res.bag_path)
    size = sum(f.stat().st_size for f in bag.iterdir() if f.is_file())
    recorded = dict(zip(res.topics, res.message_counts, strict=False))
    return {'published': published, 'recorded': recorded, 'dropped': int(res.dropped),
            'load': os.getloadavg()[0],
            'cpu': (cpu1 - cpu0) / (t1 - t0), 'size_per_min': size / published['elapsed'] * 60,
            'bag': bag, 'duration': res.duration}


def run_bare(duration: float, work: Path) -> dict[str, Any]:
    sub = child([__file__, '--bare', str(duration + 120)], work / 'bare.log')
    time.sleep(2.0)
    pub = child([__file__, '--publish', str(duration), '--pub-depth', str(PUB_DEPTH[0])],
                work / 'publisher.log')
    go(pub, duration)
    cpu0, t0 = cpu_seconds(sub.pid), time.monotonic()
    published = finish(pub, duration)
    time.sleep(3.0)  # the last messages in flight
    cpu1, t1 = cpu_seconds(sub.pid), time.monotonic()
    got, _ = sub.communicate('stop\n', timeout=duration + 60)
    return {'published': published, 'load': os.getloadavg()[0],
            'recorded': json.loads(got.strip().splitlines()[-1])['counts'],
            'cpu': (cpu1 - cpu0) / (t1 - t0)}


def report(name: str, r: dict[str, Any]) -> None:
    pub, rec = r['published']['counts'], r['recorded']
    total_p, total_r = sum(pub.values()), sum(rec.get(t, 0) for t in pub)
    print(f'-- {name} (load average {r["load"]:.1f})')
    print(f'   published {total_p} messages in {r["published"]["elapsed"]:.1f} s '
          f'({total_p / r["published"]["elapsed"]:.0f} msg/s, '
          f'{r["published"]["late_ticks"]} ticks > 5 ms late)')
    worst = min(pub, key=lambda t: rec.get(t, 0) / max(pub[t], 1))
    print(f'   recorded / published: {total_r} / {total_p} = {100 * total_r / total_p:.3f} % '
          f'(target 100 %); worst topic {worst}: {rec.get(worst, 0)} / {pub[worst]}')
    if 'dropped' in r:
        print(f'   drops counted by the recorder (publisher sequence gaps + backlog): '
              f'{r["dropped"]}')
    print(f'   CPU: {100 * r["cpu"]:.1f} % of one core (target < 50 %)')
    if 'size_per_min' in r:
        print(f'   bag size: {r["size_per_min"] / 1e6:.1f} MB per minute')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='seconds per run')
    parser.add_argument('--pub-depth', type=int, default=1000,
                        help="history depth of the load publishers (1000: the sim bridge's "
                             'default history_depth)')
    parser.add_argument('--publish', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--bare', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--keep', action='store_true', help='keep the bags')
    args = parser.parse_args()
    if args.publish is not None:
        publish(args.publish, args.pub_depth)
        return 0
    if args.bare is not None:
        bare(args.bare)
        return 0
    PUB_DEPTH[0] = args.pub_depth
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    work = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    print(f'bench_recorder: {args.duration:.0f} s per run, 8000 msg/s on 11 topics, '
          f'publisher depth {args.pub_depth}, {os.cpu_count()} cores (shared), '
          f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}')
    driver = Driver()
    try:
        results = {}
        for compress in (False, True):
            name = f'recorder, {"zstd chunks" if compress else "no compression"}'
            results[name] = run_recorder(driver, args.duration, compress, work)
            report(name, results[name])
        ref = run_bare(args.duration, work)
        report('reference: bare rclpy raw subscriber, counting only', ref)
        for name, r in results.items():
            print(f'ratio CPU {name} / bare reference: {r["cpu"] / ref["cpu"]:.2f}')
        plain = results['recorder, no compression']['size_per_min']
        zstd = results['recorder, zstd chunks']['size_per_min']
        print(f'ratio bag size zstd / none: {zstd / plain:.3f}')
    finally:
        driver.close()
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f'bags kept in {work}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
