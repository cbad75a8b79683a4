r"""Cartesian teleoperation: hand pose targets -> arm joint targets by inverse kinematics.

Each new target of a hand is solved by :meth:`lfd_ros.core.kinematics.Kinematics.ik` on the arm's
joints, warm-started from the previous solution, within joint limits; an unreachable target is
tracked as closely as the limits allow and reported (:attr:`CartesianTeleop.status`). Between two
targets the joint command ramps linearly over the observed target period :math:`\Delta t`
(slowed down to respect the joint speed limits :math:`\dot q_{max}`):

.. math::

    q^*(t) = q_a + (q_b - q_a) \min(1, (t - t_b) / T), \quad
    T = \max(\Delta t, \max_j |q_{b,j} - q_{a,j}| / \dot q_{max,j}).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfd_ros.core.kinematics import IKResult, Kinematics


@dataclass
class _Ramp:
    index: np.ndarray       # indices in the kinematic model's joint vector
    start: np.ndarray
    goal: np.ndarray
    t0: float
    duration: float


class CartesianTeleop:
    """Turns hand targets into joint commands for the hands' arm joints."""

    def __init__(self, kinematics: Kinematics, arms: dict[str, list[str]], *,
                 min_period: float = 0.002, max_period: float = 0.1) -> None:
        self.kin = kinematics
        self.arms = {h: list(j) for h, j in arms.items()}
        self._index = {h: kinematics.joint_indices(j) for h, j in arms.items()}
        self.min_period = min_period
        self.max_period = max_period
        self._ramps: dict[str, _Ramp] = {}
        self._last_time: dict[str, float] = {}
        self._solution: dict[str, np.ndarray] = {}
        #: last IK outcome per hand
        self.status: dict[str, IKResult] = {}

    def reset(self) -> None:
        self._ramps.clear()
        self._last_time.clear()
        self._solution.clear()
        self.status.clear()

    def release(self, joints: Sequence[str]) -> None:
        """Stop ramping hands that use any of ``joints`` (a trajectory took them over)."""
        js = set(joints)
        for hand in [h for h, names in self.arms.items() if js & set(names)]:
            self._ramps.pop(hand, None)
            self._solution.pop(hand, None)
            self._last_time.pop(hand, None)

    def set_target(self, hand: str, pos: Sequence[float] | np.ndarray,
                   quat_wxyz: Sequence[float] | np.ndarray | None, now: float,
                   q_cmd: np.ndarray) -> IKResult:
        """Solve the target of ``hand``; ``q_cmd`` is the full commanded configuration now."""
        idx = self._index[hand]
        q0 = q_cmd.copy()
        if hand in self._solution:
            q0[idx] = self._solution[hand]
        result = self.kin.ik(hand, pos, quat_wxyz, q0, joints=self.arms[hand])
        goal = result.q[idx]
        period = now - self._last_time.get(hand, now - self.max_period)
        period = float(np.clip(period, self.min_period, self.max_period))
        start = q_cmd[idx].copy()
        slowest = float(np.max(np.abs(goal - start) / self.kin.velocity_limit[idx]))
        self._ramps[hand] = _Ramp(idx, start, goal, now, max(period, slowest))
        self._solution[hand] = goal
        self._last_time[hand] = now
        self.status[hand] = result
        return result

    def sample(self, now: float, q_cmd: np.ndarray, qd_cmd: np.ndarray) -> None:
        """Write the ramped commands of every teleoperated arm into ``q_cmd`` / ``qd_cmd``."""
        for ramp in self._ramps.values():
            s = (now - ramp.t0) / ramp.duration
            if s >= 1.0:
                q_cmd[ramp.index] = ramp.goal
                qd_cmd[ramp.index] = 0.0
            else:
                s = max(s, 0.0)
                q_cmd[ramp.index] = ramp.start + (ramp.goal - ramp.start) * s
                qd_cmd[ramp.index] = (ramp.goal - ramp.start) / ramp.duration
