"""Task recognition and Cartesian -> joint planning within limits (lfd_ros.core.skills)."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_task import grid_demos

from lfd_ros.core.skills import SkillError, UnreachableError
from lfd_ros.core.skills.joint_plan import cartesian_to_joint
from lfd_ros.core.skills.recognition import TaskRecognizer


def test_recognizes_known_task_and_reports_unknown() -> None:
    grasp = [d.features[:, :3] for d in grid_demos(6)]
    rng = np.random.default_rng(0)
    t = np.linspace(0, 4, 300)
    wave = [np.column_stack([np.sin(t * (1 + 0.1 * k)), np.cos(2 * t), 0.1 * t]) for k in range(4)]
    rec = TaskRecognizer(threshold=0.4).fit({'stick_grasp': grasp[:5], 'wave': wave[:3]})
    task, conf, scores = rec.predict(grasp[5])
    assert task == 'stick_grasp' and conf > 0.4 and scores['stick_grasp'] < scores['wave']
    task, _, _ = rec.predict(wave[3])
    assert task == 'wave'
    task, conf, _ = rec.predict(rng.normal(size=(200, 3)) * 3)
    assert task is None and conf < 0.4
    with pytest.raises(SkillError, match='features'):
        rec.predict(np.zeros((50, 5)))
    with pytest.raises(SkillError, match='finite'):
        rec.predict(np.full((50, 3), np.nan))


@pytest.fixture(scope='module')
def kin():  # type: ignore[no-untyped-def]
    from lfd_ros.core.kinematics import Kinematics
    from lfd_ros.sim.robots import load_robot
    robot = load_robot()
    k = Kinematics.from_mjcf(str(robot.mjcf_path), ee_frames=dict(robot.ee_site),
                             base_pose=robot.base_pose)
    q = np.zeros(k.nq)
    for n, v in robot.home.items():
        if n in k.joint_names:
            q[k.joint_names.index(n)] = v
    return k, robot.arms['right'], q


def test_cartesian_path_to_joints_retimed_within_velocity_limits(kin) -> None:  # type: ignore
    k, joints, q0 = kin
    p, q = k.fk(q0, 'right')
    t = np.linspace(0, 0.05, 11)          # far too fast: must be retimed
    path = np.array([np.concatenate([p + s * np.array([0.06, 0.0, 0.05]), q])
                     for s in np.linspace(0, 1, 11)])
    plan = cartesian_to_joint(k, 'right', t, path, q0, joints=joints)
    assert plan.retime_factor > 1.0
    idx = k.joint_indices(joints)
    assert np.all(np.abs(plan.qd) <= k.velocity_limit[idx] + 1e-9)
    full = q0.copy()
    full[idx] = plan.q[-1]
    np.testing.assert_allclose(k.fk(full, 'right')[0], path[-1, :3], atol=2e-3)


def test_unreachable_pose_is_refused(kin) -> None:  # type: ignore
    k, joints, q0 = kin
    p, q = k.fk(q0, 'right')
    path = np.array([np.concatenate([p, q]), np.concatenate([p + [2.0, 0, 0], q])])
    with pytest.raises(UnreachableError, match='not reachable'):
        cartesian_to_joint(k, 'right', np.array([0.0, 1.0]), path, q0, joints=joints)
