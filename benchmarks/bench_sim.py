"""Real-time factor of the simulation: bare MuJoCo (reference), SimWorld (PD + gravity
compensation + trajectory/teleop sampling), and the unpaced sim_bridge node publishing every
state topic at 500 Hz over DDS (rclpy, in this process). Physics at 1 kHz.

Usage: python benchmarks/bench_sim.py [--robot jvrc1] [--seconds 5]
Target (issue 3): bridge RTF >= 3 with JVRC1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import mujoco

from lfd_ros.sim.robots import jvrc1_dir
from lfd_ros.sim.world import SimWorld


def rtf_bare(world: SimWorld, seconds: float) -> tuple[float, float]:
    m, d = world.physics.model, world.physics.data
    n = int(seconds / m.opt.timestep)
    t, c = time.perf_counter(), time.process_time()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return seconds / (time.perf_counter() - t), seconds / (time.process_time() - c)


def rtf_world(world: SimWorld, seconds: float) -> tuple[float, float]:
    n = int(seconds / world.physics.timestep)
    t, c = time.perf_counter(), time.process_time()
    for _ in range(n // 2):
        world.step(2)
    return seconds / (time.perf_counter() - t), seconds / (time.process_time() - c)


def rtf_bridge(robot: str, seconds: float, rate: float) -> tuple[float, float]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from lfd_ros.nodes.sim_bridge import SimBridgeNode

    os.environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy.init(args=['bench', '--ros-args', '-p', f'robot:={robot}', '-p',
                     'real_time_factor:=0.0', '-p', f'duration:={seconds}', '-p', f'rate:={rate}'])
    node = SimBridgeNode()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t, c = time.perf_counter(), time.process_time()
    node.run(ex)
    elapsed, cpu = time.perf_counter() - t, time.process_time() - c
    sim = node.world.time
    ex.shutdown(timeout_sec=2.0)
    node.spinner.join(timeout=5.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return sim / elapsed, sim / cpu


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--robot', default='jvrc1' if jvrc1_dir() else 'default')
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--rate', type=float, default=500.0, help='publishing rate (Hz)')
    args = parser.parse_args()
    world = SimWorld(args.robot)
    world.step(200)
    bare = rtf_bare(world, args.seconds)
    world.reset()
    ctl = rtf_world(world, args.seconds)
    bridge = rtf_bridge(args.robot, args.seconds, args.rate)
    print(f'robot {args.robot}: physics 1 kHz, {args.seconds:g} s simulated, load average '
          f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    print('  RTF = simulated s / wall s (and / CPU s of this process, less sensitive to load)')
    print(f'  bare mujoco mj_step (reference): RTF {bare[0]:6.2f} wall, {bare[1]:6.2f} CPU')
    print(f'  SimWorld (PD + gravity comp.):   RTF {ctl[0]:6.2f} wall, {ctl[1]:6.2f} CPU  '
          f'({ctl[1] / bare[1]:.2f} x reference, CPU)')
    print(f'  sim_bridge unpaced, {args.rate:3.0f} Hz pub:  RTF {bridge[0]:6.2f} wall, '
          f'{bridge[1]:6.2f} CPU  '
          f'({bridge[1] / bare[1]:.2f} x reference, CPU; target >= 3 wall: '
          f'{"met" if bridge[0] >= 3 else "NOT met"})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
