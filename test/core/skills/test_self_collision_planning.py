"""The planner's response to a plan into the robot's own body (JVRC1 from its package).

A stick-grasp task learned from synthetic demonstrations on JVRC1's table; its retreat (the last
skill) is planned to goals near the body's midline, where the retreat's end bends the right
elbow into the waist. The planner moves the goal of a last way-point skill towards its start,
refuses a plan it cannot clear (naming the two links), and never returns a plan within the
margin.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from synthetic_task import grid_demos

from lfd_ros.core.skills.errors import SelfCollisionError, UnreachableError
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.planner import is_way_point

MARGIN = 0.01
#: a refusal names the arm's link, the body's, the distance and the time
NAMED = (r'R_[A-Z_]+_S and (WAIST_R_S|WAIST_Y_S|PELVIS_S|R_HIP_[RY]_S) come '
         r'\d+\.\d mm (apart|into each other) at t = \d+\.\d\d s \(sample \d+\), within the '
         r'self-collision margin 10\.0 mm')
DOWN = [0.0, 1.0, 0.0, 0.0]


@pytest.fixture(scope='module')
def setup():  # type: ignore[no-untyped-def]
    from lfd_ros.sim.description import robot_kinematics, robot_planner
    from lfd_ros.sim.robots import load_robot
    robot = load_robot('jvrc1_urdf')
    kin = robot_kinematics(robot)
    q = np.array([robot.home.get(n, 0.0) for n in kin.joint_names])
    planner = robot_planner(robot, kin, 'right', urdf=robot.robot_description())
    assert planner.self_collision is not None
    assert planner.self_collision_margin == MARGIN          # the config's safety section
    p, o = kin.fk(q, 'right')
    demos = grid_demos(9, obj_base=(0.3, -0.35), goal_base=(0.25, -0.2), step=0.04,
                       yaw_step=0.0, home=np.concatenate([p, o]), height=1.0)
    task = learn_task(demos, n_basis=15)
    retreat = task.skills[-1]
    # after a release skill the retreat's gripper stays open: only a way point
    way = replace(retreat, gripper_switch=-1.0, gripper_start=0.0, gripper_end=0.0)
    assert not is_way_point(retreat) and is_way_point(way)
    # the start: the hand above the table beside the body, clear of it
    arm = robot.arms['right']
    up = kin.ik('right', [0.3, -0.25, 1.21], DOWN, q, joints=arm, max_iterations=300)
    start = kin.ik('right', [0.3, -0.25, 1.1], DOWN, up.q, joints=arm, max_iterations=300).q
    assert planner.self_collision.distance(start)[0] > 2 * MARGIN
    return robot, kin, planner, task, replace(task, skills=(*task.skills[:-1], way)), start


def _params(gx: float, gy: float) -> dict[str, list[float]]:
    return {'object_pose': [0.3, -0.3, 1.0, 1.0, 0.0, 0.0, 0.0],
            'goal_pose': [gx, gy, 1.0, 1.0, 0.0, 0.0, 0.0]}


def _clearance(planner, plan, start) -> float:  # type: ignore[no-untyped-def]
    """The plan's smallest distance to the body, at every sample and half-way between."""
    idx = planner.kin.joint_indices(planner.joints)
    q = plan.joints.q
    mids = 0.5 * (q[1:] + q[:-1])
    full = np.tile(start, (len(q) + len(mids), 1))
    full[:, idx] = np.vstack([q, mids])
    return min(planner.self_collision.distance(x)[0] for x in full)


def test_a_retreat_into_the_waist_is_refused_naming_the_links(setup) -> None:  # type: ignore
    """A retreat whose gripper opens (not a way point): no goal to move, the plan is refused."""
    robot, kin, planner, task, _, start = setup
    last = len(task.skills) - 1
    with pytest.raises(SelfCollisionError, match=r"skill 'stick_grasp/03_retreat': "
                       r'self-collision: ' + NAMED):
        planner.plan_in_task(task, last, start, parameters=_params(0.2, 0.0))


def test_a_last_way_point_into_the_waist_is_moved_towards_its_start(setup) -> None:  # type: ignore
    from lfd_ros.core.skills.planner import TaskPlanner
    robot, kin, planner, _, way_task, start = setup
    last = len(way_task.skills) - 1
    unchecked = TaskPlanner(kin, hand='right', joints=robot.arms['right'], dt=planner.dt)
    old = unchecked.plan_in_task(way_task, last, start, parameters=_params(0.2, 0.0))
    assert old.moved == 0.0 and _clearance(planner, old, start) < 0.0   # into the waist
    plan = planner.plan_in_task(way_task, last, start, parameters=_params(0.2, 0.0))
    assert plan.moved > 0.0 and plan.moved_towards == 'its start'
    assert 'self-collision: R_' in plan.moved_because
    assert _clearance(planner, plan, start) >= MARGIN - 1e-4


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(gx=st.floats(0.17, 0.3), gy=st.floats(-0.1, 0.03))
def test_no_plan_returned_comes_within_the_margin(setup, gx: float, gy: float) -> None:  # type: ignore
    """Goals near the body's midline: every plan returned keeps the margin (at its samples and
    half-way between them); the others are refused."""
    robot, kin, planner, _, way_task, start = setup
    try:
        plan = planner.plan_in_task(way_task, len(way_task.skills) - 1, start,
                                    parameters=_params(gx, gy))
    except UnreachableError:
        return
    assert _clearance(planner, plan, start) >= MARGIN - 1e-4


def test_the_margin_is_a_safety_setting() -> None:
    from lfd_ros.core.safety import SafetyError, SafetyLimits
    assert SafetyLimits.from_config({'self_collision_margin': 0.02}).self_collision_margin == 0.02
    assert SafetyLimits.from_config({}).self_collision_margin is None
    with pytest.raises(SafetyError, match='self_collision_margin must be'):
        SafetyLimits.from_config({'self_collision_margin': -0.01})


def test_the_skill_server_plans_with_the_check(setup) -> None:  # type: ignore
    """The skill server's model (PlanSkill, ExecuteTask, the main job's executions) from the
    URDF on /robot_description."""
    from lfd_ros.nodes.skill_server_model import RobotModel
    robot, kin, planner, task, _, start = setup
    model = RobotModel('jvrc1_urdf', hand='', urdf=robot.robot_description() or '', dt=0.01)
    assert model.planner.self_collision is not None
    assert model.planner.self_collision.source == 'URDF <collision>'
    assert model.planner_for('left').self_collision is not None
    with pytest.raises(SelfCollisionError, match=NAMED):
        model.planner.plan_in_task(task, len(task.skills) - 1, start,
                                   parameters=_params(0.2, 0.0))


def test_a_robot_without_a_margin_is_not_checked_and_says_so() -> None:
    from lfd_ros.sim.description import robot_kinematics, robot_planner
    from lfd_ros.sim.robots import load_robot
    robot = load_robot('default')
    planner = robot_planner(robot, robot_kinematics(robot), 'right')
    assert planner.self_collision is None
    assert 'not checked for self-collision' in planner.self_collision_note
