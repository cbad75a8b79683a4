r"""Safety limits of a robot, checked on every plan before it is sent (ROS-free).

A robot config (``lfd_ros/sim/robots/<name>.yaml``) may hold a ``safety`` section::

    safety:
      workspace: {min: [x, y, z], max: [x, y, z]}   # m, world frame: the hand stays inside
      max_hand_speed: 1.0                          # m/s, the hand's Cartesian speed
      self_collision_margin: 0.01                  # m, the arm's clearance from the body

:func:`check_plan` refuses a planned hand path (poses ``(n, 7)`` at times ``t``) that leaves the
box anywhere or whose speed between two samples,

.. math::

    v_k = \frac{\|p_{k+1} - p_k\|}{t_{k+1} - t_k},

exceeds ``max_hand_speed``; the error names the sample, the value and the limit. The joint
trajectory sent is the plan retimed to the joint limits, which only slows it, so the check on
the Cartesian plan bounds the executed speed too.

``self_collision_margin`` is the clearance every plan keeps between the moving arm (hand and
fingers included) and the rest of the robot (0: contact only); the planner checks it on the
joint plan (:mod:`lfd_ros.core.self_collision`, :class:`~lfd_ros.core.skills.planner.TaskPlanner`)
and moves or refuses a plan that comes closer. Without it plans are not checked for
self-collision, and the planner says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfd_ros.core.errors import CoreError


class SafetyError(CoreError):
    """A plan violates the robot's safety limits, or the limits are malformed."""


@dataclass(frozen=True)
class SafetyLimits:
    """Workspace box (world frame, m) and maximum hand speed (m/s); ``inf`` where none."""

    workspace_min: tuple[float, float, float] = (-math.inf, -math.inf, -math.inf)
    workspace_max: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    max_hand_speed: float = math.inf
    #: clearance (m) of the moving arm from the robot's own body, checked on every joint plan
    #: (None: not checked)
    self_collision_margin: float | None = None

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            msg = f'workspace min/max must be 3 numbers each, got {self.workspace_min}, ' \
                  f'{self.workspace_max}'
            raise SafetyError(msg)
        if np.any(lo >= hi):
            msg = f'workspace is empty: min {list(lo)} not below max {list(hi)}'
            raise SafetyError(msg)
        if not self.max_hand_speed > 0:
            msg = f'max_hand_speed must be > 0 m/s, got {self.max_hand_speed}'
            raise SafetyError(msg)
        margin = self.self_collision_margin
        if margin is not None and not (math.isfinite(margin) and margin >= 0):
            msg = f'self_collision_margin must be a finite number >= 0 m, got ' \
                  f'{self.self_collision_margin}'
            raise SafetyError(msg)

    @classmethod
    def from_config(cls, section: Mapping[str, Any] | None) -> SafetyLimits:
        """From a robot config's ``safety`` section (None or empty: no limits).

        Raises:
            SafetyError: an unknown key, or values that are not numbers.
        """
        if not section:
            return cls()
        unknown = sorted(set(section) - {'workspace', 'max_hand_speed', 'self_collision_margin'})
        if unknown:
            msg = f'safety: unknown keys {unknown}; valid: workspace, max_hand_speed, ' \
                  'self_collision_margin'
            raise SafetyError(msg)
        box = section.get('workspace') or {}
        try:
            lo = tuple(float(v) for v in box.get('min', (-math.inf,) * 3))
            hi = tuple(float(v) for v in box.get('max', (math.inf,) * 3))
            speed = float(section.get('max_hand_speed', math.inf))
            raw = section.get('self_collision_margin')
            margin = None if raw is None else float(raw)
        except (TypeError, ValueError, AttributeError) as err:
            msg = f'safety: not numbers: {err}'
            raise SafetyError(msg) from None
        return cls(lo, hi, speed, margin)  # type: ignore[arg-type]

    def describe(self) -> str:
        return (f'workspace {list(self.workspace_min)}..{list(self.workspace_max)} m, hand '
                f'speed <= {self.max_hand_speed:g} m/s, self-collision margin '
                f'{self.self_collision_margin} m')


def check_plan(t: Sequence[float] | np.ndarray, poses: Any, limits: SafetyLimits,
               what: str = 'plan') -> None:
    """Raise SafetyError if the hand path leaves the workspace or moves too fast.

    Raises:
        SafetyError: poses and times that do not match, non-finite positions, the hand leaving the
            workspace box, or moving faster than ``max_hand_speed`` (the message says when and
            where).
    """
    p = np.asarray(poses, dtype=float)
    tt = np.asarray(t, dtype=float)
    if p.ndim != 2 or p.shape[1] < 3 or p.shape[0] != tt.shape[0]:
        msg = f'{what}: poses {p.shape} and times {tt.shape} do not match'
        raise SafetyError(msg)
    if not np.all(np.isfinite(p[:, :3])):
        msg = f'{what}: the hand path has non-finite positions'
        raise SafetyError(msg)
    lo, hi = np.asarray(limits.workspace_min), np.asarray(limits.workspace_max)
    out = np.any((p[:, :3] < lo) | (p[:, :3] > hi), axis=1)
    if np.any(out):
        k = int(np.argmax(out))
        msg = (f'{what}: the hand leaves the workspace at t = {tt[k]:.2f} s: '
               f'{np.round(p[k, :3], 3).tolist()} m outside {list(lo)}..{list(hi)}')
        raise SafetyError(msg)
    if len(tt) > 1 and math.isfinite(limits.max_hand_speed):
        dt = np.diff(tt)
        dp = np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1)
        speed = np.where(dt > 0, dp / np.where(dt > 0, dt, 1.0), np.where(dp > 0, np.inf, 0.0))
        k = int(np.argmax(speed))
        if speed[k] > limits.max_hand_speed:
            msg = (f'{what}: the hand would move at {speed[k]:.2f} m/s at t = {tt[k]:.2f} s, '
                   f"above the robot's max_hand_speed {limits.max_hand_speed:g} m/s")
            raise SafetyError(msg)
