r"""Cartesian DMP: position plus unit-quaternion orientation, quaternion-logarithm formulation.

The position is a 3-D DMP of Eqs. (1)-(8) of [1]_. The orientation is encoded through the
quaternion logarithm of Sec. II-B of [1]_ (Ude et al. [3]_): the orientation error with respect
to the goal,

.. math::

    e_q(t) = 2 \operatorname{Log}^q(g_q * \bar q(t)) \in \mathbb{R}^3,

follows a DMP transformation system whose attractor is :math:`e_q = 0`:

.. math::

    \tau \dot\eta = \alpha_z(\beta_z (0 - e_q) - \eta) + f_q(x), \qquad \tau \dot e_q = \eta,

and the orientation is recovered as :math:`q = \overline{\operatorname{Exp}^q(e_q / 2)} * g_q`,
which is a unit quaternion by construction. This is the logarithmic-error formulation of the
orientation DMP (Koutras and Doulgeri [5]_, presented with Ude's in the survey of Saveriano et
al. [4]_, Sec. 3.2): unlike integrating :math:`\dot q = \frac12 \omega * q`, it keeps unit norm
exactly, converges to the goal orientation, and is linear in :math:`e_q`, so the rollout is
vectorized as for joint DMPs. Position and orientation share one phase.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [3] A. Ude et al., "Orientation in Cartesian space dynamic movement primitives", ICRA 2014.
.. [4] M. Saveriano et al., "Dynamic movement primitives in robotics: a tutorial survey", 2023.
.. [5] A. Koutras, Z. Doulgeri, "A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space", CoRL 2019.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.dmp.coupling import GoalSwitching, ObstacleAvoidance, PhaseStopping
from lfd_ros.core.dmp.discrete import DMP, Measure, as_demos
from lfd_ros.core.dmp.errors import DMPError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CartesianTrajectory:
    """Rolled-out poses: times, positions (n, 3), unit quaternions wxyz (n, 4), velocities."""

    t: FloatArray
    position: FloatArray
    orientation: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray
    x: FloatArray

    @property
    def poses(self) -> FloatArray:
        """(n, 7): x y z qw qx qy qz."""
        return np.hstack([self.position, self.orientation])


def mean_quaternion(qs: ArrayLike) -> FloatArray:
    """Chordal mean of unit quaternions (sign-aligned to the first)."""
    q = np.atleast_2d(np.asarray(qs, dtype=float))
    q = np.where((q @ q[0])[:, None] < 0, -q, q)
    return quat.normalize(q.mean(axis=0))


def check_pose(name: str, pose: ArrayLike | None) -> FloatArray | None:
    """``pose`` as a checked 7-vector ``x y z qw qx qy qz``, or None.

    Raises:
        DMPError: not 7 values, non-finite values, or a zero quaternion.
    """
    if pose is None:
        return None
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.shape[0] != 7:
        msg = f'{name} has {p.shape[0]} values, a pose has 7 (x y z qw qx qy qz)'
        raise DMPError(msg)
    if not np.all(np.isfinite(p)):
        msg = f'{name} has non-finite values'
        raise DMPError(msg)
    n = np.linalg.norm(p[3:])
    if n < 1e-6:
        msg = f'{name} has a zero quaternion'
        raise DMPError(msg)
    return np.concatenate([p[:3], p[3:] / n])


class CartesianDMP:
    """Position + orientation DMP (see module docstring); hyperparameters as :class:`DMP`."""

    def __init__(self, n_basis: int = 50, *, alpha_z: float = 25.0, alpha_x: float = 4.6,
                 widths: str = 'paper', regularization: float = 1e-8,
                 integrator: str = 'exact', start_term: bool = False) -> None:
        self.dmp = DMP(n_basis, alpha_z=alpha_z, alpha_x=alpha_x, widths=widths,
                       regularization=regularization, integrator=integrator,
                       start_term=start_term)
        self.n_basis = n_basis

    @property
    def weights_(self) -> FloatArray:
        """(n_basis, 6): position then orientation-error forcing weights."""
        return self.dmp.weights_

    def fit(self, t: ArrayLike | Sequence[ArrayLike], poses: ArrayLike | Sequence[ArrayLike]
            ) -> Self:
        """Fit to poses (n, 7) = x y z qw qx qy qz, one demonstration or lists of them.

        Raises:
            DMPError: a demonstration without 7 pose columns, or the demonstrations' own problems
                (:func:`~lfd_ros.core.dmp.discrete.as_demos`).
        """
        demos = as_demos(t, poses)
        ts, ys, starts, goals = [], [], [], []
        for j, (tj, pj) in enumerate(demos):
            if pj.shape[1] != 7:
                msg = f'demonstration {j} has {pj.shape[1]} columns, poses need 7'
                raise DMPError(msg)
            q = quat.make_continuous(quat.normalize(pj[:, 3:]))
            e = quat.error(q[-1], q)
            ts.append(tj)
            ys.append(np.hstack([pj[:, :3], e]))
            starts.append(np.concatenate([pj[0, :3], q[0]]))
            goals.append(np.concatenate([pj[-1, :3], q[-1]]))
        self.dmp.fit(ts, ys)
        s, g = np.array(starts), np.array(goals)
        self.y0_ = np.concatenate([s[:, :3].mean(axis=0), mean_quaternion(s[:, 3:])])
        self.g_ = np.concatenate([g[:, :3].mean(axis=0), mean_quaternion(g[:, 3:])])
        self.tau_ = self.dmp.tau_
        self.n_demonstrations_ = len(demos)
        return self

    def set_weights(self, weights: ArrayLike, *, y0: ArrayLike, g: ArrayLike, tau: float,
                    n_demonstrations: int = 0) -> Self:
        """Set the learned state directly (from a store or a regression of weights).

        Raises:
            DMPError: the weights have not 6 columns (3 position, 3 orientation), or a bad ``y0``
                or ``g`` pose.
        """
        y0c, gc = check_pose('y0', y0), check_pose('g', g)
        assert y0c is not None and gc is not None
        self.dmp.set_weights(weights, y0=np.zeros(6), g=np.zeros(6), tau=tau,
                             n_demonstrations=n_demonstrations)
        if self.dmp.n_dims_ != 6:
            msg = f'Cartesian weights need 6 columns, got {self.dmp.n_dims_}'
            raise DMPError(msg)
        self.y0_, self.g_, self.tau_ = y0c, gc, float(tau)
        self.n_demonstrations_ = n_demonstrations
        return self

    def rollout(self, start: ArrayLike | None = None, goal: ArrayLike | None = None, *,
                duration: float | None = None, dt: float = 0.001, t_end: float | None = None,
                integrator: str | None = None, phase_stopping: PhaseStopping | None = None,
                measure: Measure | None = None, goal_switching: GoalSwitching | None = None,
                goal_changes: Sequence[tuple[float, ArrayLike]] = (),
                obstacles: ObstacleAvoidance | None = None) -> CartesianTrajectory:
        """Roll out from pose ``start`` to pose ``goal`` (7 values each; defaults: the means).

        Goal changes carry new poses; the orientation goal then follows the same first-order
        filter on the sphere, and the error is re-expressed in the moving goal.

        Raises:
            DMPError: not fitted yet, or a bad start, goal, duration or ``dt``.
        """
        if not hasattr(self, 'y0_'):
            msg = 'this CartesianDMP is not fitted yet: call fit(t, poses) first'
            raise DMPError(msg)
        s = check_pose('start', start)
        g = check_pose('goal', goal)
        s = self.y0_ if s is None else s
        g = self.g_ if g is None else g
        y0 = np.concatenate([s[:3], quat.error(g[3:], s[3:])])
        g6 = np.concatenate([g[:3], np.zeros(3)])
        closed = phase_stopping is not None or bool(goal_changes) or obstacles is not None
        if not closed:
            tr = self.dmp.rollout(y0, g6, duration=duration, dt=dt, t_end=t_end,
                                  integrator=integrator)
            q = quat.from_error(g[3:], tr.y[:, 3:])
            return CartesianTrajectory(t=tr.t, position=tr.y[:, :3], orientation=q,
                                       velocity=tr.yd[:, :3],
                                       angular_velocity=angular_velocity(q, dt), x=tr.x)
        return self._closed_loop(y0, g, duration=duration, dt=dt, t_end=t_end,
                                 integrator=integrator, phase_stopping=phase_stopping,
                                 measure=measure, goal_switching=goal_switching,
                                 goal_changes=goal_changes, obstacles=obstacles)

    def _closed_loop(self, y0: FloatArray, g: FloatArray, *, duration: float | None, dt: float,
                     t_end: float | None, integrator: str | None,
                     phase_stopping: PhaseStopping | None, measure: Measure | None,
                     goal_switching: GoalSwitching | None,
                     goal_changes: Sequence[tuple[float, ArrayLike]],
                     obstacles: ObstacleAvoidance | None) -> CartesianTrajectory:
        state = self.dmp.initial_state(y0, np.concatenate([g[:3], np.zeros(3)]),
                                       duration=duration)
        end = state.tau if t_end is None else float(t_end)
        n = int(round(end / dt)) + 1
        changes = sorted(((float(tc), check_pose('new goal', gc)) for tc, gc in goal_changes),
                         key=lambda c: c[0])
        gq, gq_target = g[3:].copy(), g[3:].copy()
        pos, ori, xs = [state.y[:3].copy()], [quat.from_error(gq, state.y[3:])], [state.x]
        for _ in range(1, n):
            while changes and changes[0][0] <= state.t + 1e-12:
                new = changes.pop(0)[1]
                assert new is not None
                state.g_target = np.concatenate([new[:3], np.zeros(3)])
                gq_target = new[3:]
                if goal_switching is None:
                    q_now = quat.from_error(gq, state.y[3:])
                    gq = gq_target
                    state.y = np.concatenate([state.y[:3], quat.error(gq, q_now)])
            meas = None
            if measure is not None:
                m = measure(state.t, np.concatenate([state.y[:3],
                                                     quat.from_error(gq, state.y[3:])]))
                if m is not None:
                    m = np.asarray(m, dtype=float)
                    meas = np.concatenate([m[:3], quat.error(gq, m[3:])]) if m.shape[0] == 7 \
                        else m
            state = self.dmp.step(state, dt, measured=meas, phase_stopping=phase_stopping,
                                  goal_switching=goal_switching, obstacles=obstacles,
                                  integrator=integrator if integrator != 'exact' else None)
            q = quat.from_error(gq, state.y[3:])
            if goal_switching is not None and not np.allclose(gq, gq_target):
                step = goal_switching.alpha_g * dt / goal_switching.tau_g
                gq = quat.normalize(quat.multiply(quat.exp(0.5 * step * quat.error(gq_target,
                                                                                   gq)), gq))
                state.y = np.concatenate([state.y[:3], quat.error(gq, q)])
            state.g = np.concatenate([state.g[:3], np.zeros(3)])
            pos.append(state.y[:3].copy())
            ori.append(q)
            xs.append(state.x)
        p = np.array(pos)
        q = np.array(ori)
        t = np.arange(n, dtype=np.float64) * dt
        return CartesianTrajectory(t=t, position=p, orientation=q,
                                   velocity=np.gradient(p, dt, axis=0),
                                   angular_velocity=angular_velocity(q, dt), x=np.array(xs))


def angular_velocity(q: FloatArray, dt: float) -> FloatArray:
    r"""World-frame angular velocity :math:`\omega_k = 2 \operatorname{Log}^q(q_{k+1} \bar q_k)
    / \Delta t` (last sample repeated)."""
    if q.shape[0] < 2:
        return np.zeros((q.shape[0], 3))
    w = 2.0 * quat.log(quat.multiply(q[1:], quat.conjugate(q[:-1]))) / dt
    return np.vstack([w, w[-1:]])
