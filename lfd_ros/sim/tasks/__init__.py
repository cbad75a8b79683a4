"""The task registry: every simulated task's definition in one place, one module per task.

A :class:`TaskSpec` holds what the simulation needs of a task and the learner never reads: its
scene additions (:class:`~lfd_ros.sim.scene.SceneConfig` overrides), its success criterion (a
monitor judging the object's own state), its scripted teleoperator, its ground-truth phases
(scoring only) and the range its configurations are drawn from. :func:`get_task` looks one up
by name; :data:`TASK_NAMES` lists them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Protocol

import numpy as np

from lfd_ros.sim.demonstrator import Command, Observation, Variation
from lfd_ros.sim.errors import SimError
from lfd_ros.sim.robots import RobotConfig
from lfd_ros.sim.scene import SceneConfig, scene_config
from lfd_ros.sim.task import (
    ConfigRanges,
    Outcome,
    TaskConfig,
    default_configs,
    outside_configs,
    random_configs,
)
from lfd_ros.sim.tasks import box_push, stick_grasp


class TaskError(SimError):
    """An unknown task name."""


class Monitor(Protocol):
    """A task's success criterion: fed the object's pose and the finger contacts, it judges."""

    def observe(self, object_pose: Sequence[float], fingers_touching: int) -> None: ...

    def update(self, phase: str, object_pose: Sequence[float],
               fingers_touching: int) -> None: ...

    def result(self, object_pose: Sequence[float], fingers_touching: int) -> Outcome: ...


class Operator(Protocol):
    timeline: list[tuple[str, float]]

    def start(self, t: float, hand_position: Any, hand_quat: Any,
              obs: Observation) -> Command: ...

    def update(self, t: float, obs: Observation) -> Command: ...


@dataclass(frozen=True)
class TaskSpec:
    """One task's definition (module docstring)."""

    name: str
    phases: tuple[str, ...]
    scene_overrides: Mapping[str, Any]
    ranges: ConfigRanges
    demonstrator: Callable[..., Operator]
    monitor: Callable[..., Monitor]
    description: str

    def scene(self, robot: RobotConfig, **overrides: Any) -> SceneConfig:
        """The robot's scene with the task's additions (and ``overrides``)."""
        return scene_config(robot, **{**self.scene_overrides, **overrides})

    def default_configs(self, scene: SceneConfig, count: int = 9, *,
                        seed: int = 0) -> list[TaskConfig]:
        return default_configs(scene, count, ranges=self.ranges, seed=seed)

    def random_configs(self, scene: SceneConfig, count: int, *, seed: int = 0,
                       start: int = 0) -> list[TaskConfig]:
        return random_configs(scene, count, ranges=self.ranges, seed=seed, start=start)

    def outside_configs(self, scene: SceneConfig, count: int, *, seed: int = 0
                        ) -> list[TaskConfig]:
        return outside_configs(scene, count, self.ranges, seed=seed)

    def make_demonstrator(self, config: TaskConfig, *, rest_z: float, hand: str,
                          rng: np.random.Generator,
                          variation: Variation | None = None) -> Operator:
        return self.demonstrator(config, rest_z=rest_z, hand=hand, variation=variation,
                                 rng=rng)

    def make_monitor(self, object_start: Sequence[float], goal: Sequence[float],
                     rest_z: float) -> Monitor:
        return self.monitor(object_start, goal, rest_z)


def _spec(module: ModuleType) -> TaskSpec:
    doc = (module.__doc__ or module.NAME).strip().split('\n\n')[0]
    return TaskSpec(name=module.NAME, phases=tuple(module.PHASES),
                    scene_overrides=dict(module.SCENE), ranges=module.RANGES,
                    demonstrator=module.Demonstrator, monitor=module.Monitor,
                    description=' '.join(doc.split()))


TASKS: dict[str, TaskSpec] = {s.name: s for s in (_spec(stick_grasp), _spec(box_push))}
TASK_NAMES = tuple(TASKS)
#: the task when none is named (``lfd demo``, the scripted teleoperator, the person model)
DEFAULT_TASK = stick_grasp.NAME


def get_task(name: str) -> TaskSpec:
    """The task called ``name``; TaskError naming the known ones otherwise."""
    try:
        return TASKS[name]
    except KeyError:
        msg = f'unknown task {name!r}; known tasks: {list(TASK_NAMES)}'
        raise TaskError(msg) from None
