"""Skill plans chained into one (lfd_ros.core.skills.chain), against a hand-built answer."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from lfd_ros.core.skills import SkillError
from lfd_ros.core.skills.chain import chain_plans, chain_poses
from lfd_ros.core.skills.joint_plan import JointPlan
from lfd_ros.core.skills.planner import SkillPlan


def plan(name: str, n: int, duration: float, start: float) -> SkillPlan:
    """A plan of ``n`` samples over ``duration`` s whose values start at ``start``."""
    t = np.linspace(0.0, duration, n)
    q = start + np.column_stack([t, 2 * t])
    poses = np.column_stack([start + t, np.zeros((n, 2)), np.ones(n), np.zeros((n, 3))])
    joints = JointPlan(t=t, q=q, qd=np.ones_like(q), joint_names=('j1', 'j2'),
                       retime_factor=1.0)
    return SkillPlan(skill=SimpleNamespace(name=name), t=t, poses=poses,  # type: ignore[arg-type]
                     joints=joints, q_end=q[-1], gripper=np.full(n, start), duration=duration,
                     goal=poses[-1])


def test_one_plan_is_itself() -> None:
    only = plan('a', 5, 1.0, 0.0)
    assert chain_plans([only]) is only


def test_chained_plans_offset_times_and_drop_the_repeated_sample() -> None:
    a, b = plan('a', 3, 1.0, 0.0), plan('b', 4, 1.5, 1.0)
    merged = chain_plans([a, b])
    np.testing.assert_allclose(merged.joints.t, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_allclose(merged.t, merged.joints.t)
    np.testing.assert_allclose(merged.joints.q, np.vstack([a.joints.q, b.joints.q[1:]]))
    np.testing.assert_allclose(merged.joints.qd, np.ones((6, 2)))
    np.testing.assert_allclose(merged.gripper, [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(merged.poses, np.vstack([a.poses, b.poses[1:]]))
    np.testing.assert_allclose(merged.q_end, b.q_end)
    assert merged.skill.name == 'a'           # the first skill stands for all
    assert merged.joints.joint_names == ('j1', 'j2')


def test_no_plans_are_refused() -> None:
    with pytest.raises(SkillError, match='at least one'):
        chain_plans([])


def test_chained_poses_keep_every_sample() -> None:
    a, b = plan('a', 3, 1.0, 0.0), plan('b', 4, 1.5, 1.0)
    poses, t = chain_poses([a, b])
    np.testing.assert_allclose(t, [0.0, 0.5, 1.0, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_allclose(poses, np.vstack([a.poses, b.poses]))
