"""The joint-space DMP (lfd_ros.core.dmp.discrete) on analytic cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lfd_ros.core.dmp import (
    DMP,
    DMPError,
    GoalSwitching,
    NotFittedError,
    ObstacleAvoidance,
    PhaseStopping,
)
from lfd_ros.core.dmp.basis import WIDTHS, BasisFunctions, centres


def min_jerk_demo(n: int = 1000, d: int = 7, duration: float = 1.0, seed: int = 0
                  ) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    s = t / duration
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    amp = rng.uniform(0.5, 2.0, d)
    y0 = rng.uniform(-1, 1, d)
    wig = rng.uniform(-0.3, 0.3, d)
    y = y0 + amp * mj[:, None] + wig * (np.sin(2 * np.pi * s) * mj * (1 - mj) * 4)[:, None]
    return t, y


def zero_dmp(d: int, tau: float, alpha_z: float = 25.0) -> DMP:
    dmp = DMP(10, alpha_z=alpha_z)
    return dmp.set_weights(np.zeros((10, d)), y0=np.zeros(d), g=np.zeros(d), tau=tau)


def analytic_unforced(t: np.ndarray, e0: np.ndarray, v0: np.ndarray, alpha_z: float,
                      tau: float) -> np.ndarray:
    # critically damped: e'' + 2 w e' + w^2 e = 0 with w = alpha_z / (2 tau)
    w = alpha_z / (2 * tau)
    return (e0 + (v0 + w * e0) * t[:, None]) * np.exp(-w * t)[:, None]


def test_centres_are_the_papers() -> None:
    c = centres(5, 3.0)
    np.testing.assert_allclose(c, np.exp(-3.0 * np.array([0, 1, 2, 3, 4]) / 4))
    with pytest.raises(ValueError, match='valid'):
        BasisFunctions.make(5, 3.0, widths='nope')
    for name in WIDTHS:
        b = BasisFunctions.make(20, 4.6, widths=name)
        rows = b.design(np.linspace(0.01, 1, 50))
        # normalized basis times x: each row sums to x
        np.testing.assert_allclose(rows.sum(axis=1), np.linspace(0.01, 1, 50))


@pytest.mark.parametrize('integrator,tol', [('exact', 1e-10), ('rk4', 1e-8),
                                            ('semi_implicit_euler', 2e-2)])
def test_unforced_matches_analytic_solution(integrator: str, tol: float) -> None:
    tau = 0.8
    dmp = zero_dmp(3, tau)
    start, goal = np.array([1.0, -2.0, 0.5]), np.array([0.0, 1.0, 0.5])
    v0 = np.array([0.3, 0.0, -1.0])
    tr = dmp.rollout(start, goal, dt=0.001, t_end=2.0, start_velocity=v0,
                     integrator=integrator)
    ref = analytic_unforced(tr.t, start - goal, v0, 25.0, tau) + goal
    err = np.max(np.abs(tr.y - ref))
    assert err < tol, err
    if integrator == 'semi_implicit_euler':
        assert err > 1e-9  # a first-order method is not exact: the check can fail


def test_exact_rollout_matches_ode_solver_with_forcing() -> None:
    # smooth per-basis widths: the 'paper' widths are much narrower than the spacing of the
    # first centres, the forcing is then nearly piecewise constant and no integrator is accurate
    t, y = min_jerk_demo(d=3)
    dmp = DMP(20, widths='survey').fit(t, y)
    tau = dmp.tau_

    def rhs(s_t: float, s: np.ndarray) -> np.ndarray:
        x, yy, z = s[0], s[1:4], s[4:7]
        f = dmp.forcing(np.array([x]))[0]
        return np.concatenate([[-dmp.alpha_x * x / tau], z / tau,
                               (dmp.alpha_z * (dmp.beta_z * (dmp.g_ - yy) - z) + f) / tau])

    tr = dmp.rollout(dt=0.001)
    sol = solve_ivp(rhs, (0, tau), np.concatenate([[1.0], dmp.y0_, np.zeros(3)]),
                    t_eval=tr.t, rtol=1e-11, atol=1e-12, method='DOP853')
    np.testing.assert_allclose(tr.y, sol.y[1:4].T, atol=2e-6)
    np.testing.assert_allclose(tr.x, sol.y[0], atol=1e-9)


def test_fit_is_least_squares_over_every_sample_of_every_demo() -> None:
    demos = [min_jerk_demo(n=300 + 50 * j, d=2, duration=1.0 + 0.2 * j, seed=j) for j in range(3)]
    dmp = DMP(15, regularization=0.0).fit([d[0] for d in demos], [d[1] for d in demos])
    # slow obvious reference: build each row by hand and solve with lstsq
    rows, targets = [], []
    for t, y in demos:
        tau = t[-1]
        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
        for k in range(len(t)):
            x = np.exp(-dmp.alpha_x * t[k] / tau)
            psi = np.exp(-dmp.basis.h * (x - dmp.basis.c) ** 2)
            rows.append(psi * x / psi.sum())
            targets.append(tau ** 2 * ydd[k]
                           - dmp.alpha_z * (dmp.beta_z * (y[-1] - y[k]) - tau * yd[k]))
    w_ref = np.linalg.lstsq(np.array(rows), np.array(targets), rcond=None)[0]
    np.testing.assert_allclose(dmp.weights_, w_ref, rtol=1e-5, atol=1e-6 * np.abs(w_ref).max())
    assert dmp.n_demonstrations_ == 3
    np.testing.assert_allclose(dmp.tau_, np.mean([d[0][-1] for d in demos]))


def test_reproduction_within_one_percent_and_goal_reached() -> None:
    t, y = min_jerk_demo()
    dmp = DMP(50).fit(t, y)
    tr = dmp.rollout(dt=t[1] - t[0])
    rel = np.max(np.abs(tr.y - y) / np.ptp(y, axis=0))
    assert rel < 0.01, rel
    goal = y[-1] + 0.5
    tr = dmp.rollout(y[0] - 0.2, goal, t_end=3 * dmp.tau_)
    np.testing.assert_allclose(tr.y[-1], goal, atol=1e-3)
    np.testing.assert_allclose(tr.y[0], y[0] - 0.2)


def test_input_errors_are_clear() -> None:
    t, y = min_jerk_demo(d=3)
    with pytest.raises(NotFittedError, match='not fitted'):
        DMP(10).rollout()
    with pytest.raises(ValueError, match='valid'):
        DMP(10, integrator='leapfrog')
    dmp = DMP(10).fit(t, y)
    with pytest.raises(DMPError, match='goal has 2 values, the DMP has 3 dimensions'):
        dmp.rollout(goal=[1.0, 2.0])
    with pytest.raises(DMPError, match='non-finite'):
        dmp.rollout(start=[1.0, np.nan, 0.0])
    bad = y.copy()
    bad[3, 1] = np.inf
    with pytest.raises(DMPError, match='non-finite'):
        DMP(10).fit(t, bad)
    with pytest.raises(DMPError, match='dimensions'):
        DMP(10).fit([t, t], [y, y[:, :2]])
    with pytest.raises(DMPError, match='increase'):
        DMP(10).fit(t[::-1], y)


def test_phase_stopping_holds_while_blocked_and_resumes() -> None:
    t, y = min_jerk_demo(d=2)
    dmp = DMP(30).fit(t, y)
    block: dict[str, np.ndarray] = {}

    def measure(time: float, desired: np.ndarray) -> np.ndarray:
        if 0.3 <= time < 0.8:       # the arm is held where it was at t = 0.3
            return block.setdefault('held', desired.copy())
        return desired

    tr = dmp.rollout(dt=0.002, t_end=3.0, phase_stopping=PhaseStopping(alpha_e=1e6),
                     measure=measure)
    i0, i1 = np.searchsorted(tr.t, [0.35, 0.75])
    # the desired motion holds: the phase and position barely move while blocked
    assert tr.x[i0] - tr.x[i1] < 0.01 * (1 - tr.x[i0])
    assert np.max(np.abs(tr.y[i1] - tr.y[i0])) < 0.02 * np.ptp(y, axis=0).max()
    free = dmp.rollout(dt=0.002, t_end=3.0)
    assert free.x[i1] < tr.x[i1] - 0.1
    np.testing.assert_allclose(tr.y[-1], dmp.g_, atol=2e-3)   # and resumes to the goal


def test_goal_switch_reaches_new_goal_without_velocity_jump() -> None:
    t, y = min_jerk_demo(d=3)
    dmp = DMP(30).fit(t, y)
    new_goal = dmp.g_ + np.array([0.4, -0.3, 0.2])
    dt = 0.001
    switched = dmp.rollout(dt=dt, t_end=4.0, goal_changes=[(0.5, new_goal)],
                           goal_switching=GoalSwitching(alpha_g=8.0, tau_g=1.0))
    np.testing.assert_allclose(switched.y[-1], new_goal, atol=2e-3)
    base = dmp.rollout(dt=dt, t_end=4.0, integrator='rk4')
    jump = np.max(np.abs(np.diff(switched.yd, axis=0)))
    base_jump = np.max(np.abs(np.diff(base.yd, axis=0)))
    assert jump < 2.0 * base_jump, (jump, base_jump)
    # without the filter of Eq. (10) the goal jumps and the acceleration jumps with it
    hard = dmp.rollout(dt=dt, t_end=4.0, goal_changes=[(0.5, new_goal)])
    k = int(round(0.5 / dt))
    hard_step = np.max(np.abs(hard.ydd[k + 1] - hard.ydd[k]))
    soft_step = np.max(np.abs(switched.ydd[k + 1] - switched.ydd[k]))
    assert hard_step > 20 * soft_step, (hard_step, soft_step)


def test_obstacle_coupling_keeps_the_path_away() -> None:
    t = np.linspace(0, 1, 500)
    s = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    y = np.stack([s, 0.02 * np.sin(np.pi * s)], axis=1)
    dmp = DMP(30).fit(t, y)
    obstacle = np.array([[0.5, 0.0]])
    free = dmp.rollout(dt=0.001)
    avoid = dmp.rollout(dt=0.001, t_end=2.0,
                        obstacles=ObstacleAvoidance(obstacle, eta=0.5, radius=0.15))
    d_free = np.min(np.linalg.norm(free.y - obstacle, axis=1))
    d_avoid = np.min(np.linalg.norm(avoid.y - obstacle, axis=1))
    assert d_free < 0.05 < d_avoid
    np.testing.assert_allclose(avoid.y[-1], dmp.g_, atol=1e-2)


def test_start_term_keeps_the_shape_for_a_start_near_the_goal() -> None:
    """Eq. (2) of Pastor et al. 2009: the spring's pull at the start is cancelled by a term of
    the rollout's own start and goal, so a rollout that starts next to its goal runs away from
    it far less than with the paper's Eq. (1), whose forcing term holds the demonstrated
    distance (measured: about 29 % against 68 % of the demonstrated distance here)."""
    t = np.linspace(0.0, 1.0, 1000)
    y = (0.6 * (10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5))[:, None]      # min jerk, 0 -> 0.6
    plain = DMP(30).fit(t, y)
    start = DMP(30, start_term=True).fit(t, y)
    for dmp in (plain, start):   # both reproduce the demonstration itself
        tr = dmp.rollout(dt=t[1] - t[0], t_end=1.2)
        assert np.max(np.abs(tr.y[:, 0] - np.interp(tr.t, t, y[:, 0]))) < 0.02 * 0.6
    near = y[-1] - 0.03                     # 5 % of the way from the goal
    back = {}
    for name, dmp in (('plain', plain), ('start', start)):
        path = dmp.rollout(start=near, goal=y[-1], dt=0.001, t_end=1.5).y[:, 0]
        back[name] = float(near[0] - path.min())     # how far it runs away from the goal
        assert abs(path[-1] - 0.6) < 0.01
    assert back['plain'] > 0.5 * 0.6
    assert back['start'] < 0.5 * back['plain']


def test_start_term_integrators_agree_and_zero_weights_are_the_spring() -> None:
    t, y = min_jerk_demo(d=3, seed=4)
    dmp = DMP(25, start_term=True).fit(t, y)
    start, goal = y[0] + 0.2, y[-1] - 0.1
    exact = dmp.rollout(start=start, goal=goal, dt=0.001)
    stepped = dmp.rollout(start=start, goal=goal, dt=0.001, integrator='rk4')
    np.testing.assert_allclose(exact.y, stepped.y, atol=2e-3)
    # no forcing: start term alone -- from rest, the path stays on the segment start..goal
    flat = DMP(25, start_term=True).set_weights(np.zeros((25, 3)), y0=start, g=goal, tau=1.0)
    path = flat.rollout(start=start, goal=goal, dt=0.001).y
    u = (path - start) @ (goal - start) / np.dot(goal - start, goal - start)
    np.testing.assert_allclose(path, start + np.outer(u, goal - start), atol=1e-9)
    assert np.all(np.diff(u) >= -1e-9) and u[-1] > 0.95
