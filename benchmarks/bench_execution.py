"""Judged executions in-process: the core execution logic against the task's own outcome.

1. The scripted demonstrator performs the 9 grid demonstrations in MuJoCo (in-process, unpaced);
   each is recorded at 100 Hz (``bench_skills.record_demo``).
2. The task is learned with the skills cut by ``--segmentation`` (default ``bocpd``: the
   segmenter, no ground truth; ``phases`` is the ground-truth evaluation cut).
3. For ``--inside`` seeded stick and goal poses inside the demonstrated range and ``--outside``
   outside it by up to 10 cm, :func:`lfd_ros.sim.runner.run_execution` executes the task through
   :class:`lfd_ros.core.skills.execution.TaskExecution` (what the skill server runs) and the
   episode judges the task from the stick's own state.

Prints, per set: the task's success rate (reference: the issue's targets, >= 95 % inside and
>= 80 % outside), the execution judgement's success rate, how often the two agree, and the
largest per-skill end error of the successful executions against the tolerance.

Run: ``python benchmarks/bench_execution.py [--inside 20] [--outside 10] [--seed 123]``.
"""

from __future__ import annotations

import argparse
import time

from bench_skills import record_demo

from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.planner import TaskPlanner
from lfd_ros.sim.runner import run_execution
from lfd_ros.sim.task import ConfigRanges, default_configs, outside_configs, random_configs
from lfd_ros.sim.world import SimWorld

TARGETS = {'inside': 0.95, 'outside': 0.80}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--inside', type=int, default=20)
    parser.add_argument('--outside', type=int, default=10)
    parser.add_argument('--seed', type=int, default=123)
    parser.add_argument('--segmentation', default='bocpd', help="'bocpd' or 'phases'")
    args = parser.parse_args()

    world = SimWorld('default')
    hand = world.robot.grasp_hand
    t0 = time.perf_counter()
    demos = [record_demo(world, c)[0] for c in default_configs(world.scene, 9, seed=0)]
    task = learn_task(demos, n_basis=30, hand=hand, segmentation=args.segmentation)
    print(f'9 demonstrations recorded and learned in {time.perf_counter() - t0:.1f} s: '
          f'{len(task.skills)} skills ({args.segmentation}): '
          + ', '.join(s.name.split('/')[1] for s in task.skills))
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    sets = [('inside', random_configs(world.scene, args.inside, seed=args.seed)),
            ('outside', outside_configs(world.scene, args.outside, ConfigRanges(),
                                        seed=args.seed + 1))]
    for label, configs in sets:
        task_ok = judged_ok = agree = 0
        worst = 0.0
        tol = float('nan')
        t1 = time.perf_counter()
        for cfg in configs:
            run = run_execution(world, planner, task, cfg)
            ex = run.execution
            judged = ex is not None and ex.success
            task_ok += run.outcome.success
            judged_ok += judged
            agree += judged == run.outcome.success
            if judged:
                worst = max(worst, max(o.position_error for o in ex.skills))
                tol = ex.skills[0].position_tolerance
            print(f'  {label} {cfg.demo_id}: task {"ok  " if run.outcome.success else "FAIL"} '
                  f'{run.outcome.message}; execution '
                  f'{"ok  " if judged else "FAIL"} {run.message[:140]}')
        n = max(len(configs), 1)
        print(f'{label}: task success {task_ok}/{len(configs)} ({100 * task_ok / n:.0f} %, '
              f'target {100 * TARGETS[label]:.0f} %, ratio {task_ok / n / TARGETS[label]:.2f}); '
              f'execution judged successful {judged_ok}/{len(configs)}; judgement agrees with '
              f'the task outcome {agree}/{len(configs)}; largest end error of the judged '
              f'successes {1000 * worst:.1f} mm (tolerance {1000 * tol:.0f} mm); '
              f'{(time.perf_counter() - t1) / n:.1f} s per execution')


if __name__ == '__main__':
    main()
