"""What ``teleop_demonstrator`` performs, beside its node (no graph): the task's scene and the
configurations of the demonstrations, the teleoperator of each, whether a recorder is used,
which observations are judged, and the record of each outcome."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfd_ros import LfdError, topics
from lfd_ros.nodes import runtime
from lfd_ros.nodes.specs.teleop_demonstrator import TeleopDemonstratorParams
from lfd_ros.sim.demonstrator import Variation
from lfd_ros.sim.person_demo import Operator, make_operator
from lfd_ros.sim.robots import RobotConfig
from lfd_ros.sim.scene import SceneConfig, scene_config
from lfd_ros.sim.task import TaskConfig, default_configs, random_configs
from lfd_ros.sim.tasks import DEFAULT_TASK, TASKS, TaskSpec

#: s by which the object pose may be older than the gripper state in an observation that is
#: judged (the object pose comes at 100 Hz, the gripper state at 500 Hz)
SYNC_S = 0.05


@dataclass(frozen=True)
class DemoPlan:
    """The demonstrations of one run: the task (``spec`` None: the stick grasp under a
    recording name), its scene and one configuration per demonstration."""

    spec: TaskSpec | None
    scene: SceneConfig
    configs: list[TaskConfig]


def demo_plan(p: TeleopDemonstratorParams, robot: RobotConfig) -> DemoPlan:
    """The plan of the parameters ``p`` on ``robot``: a task of the registry
    (lfd_ros.sim.tasks) brings its scene, range, teleoperator and success criterion; any other
    name is a recording name for the stick grasp. The 3 x 3 grid or seeded random
    configurations."""
    spec = TASKS.get(p.task) if p.task != DEFAULT_TASK else None
    scene = spec.scene(robot) if spec else scene_config(robot)
    ranges = spec.ranges if spec else None
    configs = (random_configs(scene, p.count, seed=p.seed, ranges=ranges)
               if p.random
               else default_configs(scene, p.count, seed=p.seed, ranges=ranges))
    return DemoPlan(spec, scene, configs)


def make_teleoperator(plan: DemoPlan, config: TaskConfig, *, hand: str, style: str,
                      variation: Variation) -> Operator:
    """The teleoperator of ``config``: the task's own, or the stick grasp's of ``style``;
    seeded with the configuration's seed."""
    if plan.spec is not None:
        return plan.spec.make_demonstrator(
            config, rest_z=plan.scene.rest_z, hand=hand, variation=variation,
            rng=np.random.default_rng(config.seed))
    return make_operator(style, config, rest_z=plan.scene.rest_z, hand=hand,
                         variation=variation, rng=np.random.default_rng(config.seed))


def use_recorder(mode: str, serving: Callable[[], bool], *, waited: float, wait: float,
                 first: bool) -> bool | None:
    """Whether a demonstration is recorded (recorder ``mode`` 'auto', 'always' or 'never'):
    True when a recorder serves (``serving()``), None to wait for one (the first
    demonstration, ``waited`` < ``wait`` s of wall time), else False; raises
    :class:`LfdError` when none serves in mode 'always'."""
    if mode == 'never':
        return False
    if serving():
        return True
    if waited < wait and first:
        return None
    if mode == 'always':
        msg = f'no recorder serves {topics.RECORDER_START}'
        raise LfdError(msg)
    return False


@dataclass
class SyncCheck:
    """The stamps of the latest object pose and gripper state, and the ages of the object
    poses not judged (in this demonstration)."""

    object_t: float = -1.0
    grip_t: float = -1.0
    stale: list[float] = field(default_factory=list)

    def synchronized(self) -> bool:
        """Whether the latest object pose and gripper state are from the same moment (within
        ``SYNC_S``): the outcome is judged only on those -- a stick pose older than the gripper
        state (the node starved, a stream held back) paired with the gripper opening at the
        goal once judged a drop from 11 cm up."""
        age = self.grip_t - self.object_t
        if age <= SYNC_S:
            return True
        self.stale.append(age)
        return False

    def take_warning(self, demo_id: str) -> str | None:
        """The warning about the observations not judged of demonstration ``demo_id`` (None:
        all were); forgets them."""
        if not self.stale:
            return None
        text = (f'{demo_id}: {len(self.stale)} observation(s) not judged, their object '
                f'pose older than the gripper state by up to {max(self.stale):.3f} s')
        self.stale = []
        return text


def failure_outcome(err: Exception) -> dict[str, Any]:
    """The outcome of a demonstration that failed with ``err``."""
    return {'success': False, 'message': str(err), 'max_lift': 0.0,
            'place_error': float('nan')}


def outcome_record(config: TaskConfig, outcome: dict[str, Any],
                   timeline: Sequence[tuple[str, float]] | None) -> dict[str, Any]:
    """The record of one demonstration: its id, outcome, task parameters and (with a
    teleoperator) its phases' ``[phase, t]``."""
    record = {'demo_id': config.demo_id, **outcome, **config.parameters()}
    if timeline is not None:
        record['phases'] = [[p, t] for p, t in timeline]
    return record


def outcome_line(record: dict[str, Any]) -> str:
    """The ``lfd-outcome: {json}`` line of a record (for people reading the log)."""
    return 'lfd-outcome: ' + json.dumps(record, default=float)


def exit_code(outcomes: Sequence[dict[str, Any]], *, stopped: bool) -> int:
    """The node's exit status: 0 (also when ``stopped`` before the end), or 3 when a
    demonstration failed its task."""
    if stopped or all(o.get('success') for o in outcomes):
        return runtime.EXIT_OK
    return runtime.EXIT_FAILED
