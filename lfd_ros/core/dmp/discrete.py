r"""The joint-space (any-dimensional) discrete DMP of Eqs. (1)-(8) of [1]_.

Learning (Eqs. (6)-(7)): for every sample of every demonstration ``j`` (own start, goal
:math:`g_j` and duration :math:`\tau_j`, phase :math:`x_k = \exp(-\alpha_x t_k / \tau_j)`),

.. math::

    f_d(t_k) = \tau_j^2 \ddot y_d(t_k) - \alpha_z\left(\beta_z (g_j - y_d(t_k))
    - \tau_j \dot y_d(t_k)\right),

(the paper divides this by :math:`\alpha_z`, which is inconsistent with Eq. (1); the inverse of
Eq. (1) is used), the rows of Eq. (8) of every demonstration are stacked and the weights solve
the regularized least-squares problem
:math:`(\Phi^T\Phi / n + \lambda I) W = \Phi^T F / n` (one column per dimension).

With ``start_term=True`` the transformation system carries the start term of Eq. (2) of [3]_
(Hoffmann et al. [4]_),

.. math::

    \tau^2 \ddot y = \alpha_z\left(\beta_z (g - y) - \tau \dot y\right)
    - \alpha_z \beta_z (g - y_0)\, x + f(x),

so that the spring's pull towards the goal, :math:`\alpha_z\beta_z (g - y_0)` at the start, is
cancelled by a term that scales with the *rollout's own* start and goal, and the forcing term
holds only the movement's shape. Learning inverts the same equation,
:math:`f_d = \tau_j^2 \ddot y_d - \alpha_z(\beta_z (g_j - y_d) - \tau_j \dot y_d)
+ \alpha_z\beta_z (g_j - y_{0,j})\, x`. Without it (the paper's Eq. (1)), the forcing learned
from a demonstration holds :math:`-\alpha_z\beta_z (g_j - y_{0,j})` early on, and a rollout
whose start lies much nearer its goal than the demonstrations' first moves *away* from the goal
by about the demonstrated distance.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [2] A. J. Ijspeert et al., "Dynamical movement primitives", Neural Computation 25(2), 2013.
.. [3] P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, "Learning and generalization of motor
   skills by learning from demonstration", ICRA 2009, Eq. (2).
.. [4] H. Hoffmann, P. Pastor, D.-H. Park, S. Schaal, "Biologically-inspired dynamical systems
   for movement generation: automatic real-time goal adaptation and obstacle avoidance",
   ICRA 2009.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lfd_ros.core.dmp.basis import BasisFunctions
from lfd_ros.core.dmp.coupling import GoalSwitching, ObstacleAvoidance, PhaseStopping
from lfd_ros.core.dmp.errors import DMPError, NotFittedError
from lfd_ros.core.dmp.integrators import INTEGRATORS, STEPPERS, exact_rollout
from lfd_ros.core.errors import ChoiceError

FloatArray = NDArray[np.float64]
Measure = Callable[[float, FloatArray], FloatArray | None]


@dataclass(frozen=True)
class Trajectory:
    """A rolled-out trajectory: times (n,), positions, velocities, accelerations (n, d), phase."""

    t: FloatArray
    y: FloatArray
    yd: FloatArray
    ydd: FloatArray
    x: FloatArray


@dataclass
class DMPState:
    """Online state of a DMP: time, phase, position ``y``, scaled velocity ``z = tau yd``,
    current goal ``g`` and the goal target ``g_target`` it moves to (Eq. (10))."""

    t: float
    x: float
    y: FloatArray
    z: FloatArray
    g: FloatArray
    g_target: FloatArray
    tau: float
    ydd: FloatArray = field(default_factory=lambda: np.zeros(0))
    y0: FloatArray = field(default_factory=lambda: np.zeros(0))   # the rollout's start

    @property
    def yd(self) -> FloatArray:
        return self.z / self.tau


def as_demos(t: ArrayLike | Sequence[ArrayLike], y: ArrayLike | Sequence[ArrayLike]
             ) -> list[tuple[FloatArray, FloatArray]]:
    """Normalize ``(t, y)`` or lists of them into a list of checked (t (n,), y (n, d)) pairs.

    Raises:
        DMPError: not as many time as position arrays (or none), a shape mismatch, fewer than 5
            samples, non-finite values, times not strictly increasing, or demonstrations of
            different dimensions (each message names the demonstration).
    """
    if isinstance(y, np.ndarray) and y.ndim <= 2 and not isinstance(t, list | tuple):
        ts, ys = [t], [y]
    else:
        ts, ys = list(t), list(y)  # type: ignore[arg-type]
    if len(ts) != len(ys) or not ts:
        msg = f'got {len(ts)} time arrays and {len(ys)} position arrays; need as many, >= 1'
        raise DMPError(msg)
    demos = []
    dims = None
    for j, (tj, yj) in enumerate(zip(ts, ys, strict=True)):
        tj = np.asarray(tj, dtype=float).reshape(-1)
        yj = np.asarray(yj, dtype=float)
        if yj.ndim == 1:
            yj = yj[:, None]
        if yj.ndim != 2 or yj.shape[0] != tj.shape[0]:
            msg = f'demonstration {j}: {tj.shape[0]} times but positions of shape {yj.shape}'
            raise DMPError(msg)
        if tj.shape[0] < 5:
            msg = f'demonstration {j}: {tj.shape[0]} samples, need at least 5'
            raise DMPError(msg)
        if not (np.all(np.isfinite(tj)) and np.all(np.isfinite(yj))):
            msg = f'demonstration {j}: non-finite values'
            raise DMPError(msg)
        if np.any(np.diff(tj) <= 0.0):
            msg = f'demonstration {j}: times must increase strictly'
            raise DMPError(msg)
        if dims is not None and yj.shape[1] != dims:
            msg = f'demonstration {j} has {yj.shape[1]} dimensions, the first has {dims}'
            raise DMPError(msg)
        dims = yj.shape[1]
        demos.append((tj - tj[0], yj))
    return demos


def check_vector(name: str, value: ArrayLike | None, n_dims: int) -> FloatArray | None:
    """A finite vector of ``n_dims`` values, or None; a clear error otherwise.

    Raises:
        DMPError: not ``n_dims`` values, or non-finite values.
    """
    if value is None:
        return None
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape[0] != n_dims:
        msg = f'{name} has {v.shape[0]} values, the DMP has {n_dims} dimensions'
        raise DMPError(msg)
    if not np.all(np.isfinite(v)):
        msg = f'{name} has non-finite values'
        raise DMPError(msg)
    return v


class DMP:
    r"""Discrete DMP, Eqs. (1)-(8) of [1]_, one transformation system per dimension, one phase.

    Parameters
    ----------
    n_basis : number N of Gaussian basis functions per dimension.
    alpha_z : gain of Eq. (1); :math:`\beta_z = \alpha_z / 4` (critical damping).
    alpha_x : phase decay of Eq. (3); the phase reaches :math:`e^{-\alpha_x}` at ``t = tau``.
    widths : basis width rule, a key of :data:`lfd_ros.core.dmp.basis.WIDTHS`.
    regularization : ridge coefficient :math:`\lambda` of the least-squares fit.
    integrator : ``'exact'`` (vectorized, open loop) or a key of ``STEPPERS``.
    start_term : the start term of Eq. (2) of [3]_ (see the module docstring): the forcing
        term then holds the shape only, and a rollout from another start keeps it.

    Raises:
        ChoiceError: an unknown ``integrator`` (the message lists the valid ones; a ``ValueError``
            too).
        DMPError: ``alpha_z`` or ``alpha_x`` <= 0, or ``regularization`` < 0.
    """

    def __init__(self, n_basis: int = 50, *, alpha_z: float = 25.0, alpha_x: float = 4.6,
                 widths: str = 'paper', regularization: float = 1e-8,
                 integrator: str = 'exact', start_term: bool = False) -> None:
        if integrator not in INTEGRATORS:
            msg = f'unknown integrator {integrator!r}; valid: {list(INTEGRATORS)}'
            raise ChoiceError(msg)
        if alpha_z <= 0 or alpha_x <= 0 or regularization < 0:
            msg = 'alpha_z and alpha_x must be > 0 and regularization >= 0'
            raise DMPError(msg)
        self.n_basis = n_basis
        self.alpha_z = float(alpha_z)
        self.beta_z = self.alpha_z / 4.0
        self.alpha_x = float(alpha_x)
        self.widths = widths
        self.regularization = float(regularization)
        self.integrator = integrator
        self.start_term = bool(start_term)
        self.basis = BasisFunctions.make(n_basis, self.alpha_x, widths)

    # ------------------------------------------------------------------ learning
    def fit(self, t: ArrayLike | Sequence[ArrayLike], y: ArrayLike | Sequence[ArrayLike]
            ) -> Self:
        """Fit the weights to one demonstration ``(t (n,), y (n, d))`` or lists of them."""
        demos = as_demos(t, y)
        phis, fds = [], []
        for tj, yj in demos:
            tau = float(tj[-1])
            yd = np.gradient(yj, tj, axis=0, edge_order=2)
            ydd = np.gradient(yd, tj, axis=0, edge_order=2)
            g = yj[-1]
            x = np.exp(-self.alpha_x * tj / tau)
            fd = tau ** 2 * ydd - self.alpha_z * (self.beta_z * (g - yj) - tau * yd)
            fds.append(fd - self._start_drive(x, g, yj[0]))
            phis.append(self.basis.design(x))
        phi = np.concatenate(phis)
        fd_all = np.concatenate(fds)
        n = phi.shape[0]
        a = phi.T @ phi / n + self.regularization * np.eye(self.n_basis)
        self.weights_ = np.linalg.solve(a, phi.T @ fd_all / n)
        self.y0_ = np.mean([yj[0] for _, yj in demos], axis=0)
        self.g_ = np.mean([yj[-1] for _, yj in demos], axis=0)
        self.tau_ = float(np.mean([tj[-1] for tj, _ in demos]))
        self.n_dims_ = int(demos[0][1].shape[1])
        self.n_demonstrations_ = len(demos)
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, 'weights_'):
            msg = 'this DMP is not fitted yet: call fit(t, y) first'
            raise NotFittedError(msg)

    def forcing(self, x: ArrayLike) -> FloatArray:
        """Eq. (4): the forcing term at phases ``x``, shape (n, n_dims)."""
        self._check_fitted()
        return self.basis.design(np.asarray(x, dtype=float)) @ self.weights_

    def _start_drive(self, x: ArrayLike, g: FloatArray, y0: FloatArray) -> FloatArray:
        """The start term of Eq. (2) of [3]_, :math:`-\\alpha_z\\beta_z (g - y_0) x`, at
        phases ``x`` (n,) -> (n, n_dims); zeros without ``start_term``."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        if not self.start_term:
            return np.zeros((xs.shape[0], np.shape(g)[-1]))
        return -self.alpha_z * self.beta_z * xs[:, None] * (np.asarray(g) - np.asarray(y0))

    def set_weights(self, weights: ArrayLike, *, y0: ArrayLike, g: ArrayLike, tau: float,
                    n_demonstrations: int = 0) -> Self:
        """Set the learned state directly (from a store or a regression of weights).

        Raises:
            DMPError: the weights are not an (n_basis, n_dims) array.
        """
        w = np.asarray(weights, dtype=float)
        if w.ndim != 2 or w.shape[0] != self.n_basis:
            msg = f'weights of shape {w.shape}, expected ({self.n_basis}, n_dims)'
            raise DMPError(msg)
        self.weights_ = w
        self.n_dims_ = int(w.shape[1])
        self.y0_ = check_vector('y0', y0, self.n_dims_)
        self.g_ = check_vector('g', g, self.n_dims_)
        self.tau_ = float(tau)
        self.n_demonstrations_ = n_demonstrations
        return self

    # ------------------------------------------------------------------ execution
    def initial_state(self, start: ArrayLike | None = None, goal: ArrayLike | None = None, *,
                      start_velocity: ArrayLike | None = None,
                      duration: float | None = None) -> DMPState:
        """The state at the start of a rollout: ``start`` and ``goal`` (default: the
        demonstrated ones), ``start_velocity`` (default 0) and ``duration`` (None or <= 0: the
        demonstrated one).

        Raises:
            DMPError: a duration that is not a positive number, or a bad start, goal or start
                velocity (:func:`check_vector`).
            NotFittedError: not fitted yet (a ``DMPError`` too).
        """
        self._check_fitted()
        y0 = check_vector('start', start, self.n_dims_)
        g = check_vector('goal', goal, self.n_dims_)
        v0 = check_vector('start velocity', start_velocity, self.n_dims_)
        tau = self.tau_ if duration is None or duration <= 0 else float(duration)
        if not np.isfinite(tau) or tau <= 0:
            msg = f'duration must be a positive number, got {duration}'
            raise DMPError(msg)
        y = self.y0_.copy() if y0 is None else y0
        gg = self.g_.copy() if g is None else g
        z = np.zeros(self.n_dims_) if v0 is None else tau * v0
        f = self.forcing(np.array([1.0]))[0] + self._start_drive(1.0, gg, y)[0]
        ydd = (self.alpha_z * (self.beta_z * (gg - y) - z) + f) / tau ** 2
        return DMPState(t=0.0, x=1.0, y=y, z=z, g=gg, g_target=gg.copy(), tau=tau, ydd=ydd,
                        y0=y.copy())

    def _deriv(self, state: DMPState, *, measured: FloatArray | None,
               phase_stopping: PhaseStopping | None, goal_switching: GoalSwitching | None,
               obstacles: ObstacleAvoidance | None) -> Callable[[FloatArray], FloatArray]:
        d = self.n_dims_
        tau = state.tau
        g_target = state.g_target
        y0 = state.y0 if state.y0.shape == state.y.shape else state.y

        def deriv(s: FloatArray) -> FloatArray:
            x, y, z, g = s[0], s[1:1 + d], s[1 + d:1 + 2 * d], s[1 + 2 * d:]
            rate = 1.0 if phase_stopping is None else phase_stopping.factor(measured, y)
            f = self.basis.design(np.array([x])) @ self.weights_
            if self.start_term:
                f = f + self._start_drive(x, g, y0)
            acc = self.alpha_z * (self.beta_z * (g - y) - z) + f[0]
            if obstacles is not None:
                acc = acc + obstacles.term(y)
            out = np.empty_like(s)
            out[0] = -self.alpha_x * x / tau * rate
            out[1:1 + d] = z / tau * rate
            out[1 + d:1 + 2 * d] = acc / tau * rate
            out[1 + 2 * d:] = (0.0 if goal_switching is None
                               else goal_switching.rate(g, g_target))
            return out

        return deriv

    def step(self, state: DMPState, dt: float, *, measured: ArrayLike | None = None,
             phase_stopping: PhaseStopping | None = None,
             goal_switching: GoalSwitching | None = None,
             obstacles: ObstacleAvoidance | None = None, integrator: str | None = None
             ) -> DMPState:
        """Advance ``state`` by ``dt`` (online use, e.g. at 1 kHz); returns a new state.

        ``measured`` is the robot's actual position for phase stopping (Eq. (9)); set
        ``state.g_target`` to switch goals (Eq. (10), needs ``goal_switching``; without it the
        goal jumps).

        Raises:
            ChoiceError: an unknown step ``integrator`` (the message lists the valid ones; a
                ``ValueError`` too).
        """
        name = integrator or (self.integrator if self.integrator != 'exact' else 'rk4')
        if name not in STEPPERS:
            msg = f'unknown step integrator {name!r}; valid: {sorted(STEPPERS)}'
            raise ChoiceError(msg)
        d = self.n_dims_
        meas = None if measured is None else np.asarray(measured, dtype=float)
        g = state.g if goal_switching is not None else state.g_target
        packed = np.concatenate([[state.x], state.y, state.z, g])
        deriv = self._deriv(state, measured=meas, phase_stopping=phase_stopping,
                            goal_switching=goal_switching, obstacles=obstacles)
        new = STEPPERS[name](packed, deriv, dt, d)
        acc = deriv(new)[1 + d:1 + 2 * d] / state.tau
        return replace(state, t=state.t + dt, x=float(new[0]), y=new[1:1 + d],
                       z=new[1 + d:1 + 2 * d], g=new[1 + 2 * d:], ydd=acc)

    def rollout(self, start: ArrayLike | None = None, goal: ArrayLike | None = None, *,
                duration: float | None = None, dt: float = 0.001, t_end: float | None = None,
                start_velocity: ArrayLike | None = None, integrator: str | None = None,
                phase_stopping: PhaseStopping | None = None, measure: Measure | None = None,
                goal_switching: GoalSwitching | None = None,
                goal_changes: Sequence[tuple[float, ArrayLike]] = (),
                obstacles: ObstacleAvoidance | None = None) -> Trajectory:
        """Roll the DMP out from ``start`` to ``goal`` (defaults: the demonstrations' means).

        ``duration`` is tau (default: the mean demonstrated duration); samples every ``dt`` up
        to ``t_end`` (default tau). Without couplings the ``exact`` vectorized integrator is
        used; with phase stopping (``measure(t, y_desired)`` gives the measured position),
        goal changes ``[(time, new_goal), ...]`` or obstacles, a step integrator.

        Raises:
            DMPError: ``dt`` is not a positive number, or a bad start, goal or duration.
            NotFittedError: not fitted yet (a ``DMPError`` too).
        """
        state = self.initial_state(start, goal, start_velocity=start_velocity,
                                   duration=duration)
        if not (np.isfinite(dt) and dt > 0):
            msg = f'dt must be a positive number, got {dt}'
            raise DMPError(msg)
        end = state.tau if t_end is None else float(t_end)
        n = int(round(end / dt)) + 1
        t = np.arange(n, dtype=np.float64) * dt
        name = integrator or self.integrator
        closed_loop = (phase_stopping is not None or bool(goal_changes)
                       or obstacles is not None)
        if name == 'exact' and not closed_loop:
            x = np.exp(-self.alpha_x * t / state.tau)
            f = self.forcing(x) + self._start_drive(x, state.g, state.y0)
            e, z = exact_rollout(state.y - state.g, state.z, f, alpha_z=self.alpha_z,
                                 beta_z=self.beta_z, tau=state.tau, dt=dt)
            y = e + state.g
            ydd = (self.alpha_z * (self.beta_z * (state.g - y) - z) + f) / state.tau ** 2
            return Trajectory(t=t, y=y, yd=z / state.tau, ydd=ydd, x=x)
        stepper = name if name in STEPPERS else 'rk4'
        changes = sorted(((float(tc), check_vector('new goal', gc, self.n_dims_))
                          for tc, gc in goal_changes), key=lambda c: c[0])
        ys, zs, xs, accs = [state.y], [state.z], [state.x], [state.ydd]
        for _k in range(1, n):
            while changes and changes[0][0] <= state.t + 1e-12:
                state.g_target = changes.pop(0)[1]  # type: ignore[assignment]
            meas = measure(state.t, state.y) if measure is not None else None
            state = self.step(state, dt, measured=meas, phase_stopping=phase_stopping,
                              goal_switching=goal_switching, obstacles=obstacles,
                              integrator=stepper)
            ys.append(state.y)
            zs.append(state.z)
            xs.append(state.x)
            accs.append(state.ydd)
        return Trajectory(t=t, y=np.array(ys), yd=np.array(zs) / state.tau, ydd=np.array(accs),
                          x=np.array(xs))
