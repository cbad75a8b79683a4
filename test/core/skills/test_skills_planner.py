"""Planning learned tasks as joint trajectories on the default robot (core.skills.planner)."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_task import demo, grid_demos

from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills import SkillError, UnreachableError
from lfd_ros.core.skills.frames import compose
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.planner import TaskPlanner


@pytest.fixture(scope='module')
def setup():  # type: ignore[no-untyped-def]
    from lfd_ros.core.kinematics import Kinematics
    from lfd_ros.sim.robots import load_robot
    robot = load_robot()
    kin = Kinematics.from_mjcf(str(robot.mjcf_path), ee_frames=dict(robot.ee_site),
                               base_pose=robot.base_pose)
    q = np.zeros(kin.nq)
    for n, v in robot.home.items():
        if n in kin.joint_names:
            q[kin.joint_names.index(n)] = v
    p, o = kin.fk(q, 'right')
    home = np.concatenate([p, o])
    # a small task around the hand's home pose, same orientation throughout
    kw = {'home': home, 'grasp_rel': np.concatenate([[0.0, 0.0, 0.05], o]),
          'place_rel': np.concatenate([[0.0, 0.0, 0.05], o]), 'height': p[2]}
    demos = grid_demos(9, obj_base=(p[0] + 0.06, p[1] + 0.04), goal_base=(p[0] + 0.1,
                       p[1] + 0.14), step=0.02, yaw_step=0.0, **kw)
    task = learn_task(demos, n_basis=20)
    planner = TaskPlanner(kin, hand='right', joints=robot.arms['right'], dt=0.01)
    return kin, q, task, planner, kw, p


def test_plans_the_whole_task_to_new_parameters(setup) -> None:  # type: ignore
    kin, q, task, planner, kw, p = setup
    new = demo((p[0] + 0.09, p[1] + 0.07), 0.0, (p[0] + 0.13, p[1] + 0.17), seed=50, **kw)
    plans = planner.plan_task(task, q, parameters=new.parameters)
    assert [pl.skill.index for pl in plans] == [0, 1, 2, 3]
    grasp = compose(np.array(new.parameters['object_pose']), kw['grasp_rel'])
    qa = plans[0].q_end
    pos, o = kin.fk(qa, 'right')
    np.testing.assert_allclose(pos, grasp[:3], atol=5e-3)
    assert quat.angle_between(o, grasp[3:]) < 0.02
    idx = kin.joint_indices(planner.joints)
    for pl in plans:
        assert np.all(np.abs(pl.joints.qd) <= kin.velocity_limit[idx] + 1e-9)
        assert np.all(np.diff(pl.joints.t) > 0)
    # consecutive skills are continuous in joint space
    for a, b in zip(plans, plans[1:], strict=False):
        assert np.max(np.abs(a.joints.q[-1] - b.joints.q[0])) < 0.05


def test_goal_switch_replans_rest_of_skill_smoothly(setup) -> None:  # type: ignore
    kin, q, task, planner, kw, p = setup
    old = demo((p[0] + 0.08, p[1] + 0.06), 0.0, (p[0] + 0.12, p[1] + 0.16), seed=51, **kw)
    new = demo((p[0] + 0.10, p[1] + 0.04), 0.0, (p[0] + 0.12, p[1] + 0.16), seed=51, **kw)
    plan = planner.plan_skill(task.skills[0], q, parameters=old.parameters)
    t_switch = 0.5 * plan.duration
    rest = planner.switch_goal(plan, q, t_switch, new.parameters)
    k = int(np.searchsorted(plan.t, t_switch))
    # continuous at the switch: same position, same velocity
    np.testing.assert_allclose(rest.poses[0, :3], plan.poses[k, :3], atol=2e-3)
    v_old = (plan.poses[k + 1, :3] - plan.poses[k, :3]) / (plan.t[k + 1] - plan.t[k])
    v_new = (rest.poses[1, :3] - rest.poses[0, :3]) / (rest.t[1] - rest.t[0])
    assert np.linalg.norm(v_new - v_old) < 0.2 * np.linalg.norm(v_old) + 0.01
    pos, _ = kin.fk(rest.q_end, 'right')
    np.testing.assert_allclose(pos, rest.goal[:3], atol=5e-3)


def test_unreachable_and_bad_requests_are_refused(setup) -> None:  # type: ignore
    kin, q, task, planner, kw, p = setup
    far = np.concatenate([p + [1.5, 0, 0], [1, 0, 0, 0]])
    with pytest.raises(UnreachableError, match='not reachable'):
        planner.plan_skill(task.skills[0], q, goal=far)
    with pytest.raises(SkillError, match='start state has 3 joints'):
        planner.plan_skill(task.skills[0], q[:3])
    with pytest.raises(SkillError, match='7 finite values'):
        planner.plan_skill(task.skills[0], q, goal=[0, 0, np.nan, 1, 0, 0, 0])


def test_a_learned_shape_that_leaves_the_workspace_is_flattened(setup) -> None:  # type: ignore
    """A path whose learned detour is unreachable is planned on a straighter path with the same
    start, goal and duration (generalize.SHAPES), and says so; without the start term (or with
    the goal itself unreachable) it is refused."""
    from dataclasses import replace
    kin, q, task, planner, kw, p = setup
    skill = task.skills[0]
    assert skill.start_term
    plan = planner.plan_skill(skill, q)
    assert plan.shape == 1.0
    w = skill.weights.copy()
    w[:, 2] += 2000.0                     # f_z = 2000 x: a detour ~1 m up, out of reach
    detour = replace(skill, weights=w)
    flat = planner.plan_skill(detour, q)
    assert flat.shape < 1.0
    np.testing.assert_allclose(flat.goal, plan.goal)
    pos, _ = kin.fk(flat.q_end, 'right')
    np.testing.assert_allclose(pos, plan.goal[:3], atol=5e-3)
    assert float(np.max(flat.poses[:, 2])) < float(np.max(plan.poses[:, 2])) + 0.5
    with pytest.raises(UnreachableError, match='not reachable'):
        planner.plan_skill(replace(detour, start_term=False), q)
    far = np.concatenate([p + [1.5, 0, 0], [1, 0, 0, 0]])
    with pytest.raises(UnreachableError, match='not reachable'):
        planner.plan_skill(detour, q, goal=far)


def test_an_unreachable_way_point_goal_is_moved_and_a_grasp_goal_is_not(setup) -> None:  # type: ignore
    """Within a task, a skill whose gripper does nothing (a way point) and whose goal is out of
    reach ends part of the way towards the next skill's goal (the last skill: towards its
    start), and the plan says how far; a skill whose gripper switches keeps its goal and is
    refused."""
    from dataclasses import replace

    from lfd_ros.core.skills.generalize import skill_goal
    from lfd_ros.core.skills.planner import blend_pose, is_way_point
    kin, q, task, planner, kw, p = setup
    skills = list(task.skills)
    place = skills[2]
    assert is_way_point(place) and not is_way_point(skills[3])
    far = place.goal_relative.copy()
    far[0] += 0.45                           # 45 cm beyond the goal: out of the arm's reach
    moved = replace(task, skills=[*skills[:2], replace(place, goal_relative=far), skills[3]])
    plans = planner.plan_task(task, q)
    with pytest.raises(UnreachableError, match='not reachable'):
        planner.plan_skill(moved.skills[2], plans[1].q_end)
    out = planner.plan_task(moved, q)
    assert out[2].moved > 0 and out[2].moved_towards == "the next skill's goal"
    assert all(pl.moved == 0 for i, pl in enumerate(out) if i != 2)
    want = blend_pose(skill_goal(moved.skills[2], None), skill_goal(skills[3], None),
                      out[2].moved)
    np.testing.assert_allclose(out[2].goal, want)
    pos, _ = kin.fk(out[2].q_end, 'right')
    np.testing.assert_allclose(pos, want[:3], atol=5e-3)
    # the last skill, a way point: towards its start
    reach = skills[0]
    far = reach.goal_relative.copy()
    far[0] += 0.45
    alone = replace(task, skills=[replace(reach, goal_relative=far)])
    (plan,) = planner.plan_task(alone, q)
    assert plan.moved > 0 and plan.moved_towards == 'its start'
    # a skill whose gripper switches (the retreat opens it) keeps its goal: refused
    far = skills[3].goal_relative.copy()
    far[0] += 0.45
    opens = replace(task, skills=[*skills[:3], replace(skills[3], goal_relative=far)])
    with pytest.raises(UnreachableError, match='not reachable'):
        planner.plan_task(opens, q)


def test_blend_pose_interpolates_position_and_orientation() -> None:
    """blend_pose: the ends at f = 0 and 1, half the rotation angle at f = 0.5."""
    from lfd_ros.core.skills.planner import blend_pose
    a = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    b = np.array([1.0, 2.0, 3.0, np.cos(0.4), 0.0, 0.0, np.sin(0.4)])   # 0.8 rad about z
    np.testing.assert_allclose(blend_pose(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(blend_pose(a, b, 1.0), b, atol=1e-12)
    mid = blend_pose(a, b, 0.5)
    np.testing.assert_allclose(mid[:3], [0.5, 1.0, 1.5])
    assert float(quat.angle_between(a[3:], mid[3:])) == pytest.approx(0.4, abs=1e-9)
    assert float(quat.angle_between(mid[3:], b[3:])) == pytest.approx(0.4, abs=1e-9)
