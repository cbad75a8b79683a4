"""In-simulation benchmark of the skills: learn the stick-grasp task, execute it for new poses.

1. The scripted demonstrator (lfd_ros.sim.runner, the FSM the teleop_demonstrator node drives)
   performs the 9 grid demonstrations in MuJoCo; each is recorded at 100 Hz into a
   :class:`~lfd_ros.core.demo.Demonstration` (hand pose, gripper opening and grip force, the
   stick's pose as perception gives it; the ground-truth phase is kept for the evaluation
   option only; no task parameters, as a person's recording has none) -- or, with
   ``--bags DIR``, the demonstrations are loaded from recorded bags (``--strip`` drops their
   metadata parameters and phases).
2. The task is learned as a person's recording allows: task parameters perceived from the
   stick's poses, skills cut by the segmenter (``--segmentation bocpd``, the default;
   ``ground_truth`` cuts at the recorded phases, an evaluation option, labelled so), named from
   signals, frames chosen from data, the gripper as a channel.
3. For 20 seeded random stick and goal poses inside the demonstrated range, and 10 outside it
   by up to 10 cm, the task is planned (LWR weights, task-frame goals, IK within limits) and
   executed in the simulation as JointTrajectories (JointTrajectoryController semantics, the
   gripper joint as a channel); success is judged by the demonstrator's criterion
   (lfd_ros.sim.task.OutcomeMonitor: lifted >= 5 cm, set down within 3 cm of the goal, released),
   fed with a phase derived from signals, never from the skills' names: "transport" while the
   planned gripper is closed with the stick lifted (lfd_ros.sim.task.observed_phase of an
   unlabelled segment).

Run: ``python benchmarks/bench_skills.py [--inside 20] [--outside 10] [--seed 123]``; the
targets (issue 11): inside >= 19/20, outside >= 8/10.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills import SkillError
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.planner import TaskPlanner
from lfd_ros.core.skills.task import Task
from lfd_ros.sim.runner import observe, prepare, run_demo
from lfd_ros.sim.task import (
    PHASES,
    ConfigRanges,
    OutcomeMonitor,
    TaskConfig,
    default_configs,
    observed_phase,
    outside_configs,
    random_configs,
)
from lfd_ros.sim.trajectory import JointTrajectory
from lfd_ros.sim.world import SimWorld

HAND_FEATURES = ('position_x', 'position_y', 'position_z', 'orientation_w', 'orientation_x',
                 'orientation_y', 'orientation_z', 'gripper_opening', 'grip_force')
OBJECT_FEATURES = tuple(f'object/{f}' for f in HAND_FEATURES[:7])
TARGETS = {'inside': 19 / 20, 'outside': 8 / 10}


def record_demo(world: SimWorld, config: TaskConfig) -> tuple[Demonstration, object]:
    hand = world.robot.grasp_hand
    rows: list[np.ndarray] = []
    times: list[float] = []
    phases: list[int] = []

    def on_step(w: SimWorld, cmd: object) -> None:
        pos, q = w.hand_pose(hand)
        g = w.gripper(hand)
        rows.append(np.concatenate([pos, q, [g.opening, g.grip_force], w.object_pose()]))
        times.append(w.time)
        phases.append(int(cmd.phase_index))  # type: ignore[attr-defined]

    run = run_demo(world, config, on_step=on_step)
    x = np.array(rows)
    x[:, 3:7] = quat.make_continuous(x[:, 3:7])
    x[:, 12:16] = quat.make_continuous(x[:, 12:16])
    # no task parameters: learning perceives them from the stick's poses
    demo = Demonstration(name=config.demo_id, task='stick_grasp', robot=world.robot.name,
                         t=np.array(times) - times[0], features=x,
                         feature_names=tuple(f'{hand}_hand/{f}' for f in HAND_FEATURES)
                         + OBJECT_FEATURES,
                         phases=np.array(phases), phase_names=PHASES,
                         outcome=run.outcome.as_dict())
    return demo, run.outcome


def execute(world: SimWorld, planner: TaskPlanner, task: Task, config: TaskConfig,
            *, after: float = 0.5) -> tuple[bool, str]:
    """Execute ``task`` for ``config`` in ``world``; (success, message) by the task criterion."""
    hand = planner.hand
    prepare(world, config)
    monitor = OutcomeMonitor(config.object_pose, config.goal_pose, world.scene.rest_z)
    grip = world.robot.grippers[hand]
    params = config.parameters()
    try:   # plan everything first: an unreachable plan is refused before anything moves
        planner.plan_task(task, world.joint_state()[1], parameters=params)
    except SkillError as err:
        return False, f'refused: {err}'
    dt = world.physics.timestep
    for skill in task.skills:
        q = world.joint_state()[1]
        try:
            plan = planner.plan_skill(skill, q, parameters=params)
        except SkillError as err:
            return False, f'refused during {skill.name}: {err}'
        value = grip.open + (grip.closed - grip.open) * plan.gripper
        names = (*plan.joints.joint_names, grip.joint)
        pos = np.column_stack([plan.joints.q, value])
        vel = np.column_stack([plan.joints.qd, np.gradient(value, plan.joints.t)])
        times = plan.joints.t[1:]       # the first point is the current state
        world.set_trajectory(JointTrajectory(
            joint_names=names, times=tuple(float(v) for v in times),
            positions=tuple(tuple(r) for r in pos[1:]),
            velocities=tuple(tuple(r) for r in vel[1:])))
        start = world.time
        end = start + float(plan.joints.t[-1])
        while world.time < end - 1e-9:
            world.step(int(round(0.01 / dt)))
            obs = observe(world, hand)
            closed = np.interp(world.time - start, plan.joints.t, plan.gripper) >= 0.5
            # the judge's phase from signals only (an unlabelled segment), not the skill name
            phase = observed_phase('', gripper_closed=bool(closed),
                                   lift=obs.object_pose[2] - config.object_pose[2],
                                   lift_threshold=monitor.lift_threshold)
            monitor.update(phase, obs.object_pose, obs.fingers_touching)
    world.step(int(round(after / dt)))
    obs = observe(world, hand)
    out = monitor.result(obs.object_pose, obs.fingers_touching)
    return out.success, out.message


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--inside', type=int, default=20)
    parser.add_argument('--outside', type=int, default=10)
    parser.add_argument('--seed', type=int, default=123)
    parser.add_argument('--basis', type=int, default=30)
    parser.add_argument('--bags', type=Path, default=None, help='learn from these bags instead')
    parser.add_argument('--segmentation', choices=('bocpd', 'ground_truth', 'phases'),
                        default='bocpd',
                        help="'bocpd' (default: the segmenter) or 'ground_truth' (the recorded "
                        "phases, an evaluation option)")
    parser.add_argument('--select', action='store_true',
                        help='score the demonstrations first and learn with the feature '
                        'selection (what the skill server gets from /lfd/feature_selection)')
    parser.add_argument('--strip', action='store_true',
                        help="with --bags: drop the bags' metadata parameters and phases")
    args = parser.parse_args()
    import os
    print(f'uptime: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} '
          f'{os.getloadavg()[2]:.2f} (1/5/15 min load, {os.cpu_count()} cores)')

    world = SimWorld('default')
    hand = world.robot.grasp_hand
    t0 = time.perf_counter()
    if args.bags:
        from dataclasses import replace

        from lfd_ros.io.demos import load_task
        demos = load_task(args.bags)
        if args.strip:
            demos = [replace(d, parameters={}, phases=None, phase_names=()) for d in demos]
        print(f'loaded {len(demos)} demonstrations from {args.bags}'
              + (' (parameters and phases stripped)' if args.strip else ''))
    else:
        demos = []
        for cfg in default_configs(world.scene, 9, seed=0):
            d, outcome = record_demo(world, cfg)
            demos.append(d)
            print(f'  demonstration {cfg.demo_id}: {"ok  " if outcome.success else "FAIL"} '
                  f'{outcome.message}')
        print(f'recorded 9 demonstrations in {time.perf_counter() - t0:.1f} s')
    t1 = time.perf_counter()
    features: list[str] = []
    if args.select:
        from lfd_ros.core.selection import score_and_select
        features = list(score_and_select(demos, both=False).selection.features)
        print(f'feature selection ({len(features)}): {", ".join(features[:8])}'
              + (' ...' if len(features) > 8 else ''))
    task = learn_task(demos, n_basis=args.basis, hand=None if args.select else hand,
                      segmentation=args.segmentation, features=features)
    cut = ('the ground-truth phases (evaluation option)'
           if task.skills[0].segmentation == 'ground_truth' else 'the segmenter (BOCPDMS)')
    print(f'learned {len(task.skills)} skills, cut by {cut}, in '
          f'{time.perf_counter() - t1:.2f} s: ' +
          ', '.join(f'{s.name.split("/")[1]}[{s.frame}]' for s in task.skills))
    for w in task.warnings:
        print(f'  warning: {w}')
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    ranges = ConfigRanges()
    sets = [('inside', random_configs(world.scene, args.inside, ranges=ranges,
                                      seed=args.seed)),
            ('outside', outside_configs(world.scene, args.outside, ranges, seed=args.seed + 1))]
    for label, configs in sets:
        ok = 0
        t2 = time.perf_counter()
        for cfg in configs:
            success, message = execute(world, planner, task, cfg)
            ok += success
            o = cfg.object_pose
            print(f'  {label} {cfg.demo_id}: stick ({o[0]:.3f}, {o[1]:.3f}) '
                  f'{"ok  " if success else "FAIL"} {message}')
        n = max(len(configs), 1)
        print(f'{label} the demonstrated range: {ok}/{len(configs)} successful '
              f'({100 * ok / n:.0f} %), {(time.perf_counter() - t2) / n:.1f} s per execution; '
              f'target >= {TARGETS[label]:.0%}: ratio {ok / n / TARGETS[label]:.2f}')


if __name__ == '__main__':
    main()
