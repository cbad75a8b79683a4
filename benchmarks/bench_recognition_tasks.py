"""Task recognition across tasks (issue 18): both tasks in the library, held-out demonstrations
of each recognized, motions of neither reported unknown.

1. For each task of lfd_ros.sim.tasks (``stick_grasp``, ``box_push``), ``--train`` (9) scripted
   demonstrations are recorded headless as a bag would record them (sensors only) and learned by
   the same code (lfd_ros.core.skills.learning.learn_task, bocpd segmentation): each task keeps
   its recognition templates over its features, as in the library.
2. ``--held`` (8) further demonstrations of each task (other seeds, other poses) and
   ``--neither`` (10) motions of no task (lfd_ros.sim.free_motion: the hand wanders over the
   table, touches nothing) are recorded the same way.
3. Each whole recording is recognized against both tasks
   (lfd_ros.core.skills.recognition.TaskRecognizer, its default threshold and radius).

Targets (issue 18): >= 95 % of the held-out demonstrations of each task recognized as their task,
>= 90 % of the motions of neither rejected; the lines print the ratio against them.

Run: ``python benchmarks/bench_recognition_tasks.py [--train 9] [--held 8] [--neither 10]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from lfd_ros.core.skills.learning import POSE_FEATURES, bocpd_changepoints, learn_task
from lfd_ros.core.skills.recognition import TaskRecognizer
from lfd_ros.sim.free_motion import free_motion_spec
from lfd_ros.sim.person_demo import PersonDemo, record_person_demo
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.tasks import get_task
from lfd_ros.sim.world import SimWorld

TARGETS = {'recognized': 0.95, 'rejected': 0.90}
TASKS = ('stick_grasp', 'box_push')


def record(world: SimWorld, spec, configs, seed: int) -> list[PersonDemo]:  # noqa: ANN001
    return [record_person_demo(world, c, style='scripted', spec=spec,
                               rng=np.random.default_rng([seed, c.seed])) for c in configs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--robot', default='default')
    parser.add_argument('--train', type=int, default=9)
    parser.add_argument('--held', type=int, default=8)
    parser.add_argument('--neither', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    robot = load_robot(args.robot)
    hand = robot.grasp_hand
    feats = [f'{hand}_hand/{f}' for f in POSE_FEATURES[:3]]
    t0 = time.perf_counter()
    templates, features, held = {}, {}, {}
    for name in TASKS:
        spec = get_task(name)
        world = SimWorld(robot, spec.scene(robot))
        train = record(world, spec, spec.random_configs(world.scene, args.train,
                                                        seed=args.seed), args.seed)
        demos = [r.demo for r in train if r.outcome.success]
        task = learn_task(demos, hand=hand, changepoints=bocpd_changepoints(demos, feats))
        templates[name], features[name] = task.templates, task.features
        held[name] = record(world, spec, spec.random_configs(
            world.scene, args.held, seed=args.seed + 50, start=100), args.seed + 1)
        print(f'  {name}: {len(demos)} training demonstrations, {len(task.skills)} skills; '
              f'{len(held[name])} held out', flush=True)
    free = free_motion_spec()
    world = SimWorld(robot, free.scene(robot))
    neither = record(world, free, get_task('stick_grasp').random_configs(
        world.scene, args.neither, seed=args.seed + 77), args.seed + 2)
    rec = TaskRecognizer().fit(templates, features)
    print('  radii: ' + ', '.join(f'{k} {v:.3f}' for k, v in rec.radius_.items()))
    results = {}
    for name in TASKS:
        ok = 0
        for r in held[name]:
            got, conf, scores = rec.predict(r.demo.features, r.demo.feature_names)
            ok += got == name
            print(f'  held-out {name} {r.config.demo_id}: {got} (confidence {conf:.2f}; '
                  + ', '.join(f'{k} {v:.3f}' for k, v in scores.items()) + ')')
        results[name] = (ok, len(held[name]))
    rejected = 0
    for r in neither:
        got, conf, scores = rec.predict(r.demo.features, r.demo.feature_names)
        rejected += got is None
        print(f'  neither {r.config.demo_id}: {got} (confidence {conf:.2f}; '
              + ', '.join(f'{k} {v:.3f}' for k, v in scores.items()) + ')')
    print(f'\nbench_recognition_tasks: robot {args.robot}, {args.train} training demonstrations '
          f'per task, seed {args.seed}; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; '
          f'{time.perf_counter() - t0:.0f} s')
    for name, (ok, n) in results.items():
        ratio = ok / n / TARGETS['recognized']
        print(f'{name:>12}: recognized {ok}/{n} ({ok / n:.0%}, x{ratio:.2f} of the target 95 %)')
    n = len(neither)
    print(f'{"neither":>12}: rejected {rejected}/{n} ({rejected / n:.0%}, '
          f'x{rejected / n / TARGETS["rejected"]:.2f} of the target 90 %)')


if __name__ == '__main__':
    main()
