r"""Joint trajectories with the semantics of ros2_controllers' JointTrajectoryController (Jazzy).

- joints a trajectory does not name hold their position;
- ``time_from_start`` must increase strictly;
- a start time of 0 (``header.stamp`` 0) means start now;
- positions only -> linear, positions + velocities -> cubic, + accelerations -> quintic
  interpolation between points; from the current commanded state to the first point likewise;
- a new trajectory replaces the running one;
- an invalid trajectory is rejected whole (:class:`TrajectoryError` naming the reason) and never
  half-executed.

Each segment of duration :math:`T` between states :math:`(p_0, v_0, a_0)` and
:math:`(p_1, v_1, a_1)` is the polynomial of [1]_ (Eq. 2.5 for the cubic, 2.6 for the quintic):

.. math::

    q(\tau) = \sum_{k=0}^{5} c_k \tau^k, \quad c_0 = p_0,\ c_1 = v_0,\ c_2 = a_0 / 2,

with :math:`c_3..c_5` fixed by the end state (:math:`c_4 = c_5 = 0` and :math:`a` free for the
cubic; :math:`c_2..c_5 = 0` and :math:`c_1 = (p_1 - p_0)/T` for the linear case).

References
----------
.. [1] L. Biagiotti and C. Melchiorri, "Trajectory Planning for Automatic Machines and Robots",
   Springer, 2008.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfd_ros.sim.errors import TrajectoryError


@dataclass(frozen=True)
class JointTrajectory:
    """A trajectory as received: joint names, point times (s from start) and values.

    ``velocities`` / ``accelerations`` are per-point lists; an empty list means "not given".
    ``start_time`` is in simulation seconds; 0 means "start now".
    """

    joint_names: tuple[str, ...]
    times: tuple[float, ...]
    positions: tuple[tuple[float, ...], ...]
    velocities: tuple[tuple[float, ...], ...] = ()
    accelerations: tuple[tuple[float, ...], ...] = ()
    start_time: float = 0.0


@dataclass(frozen=True)
class _Plan:
    index: np.ndarray        # controlled-joint index of each trajectory joint
    knots: np.ndarray        # (m + 1,) absolute times, knots[0] = start
    coefs: np.ndarray        # (m, n, 6) polynomial coefficients per segment and joint
    final: np.ndarray        # (n,) last position
    kind: str


def _uniform(rows: Sequence[Sequence[float]], n_points: int, n_joints: int,
             what: str) -> np.ndarray | None:
    """Per-point values -> (m, n) array, None if absent everywhere; error if mixed."""
    lengths = [len(r) for r in rows] + [0] * (n_points - len(rows))
    if all(k == 0 for k in lengths):
        return None
    bad = [i for i, k in enumerate(lengths) if k != n_joints]
    if bad:
        msg = (f'point {bad[0]} has {lengths[bad[0]]} {what} for {n_joints} joints '
               f'({what} must be given for every point or for none)')
        raise TrajectoryError(msg)
    arr = np.asarray(rows, dtype=float)
    if not np.all(np.isfinite(arr)):
        msg = f'{what} hold NaN or infinite values'
        raise TrajectoryError(msg)
    return arr


def validate(traj: JointTrajectory, joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray | None,
                                                                   np.ndarray | None]:
    """Check ``traj`` against the controlled ``joints``; returns index, times, p, v, a arrays.

    Raises TrajectoryError with the first reason found.
    """
    names = list(traj.joint_names)
    if not names:
        raise TrajectoryError('the trajectory names no joints')
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        msg = f'joint names repeat: {dup}'
        raise TrajectoryError(msg)
    known = {n: i for i, n in enumerate(joints)}
    unknown = [n for n in names if n not in known]
    if unknown:
        msg = f'unknown joints {unknown}; controlled joints: {list(joints)}'
        raise TrajectoryError(msg)
    m = len(traj.positions)
    if m == 0:
        raise TrajectoryError('the trajectory has no points')
    if len(traj.times) != m:
        msg = f'{len(traj.times)} times for {m} points'
        raise TrajectoryError(msg)
    times = np.asarray(traj.times, dtype=float)
    if not np.all(np.isfinite(times)) or times[0] < 0:
        msg = f'time_from_start must be finite and >= 0, got {times.tolist()}'
        raise TrajectoryError(msg)
    steps = np.diff(times)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        msg = (f'time_from_start must increase strictly: point {i} at {times[i]:.6g} s '
               f'follows {times[i - 1]:.6g} s')
        raise TrajectoryError(msg)
    n = len(names)
    pos = _uniform(traj.positions, m, n, 'positions')
    if pos is None:
        raise TrajectoryError('the trajectory points have no positions')
    vel = _uniform(traj.velocities, m, n, 'velocities')
    acc = _uniform(traj.accelerations, m, n, 'accelerations')
    if acc is not None and vel is None:
        raise TrajectoryError('accelerations are given without velocities')
    if not np.isfinite(traj.start_time) or traj.start_time < 0:
        msg = f'start time must be >= 0 (0 = now), got {traj.start_time}'
        raise TrajectoryError(msg)
    index = np.array([known[nm] for nm in names], dtype=int)
    return index, times, pos, vel, acc  # type: ignore[return-value]


def segment_coefficients(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray,
                         v1: np.ndarray, a1: np.ndarray, duration: float,
                         kind: str) -> np.ndarray:
    """(n, 6) coefficients of the linear / cubic / quintic segment (module docstring)."""
    T = float(duration)
    c = np.zeros((p0.shape[0], 6))
    c[:, 0] = p0
    if kind == 'linear':
        c[:, 1] = (p1 - p0) / T
    elif kind == 'cubic':
        c[:, 1] = v0
        c[:, 2] = (3 * (p1 - p0) - (2 * v0 + v1) * T) / T ** 2
        c[:, 3] = (2 * (p0 - p1) + (v0 + v1) * T) / T ** 3
    elif kind == 'quintic':
        h = p1 - p0
        c[:, 1] = v0
        c[:, 2] = a0 / 2
        c[:, 3] = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
        c[:, 4] = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
        c[:, 5] = (12 * h - 6 * (v1 + v0) * T + (a1 - a0) * T ** 2) / (2 * T ** 5)
    else:
        msg = f'unknown interpolation {kind!r}; valid: linear, cubic, quintic'
        raise ValueError(msg)
    return c


def evaluate(coefs: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of (n, 6) coefficients at ``tau``."""
    t = np.array([1.0, tau, tau ** 2, tau ** 3, tau ** 4, tau ** 5])
    dt = np.array([0.0, 1.0, 2 * tau, 3 * tau ** 2, 4 * tau ** 3, 5 * tau ** 4])
    ddt = np.array([0.0, 0.0, 2.0, 6 * tau, 12 * tau ** 2, 20 * tau ** 3])
    return coefs @ t, coefs @ dt, coefs @ ddt


