"""DMP fit and rollout speed and reproduction error, side by side with movement_primitives.

Same data in the same process: a 7-DoF joint demonstration of 1000 samples (1 s) and a pose
demonstration (position + quaternion) of 1000 samples, 50 basis functions per dimension, rollout
at 1 kHz. Figures are medians over repeated runs (time.perf_counter).

Run: ``python benchmarks/bench_dmp.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from movement_primitives import dmp as mp_dmp
from movement_primitives.dmp import _cartesian_dmp as mp_cart
from movement_primitives.dmp import _dmp as mp_joint

from lfd_ros.core.dmp import DMP, CartesianDMP
from lfd_ros.core.dmp import quaternion as quat

N_SAMPLES = 1000
N_BASIS = 50
N_DIMS = 7
DT = 0.001


def median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def joint_demo(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(N_SAMPLES) * DT
    s = t / t[-1]
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    bump = 4 * mj * (1 - mj)
    y = (rng.uniform(-1, 1, N_DIMS) + rng.uniform(0.5, 2, N_DIMS) * mj[:, None]
         + rng.uniform(-0.4, 0.4, N_DIMS) * (bump * np.sin(2 * np.pi * s))[:, None])
    return t, y


def pose_demo(seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(N_SAMPLES) * DT
    s = t / t[-1]
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    bump = 4 * mj * (1 - mj)
    pos = rng.uniform(-.5, .5, 3) + rng.uniform(-.5, .5, 3) * mj[:, None] + 0.05 * bump[:, None]
    r = rng.normal(size=3)
    r = 1.2 * r / np.linalg.norm(r)
    q = quat.multiply(quat.exp(0.5 * r[None, :] * mj[:, None]), quat.normalize(rng.normal(size=4)))
    return t, np.hstack([pos, q])


def rel_error(y: np.ndarray, ref: np.ndarray) -> float:
    n = min(len(y), len(ref))
    return float(np.max(np.abs(y[:n] - ref[:n]) / np.ptp(ref, axis=0)))


def main() -> None:
    print(f'DMP benchmark: {N_DIMS}-DoF, {N_BASIS} basis functions, {N_SAMPLES} samples, '
          f'rollout dt = {DT * 1e3:.0f} ms')
    t, y = joint_demo()
    ours = DMP(N_BASIS)
    fit_ours = median_time(lambda: ours.fit(t, y), 50)
    roll_ours = median_time(lambda: ours.rollout(dt=DT), 50)
    err_ours = rel_error(ours.rollout(dt=DT).y, y)

    ref = mp_dmp.DMP(n_dims=N_DIMS, execution_time=float(t[-1]), dt=DT,
                     n_weights_per_dim=N_BASIS, int_dt=DT)
    fit_ref = median_time(lambda: ref.imitate(t, y), 20)
    ref.configure(start_y=y[0], goal_y=y[-1])
    roll_ref = median_time(lambda: ref.open_loop(), 20)
    err_ref = rel_error(ref.open_loop()[1], y)
    step = mp_joint.DEFAULT_DMP_STEP_FUNCTION
    print(f'{"":28s}{"lfd_ros":>12s}{"movement_primitives":>22s}{"ratio":>10s}')
    print(f'{"joint fit (ms)":28s}{fit_ours * 1e3:12.3f}{fit_ref * 1e3:22.3f}'
          f'{fit_ref / fit_ours:9.1f}x')
    print(f'{"joint rollout (ms)":28s}{roll_ours * 1e3:12.3f}{roll_ref * 1e3:22.3f}'
          f'{roll_ref / roll_ours:9.1f}x   (theirs: {step})')
    print(f'{"joint reproduction (% rng)":28s}{err_ours * 100:12.3f}{err_ref * 100:22.3f}')

    tp, poses = pose_demo()
    cart = CartesianDMP(N_BASIS)
    cfit_ours = median_time(lambda: cart.fit(tp, poses), 30)
    croll_ours = median_time(lambda: cart.rollout(dt=DT), 30)
    ctr = cart.rollout(dt=DT)
    cerr_pos = rel_error(ctr.position, poses[:, :3])
    cerr_rot = float(np.max(quat.angle_between(ctr.orientation, poses[:, 3:])))
    norm_dev = float(np.max(np.abs(np.linalg.norm(ctr.orientation, axis=1) - 1)))

    cref = mp_dmp.CartesianDMP(execution_time=float(tp[-1]), dt=DT, n_weights_per_dim=N_BASIS,
                               int_dt=DT)
    cfit_ref = median_time(lambda: cref.imitate(tp, poses), 10)
    cref.configure(start_y=poses[0], goal_y=poses[-1])
    croll_ref = median_time(lambda: cref.open_loop(), 10)
    rref = cref.open_loop()[1]
    rerr_pos = rel_error(rref[:, :3], poses[:, :3])
    n = min(len(rref), len(poses))
    rerr_rot = float(np.max(quat.angle_between(rref[:n, 3:], poses[:n, 3:])))
    print(f'{"Cartesian fit (ms)":28s}{cfit_ours * 1e3:12.3f}{cfit_ref * 1e3:22.3f}'
          f'{cfit_ref / cfit_ours:9.1f}x')
    print(f'{"Cartesian rollout (ms)":28s}{croll_ours * 1e3:12.3f}{croll_ref * 1e3:22.3f}'
          f'{croll_ref / croll_ours:9.1f}x   (theirs: '
          f'{mp_cart.DEFAULT_CARTESIAN_DMP_STEP_FUNCTION})')
    print(f'{"Cartesian position (% rng)":28s}{cerr_pos * 100:12.3f}{rerr_pos * 100:22.3f}')
    print(f'{"Cartesian rotation (rad)":28s}{cerr_rot:12.5f}{rerr_rot:22.5f}'
          f'   (demo rotates 1.2 rad; our |q| - 1 max {norm_dev:.1e})')
    targets = [('joint fit <= 5 ms', fit_ours <= 5e-3),
               ('joint rollout <= 5 ms', roll_ours <= 5e-3),
               ('joint rollout >= 3x movement_primitives', roll_ref / roll_ours >= 3),
               ('Cartesian rollout >= 5x movement_primitives', croll_ref / croll_ours >= 5),
               ('reproduction error <= 1% of range', err_ours <= 0.01 and cerr_pos <= 0.01)]
    for name, ok in targets:
        print(f'target {name}: {"met" if ok else "NOT met"}')


if __name__ == '__main__':
    main()
