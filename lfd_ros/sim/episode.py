"""One episode of the stick-grasp task, the one protocol every runner of the task follows.

dm_control's ``Task`` split (``initialize_episode(physics)``, ``get_observation(physics)``,
``get_termination``): :class:`Episode` holds the task logic and judges the outcome; the "world" it
reads is anything with :meth:`WorldView.object_pose` and :meth:`WorldView.gripper` -- the
in-process :class:`~lfd_ros.sim.world.SimWorld`, or a :class:`LatestState` that a ROS node feeds
from the stick pose and GripperState topics. The headless runner (:mod:`lfd_ros.sim.runner`), the
``teleop_demonstrator`` node, ``lfd execute`` and the main job all run their episodes through it,
with the one finger-contact rule :func:`fingers_touching`.

Protocol::

    reset_world(world, config)          # SimWorld only; over ROS: the /lfd/sim/reset service
    episode.initialize(world, config)   # the episode begins from the world's current state
    obs = episode.observe(world)        # at the control rate: what the teleoperator sees
    outcome = episode.outcome()         # the judgement (lfd_ros.sim.task.OutcomeMonitor)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from lfd_ros.sim.demonstrator import Observation, ready_configuration
from lfd_ros.sim.errors import SimError
from lfd_ros.sim.task import Outcome, OutcomeMonitor, TaskConfig

if TYPE_CHECKING:
    from lfd_ros.sim.tasks import Monitor

#: grip force (N) from which touching fingers count as gripping (two fingers)
GRIP_FORCE = 0.5


def fingers_touching(in_contact: bool, grip_force: float) -> int:
    """The finger-contact rule: 0 no finger touches, 1 touching, 2 gripping (normal force of
    the fingers on the object >= :data:`GRIP_FORCE`). It reads only what a GripperState
    message carries, so the in-process and the ROS episodes judge alike."""
    if not in_contact:
        return 0
    return 2 if float(grip_force) >= GRIP_FORCE else 1


class GripperView(Protocol):
    @property
    def opening(self) -> float: ...

    @property
    def in_contact(self) -> bool: ...

    @property
    def grip_force(self) -> float: ...


class WorldView(Protocol):
    """What an episode reads: the stick's pose and one gripper's state."""

    def object_pose(self) -> Sequence[float] | np.ndarray: ...

    def gripper(self, hand: str) -> GripperView: ...


@dataclass(frozen=True)
class GripperSample:
    """One gripper measurement (the fields of lfd_msgs/GripperState an episode needs)."""

    opening: float
    in_contact: bool
    grip_force: float
    command: float = float('nan')


class LatestState:
    """A :class:`WorldView` of the latest streamed measurements (a node's callbacks feed it)."""

    def __init__(self) -> None:
        self._object: np.ndarray | None = None
        self._grippers: dict[str, GripperSample] = {}

    def set_object(self, pose: Sequence[float] | np.ndarray) -> None:
        self._object = np.asarray(pose, dtype=float)

    def set_gripper(self, hand: str, sample: GripperSample) -> None:
        self._grippers[hand] = sample

    def has_object(self) -> bool:
        return self._object is not None

    def clear_object(self) -> None:
        self._object = None

    def object_pose(self) -> Sequence[float]:
        if self._object is None:
            msg = 'no object pose received yet'
            raise SimError(msg)
        return tuple(float(v) for v in self._object)

    def gripper(self, hand: str) -> GripperView:
        # no message yet: an open gripper touching nothing
        return self._grippers.get(hand, GripperSample(0.0, False, 0.0))


class Episode:
    """One stick-grasp episode of ``hand``, judged by :class:`~lfd_ros.sim.task.OutcomeMonitor`
    (criterion in :mod:`lfd_ros.sim.task`)."""

    def __init__(self, *, hand: str, rest_z: float, lift_threshold: float = 0.05,
                 place_tolerance: float = 0.03,
                 monitor: Callable[..., Monitor] | None = None) -> None:
        """``monitor(object_start, goal, rest_z)`` makes another task's judge (its success
        criterion, :mod:`lfd_ros.sim.tasks`); default: the stick grasp's."""
        self.monitor_factory = monitor
        self.hand = hand
        self.rest_z = float(rest_z)
        self.lift_threshold = lift_threshold
        self.place_tolerance = place_tolerance
        self.config: TaskConfig | None = None
        self.monitor: Monitor | None = None
        self.last: Observation | None = None

    def _read(self, world: WorldView) -> Observation:
        g = world.gripper(self.hand)
        return Observation(tuple(float(v) for v in world.object_pose()),
                           fingers_touching(bool(g.in_contact), float(g.grip_force)),
                           float(g.opening))

    def initialize(self, world: WorldView, config: TaskConfig,
                   goal: Sequence[float] | None = None) -> Observation:
        """Begin the episode of ``config`` from the world's current state (the stick's measured
        pose is its start; ``goal`` overrides the config's goal pose)."""
        obs = self._read(world)
        self.config = config
        target = tuple(goal) if goal is not None else config.goal_pose
        if self.monitor_factory is not None:
            self.monitor = self.monitor_factory(obs.object_pose, target, self.rest_z)
        else:
            self.monitor = OutcomeMonitor(obs.object_pose, target, self.rest_z,
                                          lift_threshold=self.lift_threshold,
                                          place_tolerance=self.place_tolerance)
        self.monitor.observe(obs.object_pose, obs.fingers_touching)
        self.last = obs
        return obs

    def observe(self, world: WorldView, *, judge: bool = True) -> Observation:
        """Read the world, feed the judgement (unless ``judge`` is False: an observation whose
        parts are not from the same moment), and return what the teleoperator sees."""
        if self.monitor is None:
            msg = 'call initialize() before observe()'
            raise SimError(msg)
        obs = self._read(world)
        if judge:
            self.monitor.observe(obs.object_pose, obs.fingers_touching)
            self.last = obs
        return obs

    def outcome(self) -> Outcome:
        """The episode's outcome, judged on the last observation."""
        if self.monitor is None or self.last is None:
            msg = 'call initialize() before outcome()'
            raise SimError(msg)
        return self.monitor.result(self.last.object_pose, self.last.fingers_touching)


def reset_world(world: object, config: TaskConfig, *, settle: float = 0.3) -> None:
    """Reset a :class:`~lfd_ros.sim.world.SimWorld` to ``config`` with the grasping hand at the
    ready pose, and let it settle for ``settle`` s (what ``/lfd/sim/reset`` with ``ready`` does
    in the sim_bridge)."""
    from lfd_ros.sim.world import SimWorld
    assert isinstance(world, SimWorld)
    hand = world.robot.grasp_hand
    q = ready_configuration(world.kin, world.home(), hand, world.robot.arms[hand])
    world.reset(object_pose=config.object_pose, goal_pose=config.goal_pose, q=q)
    world.step(int(round(settle / world.physics.timestep)))