class TrajectoryController:
    """Holds at most one active trajectory over a fixed list of controlled joints."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = list(joints)
        self._plan: _Plan | None = None

    @property
    def active(self) -> bool:
        return self._plan is not None

    @property
    def kind(self) -> str | None:
        return None if self._plan is None else self._plan.kind

    def cancel(self) -> None:
        self._plan = None

    def set(self, traj: JointTrajectory, now: float, q_cmd: np.ndarray,
            qd_cmd: np.ndarray) -> str:
        """Validate ``traj`` and make it the running trajectory (replacing any other).

        ``q_cmd`` / ``qd_cmd`` are the commanded positions / velocities of all controlled joints
        now; the first segment starts from them. Returns the interpolation kind. Raises
        TrajectoryError (and keeps the running trajectory) if ``traj`` is invalid.
        """
        index, times, pos, vel, acc = validate(traj, self.joints)
        kind = 'quintic' if acc is not None else 'cubic' if vel is not None else 'linear'
        start = now if traj.start_time == 0 else float(traj.start_time)
        n = len(index)
        p_all = np.vstack([q_cmd[index][None, :], pos])
        zeros = np.zeros((len(times) + 1, n))
        v_all = zeros.copy() if vel is None else np.vstack([qd_cmd[index][None, :], vel])
        a_all = zeros.copy() if acc is None else np.vstack([np.zeros((1, n)), acc])
        knots = np.concatenate([[start], start + times])
        segs = []
        for i in range(len(times)):
            duration = knots[i + 1] - knots[i]
            if duration <= 0:   # first point at time 0: jump there (no segment needed)
                segs.append(segment_coefficients(p_all[i + 1], v_all[i + 1], a_all[i + 1],
                                                 p_all[i + 1], v_all[i + 1], a_all[i + 1],
                                                 1.0, 'linear'))
                continue
            segs.append(segment_coefficients(p_all[i], v_all[i], a_all[i], p_all[i + 1],
                                             v_all[i + 1], a_all[i + 1], duration, kind))
        self._plan = _Plan(index=index, knots=knots, coefs=np.stack(segs), final=pos[-1],
                           kind=kind)
        return kind

    def sample(self, now: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool] | None:
        """Commanded (index, position, velocity, done) at ``now``; None without a trajectory
        or before its start time (joints then hold)."""
        plan = self._plan
        if plan is None or now < plan.knots[0]:
            return None
        if now >= plan.knots[-1]:
            self._plan = None
            return plan.index, plan.final, np.zeros_like(plan.final), True
        seg = int(np.searchsorted(plan.knots, now, side='right')) - 1
        seg = min(max(seg, 0), len(plan.coefs) - 1)
        p, v, _ = evaluate(plan.coefs[seg], now - plan.knots[seg])
        return plan.index, p, v, False
