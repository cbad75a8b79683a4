r"""Joint trajectories with the semantics of ros2_controllers' JointTrajectoryController (Jazzy).

- joints a trajectory does not name hold their position;
- ``time_from_start`` must increase strictly;
- a start time of 0 (``header.stamp`` 0) means start now;
- positions only -> linear, positions + velocities -> cubic, + accelerations -> quintic
  interpolation between points; from the current commanded state to the first point likewise;
- a new trajectory replaces the running one;
- an invalid trajectory is rejected whole (:class:`TrajectoryError` naming the reason) and never
  half-executed; so is one whose end lies in the past (a non-zero start time plus the last
  ``time_from_start`` before now), as JTC rejects it;
- targets beyond a joint's position limits are **refused** (``limit_policy='refuse'``, the
  default: the error names the joint, the point, the value and the range) or **clipped** to the
  range (``limit_policy='clip'``: :attr:`TrajectoryController.clipped` says which joints were);
- goal tolerances and goal time, as JTC's ``constraints.<joint>.goal`` and
  ``constraints.goal_time`` parameters: when the trajectory's time is over, each joint with a
  tolerance > 0 must be within it of its last point by ``goal_time`` s later (0: at the end
  time itself); :meth:`TrajectoryController.check` reports once, per trajectory, whether it
  *arrived* (:class:`TrajectoryOutcome`, with each joint's error).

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

from lfd_ros.sim.errors import InterpolationError, TrajectoryError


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


@dataclass(frozen=True)
class TrajectoryOutcome:
    """Whether a finished trajectory arrived: every joint with a goal tolerance within it of
    its last point by ``end_time + goal_time`` (JTC's goal constraints)."""

    arrived: bool
    end_time: float                      # the trajectory's end (sim s)
    checked_at: float                    # when judged (sim s)
    joint_names: tuple[str, ...]
    errors: tuple[float, ...]            # |measured - last point| per joint
    tolerances: tuple[float, ...]        # 0: not checked
    message: str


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


def validate(traj: JointTrajectory, joints: Sequence[str],
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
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
    return index, times, pos, vel, acc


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
        raise InterpolationError(msg)
    return c


def evaluate(coefs: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of (n, 6) coefficients at ``tau``."""
    t = np.array([1.0, tau, tau ** 2, tau ** 3, tau ** 4, tau ** 5])
    dt = np.array([0.0, 1.0, 2 * tau, 3 * tau ** 2, 4 * tau ** 3, 5 * tau ** 4])
    ddt = np.array([0.0, 0.0, 2.0, 6 * tau, 12 * tau ** 2, 20 * tau ** 3])
    return coefs @ t, coefs @ dt, coefs @ ddt


LIMIT_POLICIES = ('refuse', 'clip')


class TrajectoryController:
    """Holds at most one active trajectory over a fixed list of controlled joints.

    ``limits`` maps a joint to its position range ``(lower, upper)`` (joints not named are
    unbounded); ``limit_policy`` is 'refuse' or 'clip' (module docstring); ``goal_tolerance``
    maps a joint to its goal tolerance (rad or m, 0: not checked) and ``goal_time`` is the time
    (s) after the end a trajectory has to get within them.
    """

    def __init__(self, joints: Sequence[str], *,
                 limits: dict[str, tuple[float, float]] | None = None,
                 limit_policy: str = 'refuse',
                 goal_tolerance: dict[str, float] | None = None,
                 goal_time: float = 0.0) -> None:
        self.joints = list(joints)
        self._plan: _Plan | None = None
        self.configure(limits=limits, limit_policy=limit_policy,
                       goal_tolerance=goal_tolerance, goal_time=goal_time)
        self.clipped: tuple[str, ...] = ()       # joints clipped in the last accepted trajectory
        self._goal: tuple[_Plan, float] | None = None   # finished plan awaiting its judgement

    def configure(self, *, limits: dict[str, tuple[float, float]] | None = None,
                  limit_policy: str = 'refuse', goal_tolerance: dict[str, float] | None = None,
                  goal_time: float = 0.0) -> None:
        """Set the joint limits, the limit policy and JTC's goal constraints."""
        if limit_policy not in LIMIT_POLICIES:
            msg = f'limit_policy {limit_policy!r} unknown; valid: {list(LIMIT_POLICIES)}'
            raise TrajectoryError(msg)
        if not (np.isfinite(goal_time) and goal_time >= 0):
            msg = f'goal_time must be a finite number >= 0 s, got {goal_time}'
            raise TrajectoryError(msg)
        unknown = sorted(set(goal_tolerance or {}) - set(self.joints))
        if unknown:
            msg = f'goal tolerances name joints the controller lacks: {unknown}'
            raise TrajectoryError(msg)
        self.lower = np.full(len(self.joints), -np.inf)
        self.upper = np.full(len(self.joints), np.inf)
        for i, n in enumerate(self.joints):
            if limits and n in limits:
                self.lower[i], self.upper[i] = (float(v) for v in limits[n])
        self.tolerance = np.array([float((goal_tolerance or {}).get(n, 0.0))
                                   for n in self.joints])
        if np.any(~np.isfinite(self.tolerance)) or np.any(self.tolerance < 0):
            msg = 'goal tolerances must be finite numbers >= 0'
            raise TrajectoryError(msg)
        self.limit_policy = limit_policy
        self.goal_time = float(goal_time)

    @property
    def active(self) -> bool:
        return self._plan is not None

    @property
    def kind(self) -> str | None:
        return None if self._plan is None else self._plan.kind

    @property
    def active_joints(self) -> np.ndarray:
        """Controlled-joint indices of the running trajectory (empty without one)."""
        return (np.zeros(0, dtype=int) if self._plan is None
                else np.asarray(self._plan.index, dtype=int))

    def cancel(self) -> None:
        self._plan = None
        self._goal = None

    def _limit(self, index: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Positions within the joint limits: refused (TrajectoryError) or clipped."""
        lo, hi = self.lower[index], self.upper[index]
        out = (pos < lo) | (pos > hi)
        if not np.any(out):
            self.clipped = ()
            return pos
        names = [self.joints[i] for i in index]
        if self.limit_policy == 'refuse':
            k, j = (int(v[0]) for v in np.nonzero(out))
            msg = (f'point {k} puts {names[j]} at {pos[k, j]:.4g}, outside its limits '
                   f'[{lo[j]:.4g}, {hi[j]:.4g}] (limit_policy refuse)')
            raise TrajectoryError(msg)
        self.clipped = tuple(names[j] for j in sorted(set(np.nonzero(out)[1].tolist())))
        result: np.ndarray = np.clip(pos, lo, hi)
        return result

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
        if start + times[-1] < now:
            msg = (f'the trajectory ends in the past: it starts at {start:.3f} s and ends at '
                   f'{start + times[-1]:.3f} s, now is {now:.3f} s')
            raise TrajectoryError(msg)
        pos = self._limit(index, pos)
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
            self._goal = (plan, float(plan.knots[-1]))
            return plan.index, plan.final, np.zeros_like(plan.final), True
        seg = int(np.searchsorted(plan.knots, now, side='right')) - 1
        seg = min(max(seg, 0), len(plan.coefs) - 1)
        p, v, _ = evaluate(plan.coefs[seg], now - plan.knots[seg])
        return plan.index, p, v, False

    def check(self, now: float, q_measured: np.ndarray) -> TrajectoryOutcome | None:
        """Judge the last finished trajectory against its goal tolerances (once): an outcome
        when it arrived, or when ``goal_time`` after its end is over; None meanwhile (or when
        nothing awaits a judgement). ``q_measured``: positions of all controlled joints."""
        if self._goal is None:
            return None
        plan, end = self._goal
        err = np.abs(np.asarray(q_measured, dtype=float)[plan.index] - plan.final)
        tol = self.tolerance[plan.index]
        checked = tol > 0
        arrived = bool(np.all(err[checked] <= tol[checked]))
        if not arrived and now < end + self.goal_time:
            return None
        self._goal = None
        names = tuple(self.joints[i] for i in plan.index)
        if arrived:
            text = (f'arrived: {int(checked.sum())} joint(s) within their goal tolerance '
                    f'{now - end:.3f} s after the end' if checked.any() else
                    'finished (no goal tolerance set)')
        else:
            bad = [f'{names[j]} {err[j]:.4g} > {tol[j]:.4g}' for j in np.nonzero(
                checked & (err > tol))[0]]
            text = (f'goal tolerance violated {self.goal_time:g} s after the end: '
                    + ', '.join(bad))
        return TrajectoryOutcome(arrived, end, float(now), names, tuple(map(float, err)),
                                 tuple(map(float, tol)), text)
