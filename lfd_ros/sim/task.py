"""The stick-grasp task: its phases, its configurations (3 x 3 grid or seeded random) and its
success criterion.

Success (issues 3 and 11), judged from the stick's own state and the fingers' contact only (never
from the names of the skills or phases being executed): the stick was lifted at least 5 cm above
its starting height while held, then set down within 3 cm of the goal and released there, not
dropped on the way. "Held" means a finger touches it; "set down" means standing on the table
again (its centre within 2 cm of the resting height); "released" means no finger touches it at
the end; "dropped" means the fingers lost it while it was carried (at least ``drop_height``,
by default the lift threshold, above its start -- what the phase-based judge called the
transport), after it had been lifted. A stick let go lower than that and standing at the goal
has been set down.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lfd_ros.sim.errors import DemonstrationError, SimError
from lfd_ros.sim.scene import SceneConfig, quat_yaw

PHASES = ('approach', 'pre_grasp', 'grasp', 'lift', 'transport', 'place', 'release', 'retreat')


@dataclass(frozen=True)
class TaskConfig:
    """One demonstration's configuration: stick and goal poses, and its variation seed."""

    demo_id: str
    object_pose: tuple[float, ...]
    goal_pose: tuple[float, ...]
    seed: int

    def parameters(self) -> dict[str, list[float]]:
        return {'object_pose': list(self.object_pose), 'goal_pose': list(self.goal_pose)}


@dataclass(frozen=True)
class ConfigRanges:
    """Where configurations are drawn: stick x, y (m) and yaw (rad); goal offset from the stick."""

    x: tuple[float, float] = (0.31, 0.39)
    y: tuple[float, float] = (-0.32, -0.18)
    yaw: tuple[float, float] = (-0.5, 0.5)
    goal_dx: tuple[float, float] = (-0.04, 0.04)
    goal_dy: tuple[float, float] = (0.12, 0.17)
    goal_yaw: tuple[float, float] = (-0.4, 0.4)


def default_configs(scene: SceneConfig, count: int = 9, *, ranges: ConfigRanges | None = None,
                    seed: int = 0) -> list[TaskConfig]:
    """``count`` configurations; the first 9 on a 3 x 3 grid of stick positions (varied yaw),
    each with a place goal whose offset from the stick spans ``goal_dx`` and ``goal_dy`` (as
    :func:`random_configs` draws them); beyond 9, seeded random ones."""
    if count < 1:
        msg = f'count must be >= 1, got {count}'
        raise DemonstrationError(msg)
    r = ranges or ConfigRanges()
    xs = np.linspace(*r.x, 3)
    ys = np.linspace(*r.y, 3)
    yaws = np.linspace(*r.yaw, 3)
    dxs = np.linspace(*r.goal_dx, 3)
    dys = np.linspace(*r.goal_dy, 3)    # the goal's offset varies in y too (the push's length)
    goal_yaws = np.linspace(*r.goal_yaw, 3)
    out: list[TaskConfig] = []
    for i in range(min(count, 9)):
        a, b = divmod(i, 3)
        yaw = yaws[(a + b) % 3]
        gx = xs[a] + dxs[(a + 2 * b) % 3]
        gy = ys[b] + dys[(a + b + 1) % 3]
        out.append(TaskConfig(
            demo_id=f'demo_{i:03d}',
            object_pose=scene.rest_pose(xs[a], ys[b], yaw),
            goal_pose=scene.rest_pose(gx, gy, goal_yaws[(2 * a + b) % 3]),
            seed=seed * 1000 + i))
    if count > 9:
        out += random_configs(scene, count - 9, ranges=r, seed=seed + 1, start=9)
    return out


def random_configs(scene: SceneConfig, count: int, *, ranges: ConfigRanges | None = None,
                   seed: int = 0, start: int = 0) -> list[TaskConfig]:
    """``count`` seeded random configurations inside ``ranges``."""
    r = ranges or ConfigRanges()
    rng = np.random.default_rng(seed)
    out = []
    for i in range(start, start + count):
        x, y = rng.uniform(*r.x), rng.uniform(*r.y)
        yaw = rng.uniform(*r.yaw)
        gx, gy = x + rng.uniform(*r.goal_dx), y + rng.uniform(*r.goal_dy)
        out.append(TaskConfig(f'demo_{i:03d}', scene.rest_pose(x, y, yaw),
                              scene.rest_pose(gx, gy, rng.uniform(*r.goal_yaw)),
                              int(rng.integers(0, 2 ** 31 - 1))))
    return out



