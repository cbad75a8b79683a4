"""Learning from a person's teleoperation (issue 11): two operator styles, no privileged input.

For each operator style -- ``scripted`` (the FSM of lfd_ros.sim.demonstrator, with its task
parameters and phases stripped) and ``continuous`` (lfd_ros.sim.continuous_operator: one
continuous movement, overshoot and correction, the gripper closing while the hand settles, lift
and transport in one arc, hesitations, ~3 mm tremor) --

1. ``--demos`` (9) demonstrations are performed headless in MuJoCo at seeded random poses inside
   the demonstrated range (lfd_ros.sim.task.random_configs) and recorded as a bag would record
   them (lfd_ros.sim.person_demo: every sensor feature incl. ``object/*``; no task parameters,
   no phases, no outcome). The configurations, phases and outcomes are held aside for scoring.
2. The task is learned with the default learning without ground truth
   (``learn_task(..., segmentation='bocpd')``); the task parameters come from perception
   (lfd_ros.core.skills.task_parameters: the object's pose when grasped and when released).
3. It is executed for ``--inside`` (20) new poses inside the demonstrated range and
   ``--outside`` (10) outside it by up to 10 cm (lfd_ros.sim.task.outside_configs), in MuJoCo,
   as joint trajectories through the skill server's execution logic (lfd_ros.sim.runner.
   run_execution), and judged by the simulation's outcome only: the stick lifted >= 5 cm while
   held, set down standing within 3 cm of the goal, released (lfd_ros.sim.task.OutcomeMonitor,
   from the stick's own state -- never from a skill's name).
4. Segmentation F1 (0.25 s margin, lfd_ros.core.metrics.f_measure) of the changepoints the
   learning cut at, against the operator's phases held aside.

Targets (issue 11): inside >= 19/20 and outside >= 8/10 for each style. The reference figures
are the targets; each line prints the ratio against them.

Run: ``python benchmarks/bench_person.py [--styles scripted,continuous] [--demos 9]
[--inside 20] [--outside 10] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from lfd_ros.core.metrics import f_measure
from lfd_ros.core.skills.learning import POSE_FEATURES, bocpd_changepoints, learn_task
from lfd_ros.core.skills.planner import TaskPlanner
from lfd_ros.core.skills.task import Task
from lfd_ros.sim.person_demo import PersonDemo, record_person_demo
from lfd_ros.sim.runner import run_execution
from lfd_ros.sim.task import ConfigRanges, TaskConfig, outside_configs, random_configs
from lfd_ros.sim.world import SimWorld

TARGETS = {'inside': 19 / 20, 'outside': 8 / 10}


def execute(world: SimWorld, planner: TaskPlanner, task: Task, config: TaskConfig
            ) -> tuple[bool, str]:
    """Execute ``task`` for ``config`` as the skill server does (lfd_ros.sim.runner.
    run_execution: closed loop between skills, each skill's end judged); (success, message)
    from the simulation's outcome of the task (the stick's own state)."""
    run = run_execution(world, planner, task, config)
    if run.execution is None:
        return False, run.message
    return run.outcome.success, run.outcome.message


def segmentation_f1(runs: Sequence[PersonDemo], changepoints: Sequence[Sequence[int]],
                    margin_s: float = 0.25) -> list[float]:
    return [f_measure({0: r.truth_changepoints()}, cps,
                      margin=int(round(margin_s * (r.demo.rate or 100.0))))
            for r, cps in zip(runs, changepoints, strict=False)]


def run_style(world: SimWorld, style: str, args: argparse.Namespace) -> dict[str, object]:
    hand = world.robot.grasp_hand
    ranges = ConfigRanges()
    t0 = time.perf_counter()
    runs = []
    for cfg in random_configs(world.scene, args.demos, ranges=ranges, seed=args.seed):
        run = record_person_demo(world, cfg, style=style,
                                 rng=np.random.default_rng([args.seed, cfg.seed]))
        runs.append(run)
        print(f'  [{style}] demonstration {cfg.demo_id}: '
              f'{"ok  " if run.outcome.success else "FAIL"} {run.outcome.message}', flush=True)
    t_rec = time.perf_counter() - t0
    # the learner reads only what a person's recording has: sensors (no phases, no parameters)
    assert all(r.demo.phases is None and not r.demo.parameters for r in runs)
    kept = [r for r in runs if r.outcome.success or not args.successful_only]
    t1 = time.perf_counter()
    feats = [f'{hand}_hand/{f}' for f in POSE_FEATURES[:3]]
    if args.ground_truth:     # evaluation control only: the truth held aside is used
        demos = [replace(r.demo, parameters=r.config.parameters()) for r in kept]
        cps = [r.truth_changepoints() for r in kept]
        names = [p for p, _ in kept[0].timeline]
        if any([p for p, _ in r.timeline] != names for r in kept):
            raise SystemExit('the demonstrations went through different phases')
        task = learn_task(demos, hand=hand, n_basis=args.basis, changepoints=cps)
    else:
        # sensors only: learn_task perceives the object and goal poses from the object's pose
        # features (lfd_ros.core.skills.task_parameters)
        demos = [r.demo for r in kept]
        cps = bocpd_changepoints(demos, feats)  # what learn_task(segmentation='bocpd') cuts at
        task = learn_task(demos, hand=hand, n_basis=args.basis, changepoints=cps)
    t_learn = time.perf_counter() - t1
    for warning in task.warnings:
        print(f'  [{style}] learning: {warning}', flush=True)
    f1 = segmentation_f1(kept, cps)
    print(f'  [{style}] learned {len(task.skills)} skills from {len(demos)} demonstrations in '
          f'{t_learn:.1f} s: ' + ', '.join(f'{s.name.split("/")[1]}[{s.frame}]'
                                           for s in task.skills), flush=True)
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    result: dict[str, object] = {'style': style, 'f1': float(np.mean(f1)), 'record_s': t_rec,
                                 'learn_s': t_learn, 'skills': len(task.skills),
                                 'demos_ok': sum(r.outcome.success for r in runs)}
    sets = [('inside', random_configs(world.scene, args.inside, ranges=ranges,
                                      seed=args.seed + 100)),
            ('outside', outside_configs(world.scene, args.outside, ranges,
                                        seed=args.seed + 101))]
    for label, configs in sets:
        ok = 0
        for cfg in configs:
            success, message = execute(world, planner, task, cfg)
            ok += success
            o = cfg.object_pose
            print(f'  [{style}] {label} {cfg.demo_id}: stick ({o[0]:.3f}, {o[1]:.3f}) '
                  f'{"ok  " if success else "FAIL"} {message}', flush=True)
        result[label] = (ok, len(configs))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--styles', default='scripted,continuous')
    parser.add_argument('--robot', default='default')
    parser.add_argument('--demos', type=int, default=9)
    parser.add_argument('--inside', type=int, default=20)
    parser.add_argument('--outside', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--basis', type=int, default=30)
    parser.add_argument('--ground-truth', action='store_true',
                        help='EVALUATION CONTROL: learn from the held-aside phases and '
                        "configured poses instead (not a person's recording)")
    parser.add_argument('--successful-only', action='store_true',
                        help="EVALUATION CONTROL: learn only from the demonstrations the "
                        "operator's own outcome (not a recording's) judged successful; default: "
                        'every demonstration, as recorded')
    args = parser.parse_args()
    world = SimWorld(args.robot)
    results = []
    for style in args.styles.split(','):
        t0 = time.perf_counter()
        results.append(run_style(world, style.strip(), args))
        results[-1]['total_s'] = time.perf_counter() - t0
    how = ('GROUND-TRUTH CONTROL (phases and configured poses)' if args.ground_truth
           else 'no ground truth: bocpd segmentation, parameters from perception')
    print(f'\nbench_person: robot {args.robot}, {args.demos} demonstrations per style, '
          f'seed {args.seed}, {how}; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    for r in results:
        inside, outside = r['inside'], r['outside']
        ri = inside[0] / max(inside[1], 1) / TARGETS['inside']    # type: ignore[index]
        ro = outside[0] / max(outside[1], 1) / TARGETS['outside']  # type: ignore[index]
        print(f"{r['style']:>10}: demonstrations ok {r['demos_ok']}/{args.demos}, "
              f"{r['skills']} skills; inside {inside[0]}/{inside[1]} "    # type: ignore[index]
              f"(x{ri:.2f} of the target 19/20), outside {outside[0]}/{outside[1]} "  # type: ignore[index]
              f"(x{ro:.2f} of the target 8/10); segmentation F1 {r['f1']:.2f} (0.25 s, target "
              f"0.9); {r['total_s']:.0f} s")


if __name__ == '__main__':
    main()
