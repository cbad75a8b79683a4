"""Pinocchio kinematics: FK agrees with MuJoCo, IK reaches reachable poses within limits and
reports unreachable ones."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lfd_ros.core.errors import KinematicsError
from lfd_ros.core.kinematics import Kinematics
from lfd_ros.sim import scene
from lfd_ros.sim.robots import jvrc1_dir, load_robot

needs_jvrc1 = pytest.mark.skipif(jvrc1_dir() is None, reason='JVRC1 model not found')


def _setup(name: str) -> tuple[Kinematics, mujoco.MjModel, list[str]]:
    robot = load_robot(name)
    kin = Kinematics.from_mjcf(scene.robot_xml(robot), ee_frames=robot.ee_site,
                               base_pose=robot.base_pose)
    model = scene.build_model(robot, scene.scene_config(robot))
    return kin, model, robot.arms['right']


@pytest.fixture(scope='module', params=['default', pytest.param('jvrc1', marks=needs_jvrc1)])
def setup(request: pytest.FixtureRequest) -> tuple[Kinematics, mujoco.MjModel, list[str]]:
    return _setup(request.param)


def test_fk_matches_mujoco(setup: tuple[Kinematics, mujoco.MjModel, list[str]]) -> None:
    kin, model, _ = setup
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(kin.lower), kin.lower, -1.0)
    hi = np.where(np.isfinite(kin.upper), kin.upper, 1.0)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        for i, name in enumerate(kin.joint_names):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q[i]
        mujoco.mj_kinematics(model, data)
        for hand in ('right', 'left'):
            pos, quat = kin.fk(q, hand)
            site = data.site(kin.model.frames[kin._frames[hand]].name)
            np.testing.assert_allclose(pos, site.xpos, atol=1e-9)
            ref = np.empty(4)
            mujoco.mju_mat2Quat(ref, site.xmat)
            assert abs(abs(float(np.dot(quat, ref))) - 1.0) < 1e-9


def test_ik_reaches_reachable_poses_within_limits(
        setup: tuple[Kinematics, mujoco.MjModel, list[str]]) -> None:
    kin, _, arm = setup
    rng = np.random.default_rng(1)
    idx = kin.joint_indices(arm)
    q_home = np.zeros(kin.nq)
    reached = 0
    for _ in range(30):
        q_true = q_home.copy()
        q_true[idx] = rng.uniform(0.7 * kin.lower[idx], 0.7 * kin.upper[idx])
        pos, quat = kin.fk(q_true, 'right')
        q0 = q_true.copy()
        q0[idx] += rng.normal(0, 0.15, len(idx))
        res = kin.ik('right', pos, quat, q0, joints=arm)
        assert np.all(res.q >= kin.lower - 1e-12) and np.all(res.q <= kin.upper + 1e-12)
        others = np.setdiff1d(np.arange(kin.nq), idx)
        np.testing.assert_array_equal(res.q[others], np.clip(q0, kin.lower, kin.upper)[others])
        if res.success:
            reached += 1
            p, _ = kin.fk(res.q, 'right')
            assert np.linalg.norm(p - pos) < 1e-4
    assert reached >= 27


def test_ik_reports_unreachable(setup: tuple[Kinematics, mujoco.MjModel, list[str]]) -> None:
    kin, _, arm = setup
    q0 = np.zeros(kin.nq)
    res = kin.ik('right', [2.0, -0.3, 1.2], None, q0, joints=arm)   # 2 m away: out of reach
    assert not res.success and res.pos_error > 1.0
    assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)
    # tracked as closely as possible: the hand points at the target
    p_before, _ = kin.fk(q0, 'right')
    p_after, _ = kin.fk(res.q, 'right')
    target = np.array([2.0, -0.3, 1.2])
    assert np.linalg.norm(p_after - target) < np.linalg.norm(p_before - target)


def test_bad_inputs_raise_kinematics_error() -> None:
    kin, _, _ = _setup('default')
    with pytest.raises(KinematicsError, match='unknown hand'):
        kin.fk(np.zeros(kin.nq), 'middle')
    with pytest.raises(KinematicsError, match='joints'):
        kin.fk(np.zeros(3), 'right')
    with pytest.raises(KinematicsError, match='not in the model'):
        Kinematics.from_mjcf(scene.robot_xml(load_robot('default')), ee_frames={'r': 'nope'})
    with pytest.raises(KinematicsError, match='does not exist'):
        Kinematics.from_mjcf('/nonexistent/robot.xml', ee_frames={})