def outside_configs(scene: SceneConfig, count: int, ranges: ConfigRanges | None = None, *,
                    seed: int = 0, margin: tuple[float, float] = (0.01, 0.10),
                    start: int = 0) -> list[TaskConfig]:
    """``count`` seeded configurations with the stick just outside ``ranges`` (for testing
    generalization beyond the demonstrations): one coordinate (x or y, alternately) lies
    ``margin`` beyond a bound of its range, the other inside; yaw and goal as in
    :func:`random_configs` (the issue's "outside by up to 10 cm"); a draw that leaves the table
    is drawn again. Some of these poses are beyond the arm's reach: that is part of the test."""
    r = ranges or ConfigRanges()
    rng = np.random.default_rng(seed)
    out: list[TaskConfig] = []
    i = start
    while len(out) < count:
        x, y = rng.uniform(*r.x), rng.uniform(*r.y)
        beyond = rng.uniform(*margin)
        side = int(rng.integers(0, 2))
        if len(out) % 2 == 0:
            x = r.x[0] - beyond if side == 0 else r.x[1] + beyond
        else:
            y = r.y[0] - beyond if side == 0 else r.y[1] + beyond
        yaw = rng.uniform(*r.yaw)
        gx, gy = x + rng.uniform(*r.goal_dx), y + rng.uniform(*r.goal_dy)
        cfg = TaskConfig(f'outside_{i:03d}', scene.rest_pose(x, y, yaw),
                         scene.rest_pose(gx, gy, rng.uniform(*r.goal_yaw)),
                         int(rng.integers(0, 2 ** 31 - 1)))
        i += 1
        try:
            scene.check_pose(cfg.object_pose, 'stick')
            scene.check_pose(cfg.goal_pose, 'goal')
        except (SimError, ValueError):
            continue
        out.append(cfg)
    return out


@dataclass(frozen=True)
class Outcome:
    """Outcome of one demonstration (fields of lfd_msgs/DemoOutcome)."""

    success: bool
    message: str
    max_lift: float
    place_error: float
    dropped: bool = False
    final_pose: tuple[float, ...] = ()

    def as_dict(self) -> dict[str, object]:
        return {'success': self.success, 'message': self.message, 'max_lift': self.max_lift,
                'place_error': self.place_error, 'dropped': self.dropped,
                'final_pose': list(self.final_pose)}


def observed_phase(label: str, *, gripper_closed: bool, lift: float,
                   lift_threshold: float = 0.05) -> str:
    """A phase name for a skill label (kept for old callers; the outcome does not use it).

    A skill named for a phase of the task gives it directly; an unlabeled segment
    (``segment_3``) gets it from the gripper and the stick: closed and lifted above
    ``lift_threshold`` is ``transport``, closed below it is ``lift``, else ``approach``.
    :class:`OutcomeMonitor` judges from the stick's state alone.
    """
    phase = label.split('_', 1)[1] if '_' in label else label
    if phase in PHASES:
        return phase
    if not gripper_closed:
        return 'approach'
    return 'transport' if lift > lift_threshold else 'lift'


@dataclass
class OutcomeMonitor:
    """Watches a demonstration or an execution and judges it from the stick's own state
    (module docstring for the criterion)."""

    object_start: Sequence[float]
    goal: Sequence[float]
    rest_z: float
    lift_threshold: float = 0.05
    place_tolerance: float = 0.03
    drop_height: float = 0.05
    max_lift_: float = 0.0
    lifted_: bool = False
    dropped_: bool = False
    drop_reason_: str = ''
    _held_before: bool = field(default=False, repr=False)

    def observe(self, object_pose: Sequence[float], fingers_touching: int) -> None:
        """Feed one observation: the stick pose and how many fingers touch it."""
        lift = float(object_pose[2]) - float(self.object_start[2])
        held = fingers_touching > 0
        if held:
            self.max_lift_ = max(self.max_lift_, lift)
            if lift >= self.lift_threshold:
                self.lifted_ = True
        elif (self._held_before and self.lifted_ and not self.dropped_
              and lift > self.drop_height):
            self.dropped_ = True
            self.drop_reason_ = (f'the fingers lost the stick {lift * 100:.1f} cm above the '
                                 'table, before it was set down')
        self._held_before = held

    def update(self, phase: str, object_pose: Sequence[float], fingers_touching: int) -> None:
        """:meth:`observe` with the old signature: ``phase`` is ignored."""
        del phase
        self.observe(object_pose, fingers_touching)

    def result(self, object_pose: Sequence[float], fingers_touching: int) -> Outcome:
        """Judge the demonstration (or execution) from the final stick pose and finger contacts."""
        pose = tuple(float(v) for v in object_pose)
        err = math.dist(pose[:2], tuple(self.goal[:2]))
        standing = abs(pose[2] - self.rest_z) < 0.02
        if self.dropped_:
            ok, msg = False, self.drop_reason_
        elif not self.lifted_:
            ok, msg = False, (f'the stick was lifted only {self.max_lift_ * 100:.1f} cm while '
                              f'held (needs {self.lift_threshold * 100:.0f} cm)')
        elif not standing:
            ok, msg = False, (f'the stick is not standing on the table at the end (centre at '
                              f'{pose[2]:.3f} m, resting height {self.rest_z:.3f} m)')
        elif err > self.place_tolerance:
            ok, msg = False, (f'the stick was set down {err * 100:.1f} cm from the goal '
                              f'(tolerance {self.place_tolerance * 100:.0f} cm)')
        elif fingers_touching > 0:
            ok, msg = False, 'the stick was not released'
        else:
            ok, msg = True, (f'lifted {self.max_lift_ * 100:.1f} cm, placed '
                             f'{err * 100:.1f} cm from the goal (yaw '
                             f'{math.degrees(quat_yaw(pose[3:])):.0f} deg)')
        return Outcome(ok, msg, self.max_lift_, err, self.dropped_, pose)
