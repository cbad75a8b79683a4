"""IK solve time per target (lfd_ros.core.kinematics, damped least squares on Pinocchio).

Two cases on each robot's right arm: cold targets (a random reachable pose, started 0.15 rad
away from its solution) and teleoperation-like targets (10 ms steps along a smooth path, warm
started from the previous solution, as the sim_bridge sees them). Reference, run side by side:
one Pinocchio forward-kinematics + frame-Jacobian evaluation (the cost of one iteration's model
work). Target (issue 3): at most 1 ms per target.

Usage: python benchmarks/bench_ik.py [--n 300]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import pinocchio as pin

from lfd_ros.core.kinematics import Kinematics
from lfd_ros.sim import scene
from lfd_ros.sim.demonstrator import side_grasp_quat
from lfd_ros.sim.robots import jvrc1_dir, load_robot


def bench(name: str, n: int) -> None:
    robot = load_robot(name)
    kin = Kinematics.from_mjcf(scene.robot_xml(robot), ee_frames=robot.ee_site,
                               base_pose=robot.base_pose)
    arm = robot.arms['right']
    idx = kin.joint_indices(arm)
    rng = np.random.default_rng(0)
    q_home = np.zeros(kin.nq)
    cold, ok_cold, iters = [], 0, []
    cpu_cold = 0.0
    for _ in range(n):
        q_true = q_home.copy()
        q_true[idx] = rng.uniform(0.7 * kin.lower[idx], 0.7 * kin.upper[idx])
        pos, quat = kin.fk(q_true, 'right')
        q0 = q_true.copy()
        q0[idx] += rng.normal(0, 0.15, len(idx))
        t, c = time.perf_counter(), time.process_time()
        res = kin.ik('right', pos, quat, q0, joints=arm)
        cold.append(time.perf_counter() - t)
        cpu_cold += time.process_time() - c
        ok_cold += res.success
        iters.append(res.iterations)
    # teleoperation: a 2 s circle of 5 cm radius in front of the robot, 100 Hz targets
    q = kin.ik('right', [0.30, -0.25, 1.15], side_grasp_quat(0.0), q_home, joints=arm,
               max_iterations=300).q
    warm, ok_warm = [], 0
    cpu_warm = 0.0
    for k in range(n):
        a = 2 * np.pi * k / 200
        target = [0.30, -0.25 + 0.05 * np.cos(a), 1.15 + 0.05 * np.sin(a)]
        t, c = time.perf_counter(), time.process_time()
        res = kin.ik('right', target, side_grasp_quat(0.1 * np.sin(a)), q, joints=arm)
        warm.append(time.perf_counter() - t)
        cpu_warm += time.process_time() - c
        ok_warm += res.success
        q = res.q
    fid = kin.model.getFrameId(robot.ee_site['right'])
    runs = []
    for _ in range(5):          # best of 5 batches of 10 n evaluations
        t = time.process_time()
        for _ in range(10 * n):
            pin.computeFrameJacobian(kin.model, kin.data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        runs.append((time.process_time() - t) / (10 * n))
    ref = min(runs)
    c, w = np.array(cold) * 1e3, np.array(warm) * 1e3
    print(f'robot {name} ({kin.nq} joints, 7-joint arm), {n} targets per case')
    print(f'  reference: one FK + frame Jacobian   {ref * 1e3:.4f} ms (CPU, best of 5)')
    cc, cw = cpu_cold / n * 1e3, cpu_warm / n * 1e3
    print('  (wall: median and p95; CPU: mean CPU time per target, robust to a loaded machine)')
    print(f'  cold targets:  wall median {np.median(c):.3f} ms, p95 {np.percentile(c, 95):.3f} ms,'
          f' CPU {cc:.3f} ms; {ok_cold}/{n} reached, mean {np.mean(iters):.1f} iterations '
          f'({cc / (ref * 1e3):.0f} x reference)')
    print(f'  teleop (warm): wall median {np.median(w):.3f} ms, p95 {np.percentile(w, 95):.3f} ms,'
          f' CPU {cw:.3f} ms; {ok_warm}/{n} reached ({cw / (ref * 1e3):.0f} x reference); '
          f'target <= 1 ms (CPU): {"met" if max(cc, cw) <= 1.0 else "NOT met"}')


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--n', type=int, default=300)
    args = parser.parse_args()
    for name in ['default'] + (['jvrc1'] if jvrc1_dir() else []):
        bench(name, args.n)
    return 0


if __name__ == '__main__':
    sys.exit(main())
