r"""Motions of no task: the hand wanders over the table and touches nothing (for recognition).

:class:`FreeMotionOperator` sends the grasping hand through ``n_moves`` (3-5) movements between
seeded random via points over the table (x 0.22-0.40 m, y -0.40 to -0.05 m, 5-20 cm above the
object's resting height), each a jittered B-spline followed along the minimum-jerk progress of
:mod:`lfd_ros.sim.demonstrator`, with a random pause between movements and the same tremor; the
gripper opens or closes at random between movements. It follows the operator protocol
(``start`` / ``update`` / ``timeline``), so :func:`lfd_ros.sim.person_demo.record_person_demo`
records it like a demonstration (``spec=``:data:`FREE_MOTION`); :class:`UntouchedMonitor`
judges it a success when the object was never touched.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lfd_ros.sim.demonstrator import (
    Command,
    Observation,
    Variation,
    _hand_yaw,
    _Motion,
    side_grasp_quat,
)
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.task import ConfigRanges, Outcome, TaskConfig

if TYPE_CHECKING:
    from lfd_ros.sim.tasks import TaskSpec

NAME = 'free_motion'


@dataclass
class UntouchedMonitor:
    """Success: nothing touched the object and it stayed where it was (within 1 cm)."""

    object_start: Sequence[float]
    goal: Sequence[float]
    rest_z: float
    touched_: bool = False

    def observe(self, object_pose: Sequence[float], fingers_touching: int) -> None:
        self.touched_ = self.touched_ or fingers_touching > 0

    def update(self, phase: str, object_pose: Sequence[float], fingers_touching: int) -> None:
        del phase
        self.observe(object_pose, fingers_touching)

    def result(self, object_pose: Sequence[float], fingers_touching: int) -> Outcome:
        moved = math.dist(object_pose[:3], self.object_start[:3])
        ok = not self.touched_ and moved < 0.01
        msg = 'the object was left alone' if ok else \
            f'the object was touched or moved ({moved * 100:.1f} cm)'
        return Outcome(ok, msg, 0.0, moved, False, tuple(float(v) for v in object_pose))


class FreeMotionOperator:
    """Random movements over the table (module docstring)."""

    def __init__(self, config: TaskConfig, *, rest_z: float, hand: str = 'right',
                 variation: Variation | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.rest_z = float(rest_z)
        self.var = variation if variation is not None else Variation()
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        self.sign = -1.0 if hand == 'left' else 1.0
        self.n_moves = int(self.rng.integers(3, 6))
        self.timeline: list[tuple[str, float]] = []
        self.phase_index = -1
        self.done = False
        self._pose = np.zeros(4)
        self._motion: _Motion | None = None
        self._gripper = 0.0

    def _target(self) -> np.ndarray:
        obj = np.asarray(self.config.object_pose[:2], dtype=float)
        while True:
            p = np.array([self.rng.uniform(0.22, 0.40), self.sign * self.rng.uniform(0.05, 0.40),
                          self.rest_z + self.rng.uniform(0.05, 0.20)])
            if np.linalg.norm(p[:2] - obj) > 0.12:   # keep off the object
                return p

    def _enter(self, index: int, t: float) -> Command:
        self.phase_index = index
        self.timeline.append((f'move_{index}', t))
        cur = self._pose.copy()
        end = self._target()
        yaw = float(self.rng.uniform(-0.4, 0.4))
        mid = 0.5 * (cur[:3] + end) + self.rng.normal(0, 0.02, 3)
        dur = float(np.linalg.norm(end - cur[:3])) / 0.12 + float(self.rng.uniform(0.6, 1.4))
        pause = float(self.rng.uniform(0.1, 0.8))
        self._motion = _Motion(np.array([cur, [*mid, 0.5 * (cur[3] + yaw)], [*end, yaw]]),
                               dur, t, (0.999, pause))
        if self.rng.random() < 0.3:
            self._gripper = 1.0 - self._gripper
        return self._command(t, True)

    def _command(self, t: float, changed: bool) -> Command:
        assert self._motion is not None
        p = self._motion(t)
        self._pose = p
        return Command(f'move_{self.phase_index}', self.phase_index, p[:3],
                       side_grasp_quat(float(p[3])), self._gripper, changed, self.done)

    def start(self, t: float, hand_position: Sequence[float] | np.ndarray,
              hand_quat: Sequence[float] | np.ndarray,
              obs: Observation) -> Command:
        pos = np.asarray(hand_position, dtype=float)
        if pos.shape != (3,):
            msg = f'hand position must have 3 values, got {list(hand_position)}'
            raise DemonstrationError(msg)
        self._pose = np.array([*pos, _hand_yaw(hand_quat)])
        return self._enter(0, t)

    def update(self, t: float, obs: Observation) -> Command:
        assert self._motion is not None
        if t >= self._motion.end and not self.done:
            if self.phase_index == self.n_moves - 1:
                self.done = True
                return self._command(self._motion.end, False)
            return self._enter(self.phase_index + 1, t)
        return self._command(min(t, self._motion.end) if self.done else t, False)


def free_motion_spec() -> TaskSpec:  # TaskSpec imported late: the registry imports sim
    """The :class:`~lfd_ros.sim.tasks.TaskSpec` of free motions (not a task of the registry:
    for recording motions of no task), in the stick scene."""
    from lfd_ros.sim.tasks import TaskSpec
    return TaskSpec(name=NAME, phases=(), scene_overrides={}, ranges=ConfigRanges(),
                    demonstrator=FreeMotionOperator, monitor=UntouchedMonitor,
                    description='motions of no task')
