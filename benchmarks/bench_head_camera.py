"""CPU cost of sim_bridge's head camera (issue 15: "measure its CPU cost").

Runs sim_bridge (default humanoid, real time, state at 500 Hz) for ``--seconds`` s of wall time
without the camera and then with it (``camera_rate`` Hz, ``--size``), with a subscriber on the
raw and the compressed image (so both are produced), and reports the bridge process's CPU time
(user + system, from /proc) per wall second in each case, their difference per camera frame, and
the frames received. Reference: the same bridge without the camera.

Run: ``. ./lfd_env.sh && python benchmarks/bench_head_camera.py [--seconds 15] [--rate 15]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MUJOCO_GL', 'egl')


def cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run(camera_rate: float, size: tuple[int, int], seconds: float) -> tuple[float, int]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import CompressedImage, Image, JointState
    args = [sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args', '-p',
            f'camera_rate:={camera_rate}', '-p', f'camera_width:={size[0]}', '-p',
            f'camera_height:={size[1]}']
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('bench_head_camera')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    frames = {'n': 0, 'js': 0}
    node.create_subscription(Image, '/lfd/head_camera/image_raw',
                             lambda m: frames.__setitem__('n', frames['n'] + 1), 5)
    node.create_subscription(CompressedImage, '/lfd/head_camera/image_raw/compressed',
                             lambda m: None, 5)
    node.create_subscription(JointState, '/joint_states',
                             lambda m: frames.__setitem__('js', frames['js'] + 1), 10)
    try:
        deadline = time.monotonic() + 120
        while frames['js'] < 50 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 2.0          # warm up (discovery, first frames)
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        c0, t0, n0 = cpu_seconds(proc.pid), time.monotonic(), frames['n']
        while time.monotonic() - t0 < seconds:
            ex.spin_once(timeout_sec=0.05)
        c1, t1 = cpu_seconds(proc.pid), time.monotonic()
        return (c1 - c0) / (t1 - t0), frames['n'] - n0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        proc.terminate()
        proc.wait(20)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=15.0)
    ap.add_argument('--rate', type=float, default=15.0)
    ap.add_argument('--size', nargs=2, type=int, default=[320, 240])
    args = ap.parse_args()
    base, _ = run(0.0, tuple(args.size), args.seconds)
    cam, frames = run(args.rate, tuple(args.size), args.seconds)
    fps = frames / args.seconds
    print(f'sim_bridge CPU without camera: {base:.2f} cores; with the {args.size[0]}x'
          f'{args.size[1]} head camera at {args.rate:g} Hz: {cam:.2f} cores '
          f'({fps:.1f} frames/s received); camera cost {cam - base:+.2f} cores = '
          f'{(cam - base) / max(fps, 1e-9) * 1e3:.1f} ms CPU per frame; ratio to the '
          f'reference {cam / base:.2f}')
    print('uptime:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())


if __name__ == '__main__':
    main()
