"""Benchmark: scoring 9 demonstrations x every JVRC1-like feature (~200) x 10-20 s at 100 Hz.

Target (issue 5): at most 10 s wall on 2 cores for FeatureScorer.fit (DTW of the 36 pairs of
demonstrations for every feature, aligned correlations, p-values, weighted scores). Also times
both selections. Run: ``python benchmarks/bench_scoring.py [--jobs 2] [--backends auto numpy]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dtw import c_available
from lfd_ros.core.scoring import FeatureScorer
from lfd_ros.core.selection import permutation_selection, threshold_selection

JOINTS = [f'{side}_{j}' for side in 'RL' for j in (
    'HIP_P', 'HIP_R', 'HIP_Y', 'KNEE', 'ANKLE_R', 'ANKLE_P', 'SHOULDER_P', 'SHOULDER_R',
    'SHOULDER_Y', 'ELBOW_P', 'ELBOW_Y', 'WRIST_R', 'WRIST_Y', 'UTHUMB', 'LTHUMB', 'UINDEX',
    'LINDEX', 'ULITTLE', 'LLITTLE')] + ['WAIST_Y', 'WAIST_P', 'WAIST_R', 'NECK_Y', 'NECK_R',
                                        'NECK_P']


def feature_names() -> list[str]:
    names = [f'joint/{j}/{k}' for j in JOINTS for k in ('position', 'velocity', 'effort')]
    names += [f'wrench/{s}/{c}' for s in ('right_hand', 'left_hand', 'right_foot', 'left_foot')
              for c in ('force_x', 'force_y', 'force_z', 'torque_x', 'torque_y', 'torque_z')]
    names += [f'imu/orientation_{c}' for c in 'wxyz']
    names += [f'imu/{k}_{c}' for k in ('angular_velocity', 'linear_acceleration') for c in 'xyz']
    for hand in ('right', 'left'):
        names += [f'{hand}_hand/position_{c}' for c in 'xyz']
        names += [f'{hand}_hand/orientation_{c}' for c in 'wxyz']
        names += [f'{hand}_hand/{k}_{c}' for k in ('linear_velocity', 'angular_velocity')
                  for c in 'xyz']
        names += [f'{hand}_hand/gripper_opening', f'{hand}_hand/grip_force']
    names += [f'object/position_{c}' for c in 'xyz'] + [f'object/orientation_{c}' for c in 'wxyz']
    return names


def synthetic_task(n_demos: int = 9, *, rate: float = 100.0, seed: int = 0,
                   duration: tuple[float, float] = (10.0, 20.0)) -> list[Demonstration]:
    """Demonstrations whose features are shared shapes under time warps, still, or noise.

    The kind of each feature is in ``demo.outcome['kinds']`` (the known answer).
    """
    rng = np.random.default_rng(seed)
    names = feature_names()
    kinds = rng.choice(['template', 'still', 'walk', 'noise'], size=len(names),
                       p=[0.35, 0.35, 0.15, 0.15])
    freqs = rng.uniform(0.5, 3.0, size=len(names))
    phases = rng.uniform(0, 2 * np.pi, size=len(names))
    demos = []
    for k in range(n_demos):
        n = int(rng.uniform(*duration) * rate)
        knots = np.concatenate([[0], np.cumsum(rng.uniform(0.6, 1.4, size=6))])
        u = np.interp(np.linspace(0, knots[-1], n), knots, np.linspace(0, 1, 7))
        x = np.empty((n, len(names)))
        for f, kind in enumerate(kinds):
            if kind == 'template':
                x[:, f] = np.sin(2 * np.pi * freqs[f] * u + phases[f]) + (u > 0.4) * (u < 0.7)
                x[:, f] += 0.05 * rng.standard_normal(n)
            elif kind == 'still':
                x[:, f] = 0.3 + 1e-4 * rng.standard_normal(n)
            elif kind == 'walk':
                x[:, f] = np.cumsum(rng.standard_normal(n)) * 0.01
            else:
                x[:, f] = rng.standard_normal(n)
        demos.append(Demonstration(name=f'demo_{k}', task='bench', robot='jvrc1',
                                   t=np.arange(n) / rate, features=x, feature_names=names,
                                   outcome={'kinds': dict(zip(names, kinds.tolist(),
                                                              strict=False))}))
    return demos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--backends', nargs='+', default=['auto', 'numpy'])
    parser.add_argument('--band', type=float, default=0.1)
    args = parser.parse_args()
    demos = synthetic_task()
    lengths = [d.n_samples for d in demos]
    print(f'bench_scoring: {len(demos)} demos x {demos[0].n_features} features, '
          f'{min(lengths) / 100:.1f}-{max(lengths) / 100:.1f} s at 100 Hz, band {args.band}, '
          f'{args.jobs} thread(s), {os.cpu_count()} CPU(s), load {os.getloadavg()[0]:.2f}')
    print(f'  c backend available: {c_available()}')
    target = 10.0
    scorer = None
    for backend in args.backends:
        t0, c0 = time.perf_counter(), time.process_time()
        scorer = FeatureScorer(band=args.band, backend=backend, n_jobs=args.jobs).fit(demos)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f'  FeatureScorer.fit backend={backend:<6} wall {wall:7.2f} s  cpu {cpu:7.2f} s  '
              f'target {target:.0f} s: ratio {wall / target:.2f} '
              f'({"met" if wall <= target else "NOT met"})')
    assert scorer is not None
    s = scorer.scores_
    t0 = time.perf_counter()
    sel = threshold_selection(s)
    t_thr = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    perm = permutation_selection(s, scorer.demos_, n_surrogates=20, seed=0, n_jobs=args.jobs)
    t_perm, c_perm = time.perf_counter() - t0, time.process_time() - c0
    kinds = demos[0].outcome['kinds']
    relevant = {n for n, k in kinds.items() if k == 'template'}

    def quality(features: tuple[str, ...]) -> str:
        hit = len(relevant & set(features))
        return (f'{len(features)} features, precision {hit / max(1, len(features)):.2f}, '
                f'recall {hit / len(relevant):.2f} (known answer: {len(relevant)} templates)')

    print(f'  threshold selection (T = 0.9): {t_thr * 1e3:.1f} ms, {quality(sel.features)}')
    print(f'  permutation selection (20 surrogates, 10 Hz, q = 0.05, all 36 pairs): wall '
          f'{t_perm:.2f} s cpu {c_perm:.2f} s, '
          f'{quality(perm.features)}')


if __name__ == '__main__':
    main()
