"""The task registry and the box push: its criterion, its scene, its teleoperator, its features."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.scoring import score_features
from lfd_ros.core.skills.task_parameters import perceive
from lfd_ros.sim.person_demo import record_person_demo
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.task import OutcomeMonitor
from lfd_ros.sim.tasks import TASK_NAMES, TaskError, get_task
from lfd_ros.sim.tasks.box_push import PushMonitor
from lfd_ros.sim.world import SimWorld

REST = 1.035
START = (0.33, -0.24, REST, 1.0, 0.0, 0.0, 0.0)
GOAL = (0.33, -0.12, REST, 1.0, 0.0, 0.0, 0.0)


def at(x: float, y: float, z: float = REST) -> tuple[float, ...]:
    return (x, y, z, 1.0, 0.0, 0.0, 0.0)


def test_registry_names_both_tasks_and_refuses_an_unknown_one() -> None:
    assert {'stick_grasp', 'box_push'} <= set(TASK_NAMES)
    assert get_task('stick_grasp').make_monitor(START, GOAL, REST).__class__ is OutcomeMonitor
    with pytest.raises(TaskError, match="unknown task 'wipe'.*box_push"):
        get_task('wipe')


def push(monitor: PushMonitor, ys: list[float], z: float = REST) -> None:
    for y in ys:
        monitor.observe(at(0.33, y, z), 2)


def test_push_criterion_judges_the_box_on_the_goal_line() -> None:
    m = PushMonitor(START, GOAL, REST)
    push(m, list(np.linspace(-0.24, -0.125, 20)))
    assert m.result(at(0.335, -0.125), 0).success
    short = PushMonitor(START, GOAL, REST)
    push(short, list(np.linspace(-0.24, -0.15, 20)))
    out = short.result(at(0.33, -0.15), 0)
    assert not out.success and 'short of the goal line' in out.message
    aside = PushMonitor(START, GOAL, REST)
    push(aside, list(np.linspace(-0.24, -0.12, 20)))
    assert 'aside' in aside.result(at(0.38, -0.12), 0).message
    still = PushMonitor(START, GOAL, REST)
    push(still, list(np.linspace(-0.24, -0.12, 20)))
    assert 'still touches' in still.result(at(0.33, -0.12), 1).message
    carried = PushMonitor(START, GOAL, REST)
    push(carried, [-0.24, -0.20, -0.16], z=REST + 0.05)
    assert 'lifted' in carried.result(at(0.33, -0.12), 0).message
    tipped = PushMonitor(START, GOAL, REST)
    push(tipped, list(np.linspace(-0.24, -0.12, 20)))
    s = np.sqrt(0.5)
    assert 'not upright' in tipped.result((0.33, -0.12, REST, s, s, 0.0, 0.0), 0).message


def test_push_scene_has_the_box_and_a_goal_line() -> None:
    spec = get_task('box_push')
    robot = load_robot('default')
    world = SimWorld(robot, spec.scene(robot))
    assert world.scene.stick_half_size == (0.035, 0.035, 0.035)
    assert world.scene.goal_marker == 'line'
    world.reset(object_pose=world.scene.rest_pose(0.33, -0.24, 0.0))
    world.step(200)
    assert abs(world.object_pose()[2] - world.scene.rest_z) < 2e-3   # resting on the table


@pytest.fixture(scope='module')
def push_demos() -> list:
    spec = get_task('box_push')
    robot = load_robot('default')
    world = SimWorld(robot, spec.scene(robot))
    return [record_person_demo(world, c, style='scripted', spec=spec,
                               rng=np.random.default_rng([3, c.seed]))
            for c in spec.random_configs(world.scene, 4, seed=3)]


def test_scripted_pushes_succeed_and_the_box_is_perceived_without_a_grip(push_demos) -> None:
    assert all(r.outcome.success for r in push_demos), [r.outcome.message for r in push_demos]
    demos = [r.demo for r in push_demos]
    assert all(d.phases is None and not d.parameters for d in demos)
    for r, p in zip(push_demos, perceive(demos, hands=['right']), strict=False):
        # the box where the hand first touched it, and where it came to rest (truth aside)
        assert np.linalg.norm(p.primary_track.grasp_pose[:2]
                              - np.asarray(r.config.object_pose[:2])) < 0.01
        assert np.linalg.norm(p.primary_track.release_pose[:2]
                              - np.asarray(r.outcome.final_pose[:2])) < 0.01


def test_push_features_rank_what_the_push_depends_on(push_demos) -> None:
    """The push happens at the box's side height and is carried by contact force: the hand's
    height ranks in the top 5, a contact-force signal in the top fifth, above the box's lateral
    position (which a push along y leaves alone); nothing of the idle left arm ranks high."""
    ranked = score_features([r.demo for r in push_demos]).ranked_names()
    assert 'right_hand/position_z' in ranked[:5], ranked[:10]
    force = min(ranked.index(f) for f in ranked
                if f == 'right_hand/grip_force' or f.startswith('wrench/right_hand/force'))
    assert force < len(ranked) / 5, (force, len(ranked), ranked[:force + 1])
    assert force < ranked.index('object/position_x')
    assert not [f for f in ranked[:len(ranked) // 5] if f.startswith(('left_hand', 'joint/L_'))]
