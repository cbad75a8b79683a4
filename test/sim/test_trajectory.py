"""JointTrajectoryController semantics of lfd_ros.sim.trajectory (ROS-free part)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from lfd_ros.sim.errors import TrajectoryError
from lfd_ros.sim.trajectory import (
    JointTrajectory,
    TrajectoryController,
    evaluate,
    segment_coefficients,
)

JOINTS = ['a', 'b', 'c']


def ctl() -> TrajectoryController:
    return TrajectoryController(JOINTS)


def test_linear_cubic_quintic_kinds() -> None:
    c = ctl()
    q, qd = np.zeros(3), np.zeros(3)
    assert c.set(JointTrajectory(('a',), (1.0,), ((1.0,),)), 0.0, q, qd) == 'linear'
    assert c.set(JointTrajectory(('a',), (1.0,), ((1.0,),), ((0.0,),)), 0.0, q, qd) == 'cubic'
    assert c.set(JointTrajectory(('a',), (1.0,), ((1.0,),), ((0.0,),), ((0.0,),)), 0.0, q,
                 qd) == 'quintic'


def test_linear_interpolation_is_linear() -> None:
    c = ctl()
    c.set(JointTrajectory(('b',), (2.0,), ((1.0,),)), 10.0, np.zeros(3), np.zeros(3))
    idx, p, v, done = c.sample(11.0)
    assert list(idx) == [1] and p[0] == pytest.approx(0.5) and v[0] == pytest.approx(0.5)
    assert not done
    _, p, v, done = c.sample(12.5)
    assert p[0] == 1.0 and v[0] == 0.0 and done
    assert c.sample(13.0) is None        # finished: the joint holds (the caller keeps it)


def test_cubic_matches_hermite_reference() -> None:
    rng = np.random.default_rng(3)
    p0, p1, v0, v1 = rng.normal(size=(4, 2))
    coefs = segment_coefficients(p0, v0, np.zeros(2), p1, v1, np.zeros(2), 1.7, 'cubic')
    ref = CubicHermiteSpline([0.0, 1.7], np.vstack([p0, p1]), np.vstack([v0, v1]))
    for tau in np.linspace(0, 1.7, 9):
        p, v, _ = evaluate(coefs, tau)
        np.testing.assert_allclose(p, ref(tau), atol=1e-12)
        np.testing.assert_allclose(v, ref(tau, 1), atol=1e-12)


def test_quintic_meets_its_boundary_conditions() -> None:
    rng = np.random.default_rng(4)
    p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 3))
    T = 0.8
    coefs = segment_coefficients(p0, v0, a0, p1, v1, a1, T, 'quintic')
    for tau, (p, v, a) in ((0.0, (p0, v0, a0)), (T, (p1, v1, a1))):
        pe, ve, ae = evaluate(coefs, tau)
        np.testing.assert_allclose(pe, p, atol=1e-10)
        np.testing.assert_allclose(ve, v, atol=1e-9)
        np.testing.assert_allclose(ae, a, atol=1e-8)


@pytest.mark.parametrize(('traj', 'reason'), [
    (JointTrajectory(('a', 'b'), (1.0, 1.0), ((0, 0), (1, 1))), 'increase strictly'),
    (JointTrajectory(('a', 'b'), (1.0, 0.5), ((0, 0), (1, 1))), 'increase strictly'),
    (JointTrajectory(('a', 'zz'), (1.0,), ((0, 0),)), 'unknown joints'),
    (JointTrajectory(('a', 'a'), (1.0,), ((0, 0),)), 'repeat'),
    (JointTrajectory(('a', 'b'), (1.0,), ((0,),)), 'positions'),
    (JointTrajectory(('a',), (1.0, 2.0), ((0,), (1,)), ((0,),)), 'velocities'),
    (JointTrajectory(('a',), (1.0,), ((float('nan'),),)), 'NaN'),
    (JointTrajectory(('a',), (1.0,), ((0,),), (), ((0,),)), 'without velocities'),
    (JointTrajectory((), (), ()), 'no joints'),
    (JointTrajectory(('a',), (), ()), 'no points'),
])
def test_invalid_trajectories_are_rejected_whole(traj: JointTrajectory, reason: str) -> None:
    c = ctl()
    good = JointTrajectory(('c',), (1.0,), ((2.0,),))
    c.set(good, 0.0, np.zeros(3), np.zeros(3))
    with pytest.raises(TrajectoryError, match=reason):
        c.set(traj, 0.5, np.zeros(3), np.zeros(3))
    idx, p, _, _ = c.sample(0.5)       # the running trajectory is untouched
    assert list(idx) == [2] and p[0] == pytest.approx(1.0)


def test_new_trajectory_replaces_the_running_one() -> None:
    c = ctl()
    c.set(JointTrajectory(('a',), (2.0,), ((2.0,),)), 0.0, np.zeros(3), np.zeros(3))
    c.set(JointTrajectory(('b',), (1.0,), ((-1.0,),)), 1.0, np.array([1.0, 0, 0]), np.zeros(3))
    idx, p, _, _ = c.sample(1.5)
    assert list(idx) == [1] and p[0] == pytest.approx(-0.5)


def test_future_start_time_holds_until_then() -> None:
    c = ctl()
    c.set(JointTrajectory(('a',), (1.0,), ((1.0,),), start_time=5.0), 2.0, np.zeros(3),
          np.zeros(3))
    assert c.sample(4.9) is None
    _, p, _, _ = c.sample(5.5)
    assert p[0] == pytest.approx(0.5)


# -- issue 14 item 6: as JTC takes them -------------------------------------------------------
def test_a_trajectory_ending_in_the_past_is_rejected_and_the_running_one_kept() -> None:
    c = ctl()
    c.set(JointTrajectory(('a',), (5.0,), ((1.0,),)), 0.0, np.zeros(3), np.zeros(3))
    with pytest.raises(TrajectoryError, match='ends in the past'):
        # stamped to start at 1 s, ends at 3 s; now is 10 s (JTC rejects it)
        c.set(JointTrajectory(('a',), (2.0,), ((1.0,),), start_time=1.0), 10.0,
              np.zeros(3), np.zeros(3))
    assert c.active
    # a future start, or one still running, is accepted
    c.set(JointTrajectory(('a',), (2.0,), ((1.0,),), start_time=9.0), 10.0, np.zeros(3),
          np.zeros(3))


def test_targets_beyond_the_limits_are_refused_or_clipped_as_configured() -> None:
    limits = {'a': (-1.0, 1.0), 'b': (0.0, 0.5)}
    c = TrajectoryController(JOINTS, limits=limits)
    bad = JointTrajectory(('a', 'b'), (1.0, 2.0), ((0.5, 0.2), (1.2, 0.2)))
    with pytest.raises(TrajectoryError, match=r'point 1 puts a at 1\.2.*\[-1, 1\].*refuse'):
        c.set(bad, 0.0, np.zeros(3), np.zeros(3))
    assert not c.active
    c = TrajectoryController(JOINTS, limits=limits, limit_policy='clip')
    c.set(bad, 0.0, np.zeros(3), np.zeros(3))
    assert c.clipped == ('a',)
    _, p, _, done = c.sample(5.0)
    assert done and p.tolist() == [1.0, 0.2]
    with pytest.raises(TrajectoryError, match='limit_policy'):
        TrajectoryController(JOINTS, limit_policy='ignore')


def test_goal_tolerances_and_goal_time_say_whether_it_arrived() -> None:
    c = TrajectoryController(JOINTS, goal_tolerance={'a': 0.01, 'b': 0.01}, goal_time=0.5)
    c.set(JointTrajectory(('a', 'b'), (1.0,), ((1.0, 0.5),)), 0.0, np.zeros(3), np.zeros(3))
    assert c.check(0.5, np.zeros(3)) is None                  # still running
    c.sample(1.0)                                              # over: awaits its judgement
    assert c.check(1.2, np.array([0.9, 0.5, 0.0])) is None     # a off, goal time not over
    out = c.check(1.3, np.array([0.995, 0.5, 0.0]))
    assert out is not None and out.arrived and 'arrived' in out.message
    assert c.check(1.4, np.zeros(3)) is None                   # reported once
    c.set(JointTrajectory(('a', 'b'), (1.0,), ((1.0, 0.5),)), 2.0, np.zeros(3), np.zeros(3))
    c.sample(3.0)
    assert c.check(3.4, np.array([0.5, 0.5, 0.0])) is None
    out = c.check(3.5, np.array([0.5, 0.5, 0.0]))
    assert out is not None and not out.arrived
    assert 'a 0.5 > 0.01' in out.message and out.errors[0] == pytest.approx(0.5)
