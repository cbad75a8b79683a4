"""Quaternion algebra and the Cartesian DMP (lfd_ros.core.dmp.quaternion / .cartesian)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd_ros.core.dmp import CartesianDMP, DMPError, GoalSwitching
from lfd_ros.core.dmp import quaternion as quat


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def pose_demo(n: int = 1000, seed: int = 0, duration: float = 1.0) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0, duration, n)
    s = t / duration
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    p0, p1 = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
    bump = 4 * mj * (1 - mj)                  # starts and ends at rest
    pos = p0 + (p1 - p0) * mj[:, None] + 0.05 * bump[:, None]
    q0 = quat.normalize(rng.normal(size=4))
    r = rng.normal(size=3)
    r = r / np.linalg.norm(r) * 1.5          # 1.5 rad rotation, with a wobble
    rot = quat.exp(0.5 * (r[None, :] * mj[:, None]
                          + 0.1 * (bump * np.sin(2 * np.pi * s))[:, None] * np.array([1.0, 0, 0])))
    q = quat.multiply(rot, q0)
    return t, np.hstack([pos, q])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_log_is_the_inverse_of_exp(r: list[float]) -> None:
    v = np.array(r)
    if np.linalg.norm(v) >= np.pi / 2 - 1e-6:  # Log returns the shorter arc
        v = v / np.linalg.norm(v) * (np.pi / 2 - 1e-3)
    q = quat.exp(v)
    np.testing.assert_allclose(np.linalg.norm(q), 1.0)
    np.testing.assert_allclose(quat.log(q), v, atol=1e-9)


def test_log_matches_paper_definition_and_error_is_rotation_vector() -> None:
    q = axis_angle([0, 0, 1], 0.8)
    # Log(q) = arccos(nu) u / |u|
    np.testing.assert_allclose(quat.log(q), np.arccos(q[0]) * q[1:] / np.linalg.norm(q[1:]))
    np.testing.assert_allclose(quat.log(np.array([1.0, 0, 0, 0])), 0.0)
    a = axis_angle([1, 0, 0], 0.3)
    b = quat.multiply(axis_angle([0, 1, 0], 0.5), a)
    np.testing.assert_allclose(quat.error(b, a), [0, 0.5, 0], atol=1e-12)
    np.testing.assert_allclose(quat.from_error(b, quat.error(b, a)), a, atol=1e-12)


def test_reproduces_demo_keeps_unit_norm_and_reaches_goal() -> None:
    t, poses = pose_demo()
    dmp = CartesianDMP(50).fit(t, poses)
    assert dmp.weights_.shape == (50, 6)
    tr = dmp.rollout(dt=t[1] - t[0])
    np.testing.assert_allclose(np.linalg.norm(tr.orientation, axis=1), 1.0, atol=1e-12)
    pos_err = np.max(np.abs(tr.position - poses[:, :3]) / np.ptp(poses[:, :3], axis=0))
    assert pos_err < 0.01, pos_err
    ang = quat.angle_between(tr.orientation, poses[:, 3:])
    assert np.max(ang) < 0.01 * 1.5, np.max(ang)
    # a new goal orientation and position, reached
    goal = np.concatenate([poses[-1, :3] + 0.2,
                           quat.multiply(axis_angle([1, 1, 0], 0.7), poses[-1, 3:])])
    tr = dmp.rollout(goal=goal, t_end=3 * dmp.tau_)
    np.testing.assert_allclose(np.linalg.norm(tr.orientation, axis=1), 1.0, atol=1e-12)
    assert quat.angle_between(tr.orientation[-1], goal[3:]) < 1e-3
    np.testing.assert_allclose(tr.position[-1], goal[:3], atol=1e-3)


def test_goal_switch_of_orientation_keeps_unit_norm_and_reaches_new_goal() -> None:
    t, poses = pose_demo(n=400)
    dmp = CartesianDMP(20).fit(t, poses)
    new = np.concatenate([poses[-1, :3] - 0.1,
                          quat.multiply(axis_angle([0, 0, 1], 0.5), poses[-1, 3:])])
    tr = dmp.rollout(dt=0.002, t_end=4.0, goal_changes=[(0.4, new)],
                     goal_switching=GoalSwitching(alpha_g=8.0))
    np.testing.assert_allclose(np.linalg.norm(tr.orientation, axis=1), 1.0, atol=1e-9)
    assert quat.angle_between(tr.orientation[-1], new[3:]) < 2e-3
    np.testing.assert_allclose(tr.position[-1], new[:3], atol=2e-3)
    # no jump in the angular velocity at the switch
    jumps = np.linalg.norm(np.diff(tr.angular_velocity, axis=0), axis=1)
    assert np.max(jumps[150:250]) < 3 * np.max(jumps[250:]) + 1e-6 or np.max(jumps) < 0.2


def test_pose_errors_are_clear() -> None:
    t, poses = pose_demo(n=100)
    with pytest.raises(DMPError, match='6 columns, poses need 7'):
        CartesianDMP(10).fit(t, poses[:, :6])
    dmp = CartesianDMP(10).fit(t, poses)
    with pytest.raises(DMPError, match='goal has 3 values'):
        dmp.rollout(goal=[1, 2, 3])
    with pytest.raises(DMPError, match='zero quaternion'):
        dmp.rollout(goal=[0, 0, 0, 0, 0, 0, 0])
