"""A second task through the same pipeline (issue 18): the box push, learned without ground truth.

1. ``--demos`` (9) scripted demonstrations of ``--task`` (default ``box_push``,
   lfd_ros.sim.tasks) at seeded random poses inside its demonstrated range, recorded as a bag
   would record them (lfd_ros.sim.person_demo: sensors only; configurations, phases and
   outcomes held aside for scoring).
2. Feature scoring (lfd_ros.core.scoring, DTW + weighted correlation) of the recordings: the
   top-ranked features are printed.
3. The task is learned by the same code as the stick grasp: bocpd segmentation of the hand
   position (no ground truth), task parameters perceived from the object's pose (contact onset
   and the end of its motion), frames chosen from data.
4. It is executed for ``--inside`` (20) new poses inside the demonstrated range through the
   skill server's execution logic (lfd_ros.sim.runner.run_execution) and judged by the task's
   own success criterion (lfd_ros.sim.tasks.box_push.PushMonitor: the box on the goal line
   within 2 cm, not lifted, upright, let go).

Target (issue 18): inside >= 18/20; the line prints the ratio against it.

Run: ``python benchmarks/bench_task2.py [--task box_push] [--demos 9] [--inside 20] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from lfd_ros.core.metrics import f_measure
from lfd_ros.core.scoring import score_features
from lfd_ros.core.skills.learning import POSE_FEATURES, bocpd_changepoints, learn_task
from lfd_ros.core.skills.planner import TaskPlanner
from lfd_ros.sim.person_demo import record_person_demo
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.runner import run_execution
from lfd_ros.sim.tasks import get_task
from lfd_ros.sim.world import SimWorld

TARGET = 18 / 20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--task', default='box_push')
    parser.add_argument('--robot', default='default')
    parser.add_argument('--demos', type=int, default=9)
    parser.add_argument('--inside', type=int, default=20)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    spec = get_task(args.task)
    robot = load_robot(args.robot)
    world = SimWorld(robot, spec.scene(robot))
    hand = world.robot.grasp_hand
    t0 = time.perf_counter()
    runs = []
    for cfg in spec.random_configs(world.scene, args.demos, seed=args.seed):
        run = record_person_demo(world, cfg, style='scripted', spec=spec,
                                 rng=np.random.default_rng([args.seed, cfg.seed]))
        runs.append(run)
        print(f'  demonstration {cfg.demo_id}: {"ok  " if run.outcome.success else "FAIL"} '
              f'{run.outcome.message}', flush=True)
    assert all(r.demo.phases is None and not r.demo.parameters for r in runs)
    kept = [r for r in runs if r.outcome.success]
    demos = [r.demo for r in kept]
    t_rec = time.perf_counter() - t0
    top = score_features(demos).ranked_names()[:6]
    print(f'  top-ranked features: {top}', flush=True)
    feats = [f'{hand}_hand/{f}' for f in POSE_FEATURES[:3]]
    t1 = time.perf_counter()
    cps = bocpd_changepoints(demos, feats)
    task = learn_task(demos, hand=hand, changepoints=cps)
    t_learn = time.perf_counter() - t1
    f1 = [f_measure({0: r.truth_changepoints()}, c, margin=int(round(0.25 * (r.demo.rate or 100))))
          for r, c in zip(kept, cps, strict=False)]
    print(f'  learned {len(task.skills)} skills: ' + ', '.join(
        f'{s.name.split("/")[1]}[{s.frame}]' for s in task.skills), flush=True)
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    ok = 0
    configs = spec.random_configs(world.scene, args.inside, seed=args.seed + 100)
    t2 = time.perf_counter()
    for cfg in configs:
        run = run_execution(world, planner, task, cfg, spec=spec)
        ok += run.outcome.success
        o = cfg.object_pose
        print(f'  inside {cfg.demo_id}: object ({o[0]:.3f}, {o[1]:.3f}) '
              f'{"ok  " if run.outcome.success else "FAIL"} {run.outcome.message}'
              + ('' if run.execution is not None and run.execution.success
                 else f' [{run.message}]'), flush=True)
    t_exec = time.perf_counter() - t2
    ratio = ok / max(len(configs), 1) / TARGET
    print(f'\nbench_task2: task {spec.name}, robot {args.robot}, seed {args.seed}, no ground '
          f'truth (bocpd segmentation, parameters from perception); load '
          f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    print(f'{spec.name}: demonstrations ok {len(kept)}/{len(runs)}, {len(task.skills)} skills; '
          f'inside {ok}/{len(configs)} (x{ratio:.2f} of the target 18/20); segmentation F1 '
          f'{np.mean(f1):.2f} (0.25 s); top features {top[:4]}; record {t_rec:.0f} s, learn '
          f'{t_learn:.0f} s, execute {t_exec:.0f} s')


if __name__ == '__main__':
    main()
