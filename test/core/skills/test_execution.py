"""TaskExecution without DDS, against the MuJoCo SimWorld in-process: judged outcomes, the
gripper channel, goal switching and stopping.

Five scripted demonstrations are recorded in the simulation and learned; executions then run
through :func:`lfd_ros.sim.runner.run_execution` (the core execution logic on a SimRobot), and
the task's outcome is judged by the episode from the stick's own state.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from lfd_ros.core.skills.execution import (
    ExecutionConfig,
    GripperMeasurement,
    TaskExecution,
    gripper_state,
    orientation_error,
)
from lfd_ros.core.skills.planner import TaskPlanner
from lfd_ros.sim.episode import reset_world
from lfd_ros.sim.runner import SimRobot, episode_for, run_execution
from lfd_ros.sim.task import TaskConfig, default_configs
from lfd_ros.sim.world import SimWorld

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / 'benchmarks'))


@pytest.fixture(scope='module')
def learned() -> tuple[SimWorld, TaskPlanner, object, list[TaskConfig]]:
    from bench_skills import record_demo

    from lfd_ros.core.skills.learning import learn_task
    world = SimWorld('default')
    configs = default_configs(world.scene, 9, seed=0)
    demos = [record_demo(world, configs[i])[0] for i in (0, 4, 8, 2, 6)]
    task = learn_task(demos, n_basis=25, segmentation='phases')
    hand = world.robot.grasp_hand
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    return world, planner, task, configs


def new_config(world: SimWorld, configs: list[TaskConfig]) -> TaskConfig:
    a, b = configs[0], configs[4]
    obj = world.scene.rest_pose(0.5 * (a.object_pose[0] + b.object_pose[0]),
                                0.5 * (a.object_pose[1] + b.object_pose[1]), 0.1)
    return TaskConfig('new', obj, world.scene.rest_pose(obj[0], obj[1] + 0.145, 0.0), 0)


def test_gripper_and_orientation_rules() -> None:
    cfg = ExecutionConfig()
    assert gripper_state(None, cfg) == 'unmeasured'
    assert gripper_state(GripperMeasurement(0.04, True, 3.0), cfg) == 'closed'    # holding
    assert gripper_state(GripperMeasurement(0.001, False, 0.0), cfg) == 'closed'  # shut
    assert gripper_state(GripperMeasurement(0.04, True, 0.1), cfg) == 'open'      # touching
    assert gripper_state(GripperMeasurement(0.08, False, 0.0), cfg) == 'open'
    q = [math.cos(0.2), 0.0, 0.0, math.sin(0.2)]
    assert orientation_error(q, [1, 0, 0, 0]) == pytest.approx(0.4)
    assert orientation_error([-v for v in q], [1, 0, 0, 0]) == pytest.approx(0.4)


def test_execution_is_judged_and_succeeds_in_the_simulation(learned) -> None:  # type: ignore
    world, planner, task, configs = learned
    run = run_execution(world, planner, task, new_config(world, configs))
    ex = run.execution
    assert ex is not None
    assert ex.success, ex.message
    assert run.outcome.success, run.outcome.message          # the stick's own state
    assert [o.name for o in ex.skills] == [s.name for s in task.skills]
    for o, s in zip(ex.skills, task.skills, strict=False):
        assert o.position_error <= o.position_tolerance, o.describe()
        assert o.gripper_measured == ('closed' if s.gripper_end >= 0.5 else 'open')
    assert {o.gripper_measured for o in ex.skills} == {'open', 'closed'}


def test_a_missed_tolerance_fails_and_names_the_error(learned) -> None:  # type: ignore
    world, planner, task, configs = learned
    run = run_execution(world, planner, task, new_config(world, configs),
                        execution=ExecutionConfig(position_tolerance=1e-5, settle_timeout=0.2))
    ex = run.execution
    assert ex is not None and not ex.success and ex.status == 'failed'
    # stopped at the first skill that missed its end (a skill that ends where it starts can
    # meet even this tolerance): every earlier one met it, nothing after it ran
    k = ex.skills_executed
    assert 1 <= k < len(task.skills) and len(ex.skills) == k
    assert all(o.position_error <= 1e-5 for o in ex.skills[:-1])
    assert ex.skills[-1].position_error > 1e-5
    assert 'tolerance 0 mm' in ex.message and task.skills[k - 1].name in ex.message


class NoGripper(SimRobot):
    """A robot whose gripper does not follow the trajectory's gripper channel (a fault)."""

    def send(self, plan) -> None:  # type: ignore[no-untyped-def]
        from dataclasses import replace
        super().send(replace(plan, gripper=np.zeros_like(plan.gripper)))


def test_a_gripper_that_does_not_close_fails_the_grasp(learned) -> None:  # type: ignore
    world, planner, task, configs = learned
    config = new_config(world, configs)
    reset_world(world, config)
    episode = episode_for(world)
    episode.initialize(world, config)
    robot = NoGripper(world, planner.hand, on_step=episode.observe)
    ex = TaskExecution(planner, task, config.parameters(), robot).run()
    closing = next(i for i, s in enumerate(task.skills) if s.gripper_end >= 0.5)
    assert not ex.success and ex.skills_executed == closing + 1
    assert ex.skills[-1].gripper_measured == 'open'
    assert 'the skill says closed' in ex.message
    assert not episode.outcome().success


def test_goal_switching_follows_the_moved_stick(learned) -> None:  # type: ignore
    world, planner, task, configs = learned
    config = new_config(world, configs)
    reset_world(world, config)
    episode = episode_for(world)
    episode.initialize(world, config)
    t0 = world.time
    moved = {'done': False}

    def on_step(w: SimWorld) -> None:
        # someone moves the stick by 2 cm during the approach
        if not moved['done'] and w.time - t0 > 0.6:
            adr = w._stick_qadr
            w.physics.data.qpos[adr + 1] += 0.02
            w.physics.data.qvel[w._stick_dadr:w._stick_dadr + 6] = 0.0
            moved['done'] = True
        episode.observe(w)

    robot = SimRobot(world, planner.hand, on_step=on_step)
    ex = TaskExecution(planner, task, config.parameters(), robot,
                       ExecutionConfig(switch_goals=True)).run()
    assert moved['done'] and ex.goal_switches, ex.message
    assert ex.success, ex.message
    out = episode.outcome()
    assert out.success, out.message


def test_stop_holds_the_arm_and_reports_the_reason(learned) -> None:  # type: ignore
    world, planner, task, configs = learned
    config = new_config(world, configs)
    reset_world(world, config)
    robot = SimRobot(world, planner.hand)
    polls = {'n': 0}

    def stop() -> str | None:
        polls['n'] += 1
        return 'cancel' if polls['n'] > 10 else None

    feedback: list = []
    ex = TaskExecution(planner, task, config.parameters(), robot).run(stop=stop,
                                                                      feedback=feedback.append)
    assert ex.status == 'cancelled' and not ex.success
    assert 'cancelled during skill' in ex.message and ex.skills_executed == 0
    assert feedback and feedback[-1].index == 0 and 0 < feedback[-1].phase <= 1
    q0 = world.joint_state()[1].copy()
    world.step(300)
    assert np.max(np.abs(world.joint_state()[1] - q0)) < 0.02     # held where it stopped
    ex = TaskExecution(planner, task, config.parameters(), robot).run(
        stop=lambda: 'the skill server is shutting down')
    assert ex.status == 'stopped' and 'shutting down' in ex.message
