"""ROS 2 transport between two processes over Fast DDS (issue 2's figures).

1. Service round trip: 1000 calls of ``/lfd/health`` (lfd_msgs/GetHealth, served by the real
   ``lfd_monitor`` node in its own process), median and p99, side by side with the reference: a
   bare std_srvs/Trigger service in its own process (rclpy's floor for a service call).
2. Streaming: sensor_msgs/JointState with 44 joints at 1 kHz for 10 s from another process;
   received / sent, against the target of 100 %.

Run: ``. ./lfd_env.sh && python benchmarks/bench_ros_transport.py [--calls N] [--seconds S]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

TRIGGER_SERVER = """
import rclpy
from rclpy.node import Node
from std_srvs.srv import Trigger
rclpy.init()
node = Node("bench_trigger_server")
def cb(req, res):
    res.success = True
    res.message = "ok"
    return res
node.create_service(Trigger, "/bench/trigger", cb)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""

JOINT_PUBLISHER = """
import sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64
rate, seconds, n_joints = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
rclpy.init()
node = Node("bench_joint_publisher")
pub = node.create_publisher(JointState, "/bench/joint_states", QoSProfile(depth=1000))
done = node.create_publisher(UInt64, "/bench/sent", QoSProfile(depth=10))
deadline = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.01)
msg = JointState()
msg.name = [f"J{i}" for i in range(n_joints)]
period = 1.0 / rate
start = time.monotonic()
sent = 0
while sent < int(rate * seconds):
    target = start + sent * period
    now = time.monotonic()
    if target > now:
        time.sleep(target - now)
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.position = [0.001 * sent] * n_joints
    msg.velocity = [0.0] * n_joints
    msg.effort = [0.0] * n_joints
    pub.publish(msg)
    sent += 1
elapsed = time.monotonic() - start
for _ in range(20):
    done.publish(UInt64(data=sent))
    time.sleep(0.05)
print(f"published {sent} in {elapsed:.2f} s", flush=True)
"""


def spin_until(node: object, predicate: object, timeout: float) -> bool:
    import rclpy

    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.01)
    return True


def round_trips(node: object, client: object, request: object, calls: int) -> np.ndarray:
    import rclpy

    if not spin_until(node, client.service_is_ready, 20):
        msg = f'service {client.srv_name} did not appear'
        raise RuntimeError(msg)
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        future = client.call_async(request)
        while not future.done():
            rclpy.spin_once(node, timeout_sec=0.01)
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e3


def bench_services(calls: int) -> None:
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from lfd_msgs.srv import GetHealth

    from lfd_ros import topics

    procs = [subprocess.Popen([sys.executable, '-m', 'lfd_ros.nodes.monitor']),
             subprocess.Popen([sys.executable, '-c', TRIGGER_SERVER])]
    try:
        node = Node('bench_service_client')
        ours = round_trips(node, node.create_client(GetHealth, topics.HEALTH),
                           GetHealth.Request(), calls)
        ref = round_trips(node, node.create_client(Trigger, '/bench/trigger'),
                          Trigger.Request(), calls)
        node.destroy_node()
    finally:
        for p in procs:
            p.terminate()
            p.wait(10)
    print(f'service round trip, {calls} calls between two processes (ms):')
    for name, t in (('lfd_monitor /lfd/health (GetHealth)', ours),
                    ('reference: bare std_srvs/Trigger', ref)):
        print(f'  {name:38s} median {np.median(t):7.3f}  p99 {np.percentile(t, 99):7.3f}'
              f'  max {t.max():7.3f}')
    print(f'  ratio ours/reference: median {np.median(ours) / np.median(ref):.2f}x, '
          f'p99 {np.percentile(ours, 99) / np.percentile(ref, 99):.2f}x')


def bench_stream(seconds: float, rate: float = 1000.0, n_joints: int = 44) -> None:
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import UInt64

    node = Node('bench_joint_subscriber')
    received: list[int] = []
    sent: list[int] = []
    node.create_subscription(JointState, '/bench/joint_states',
                             lambda m: received.append(len(m.position)), QoSProfile(depth=1000))
    node.create_subscription(UInt64, '/bench/sent', lambda m: sent.append(m.data),
                             QoSProfile(depth=10))
    pub = subprocess.Popen([sys.executable, '-c', JOINT_PUBLISHER, str(rate), str(seconds),
                            str(n_joints)], stdout=subprocess.PIPE, text=True)
    try:
        ok = spin_until(node, lambda: bool(sent), seconds + 40)
        spin_until(node, lambda: len(received) >= (sent[0] if sent else 0), 2)
    finally:
        out, _ = pub.communicate(timeout=30)
    node.destroy_node()
    if not ok:
        print('streaming: the publisher did not finish')
        return
    total = sent[0]
    print(f'JointState, {n_joints} joints at {rate:.0f} Hz for {seconds:.0f} s, two processes:')
    print(f'  publisher: {out.strip()}')
    print(f'  received / sent: {len(received)} / {total} = {100 * len(received) / total:.2f} % '
          f'(target 100 %)')
    assert all(n == n_joints for n in received)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=1000)
    parser.add_argument('--seconds', type=float, default=10.0)
    args = parser.parse_args()
    import rclpy

    rclpy.init()
    try:
        bench_services(args.calls)
        bench_stream(args.seconds)
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
