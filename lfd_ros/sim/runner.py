"""Run episodes headless, in-process, without ROS (fast; used by tests and benchmarks).

:func:`run_demo` performs one scripted demonstration (the FSM the ``teleop_demonstrator`` node
drives over DDS); :func:`run_execution` executes a learned task through the core execution
logic (:mod:`lfd_ros.core.skills.execution`, what the skill server runs) on a :class:`SimRobot`.
Both follow the episode protocol of :mod:`lfd_ros.sim.episode` and are judged by it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lfd_ros.core.skills.execution import (
    ExecutionConfig,
    ExecutionResult,
    GripperMeasurement,
    TaskExecution,
)
from lfd_ros.core.skills.planner import SkillPlan, TaskPlanner
from lfd_ros.core.skills.task import Task
from lfd_ros.errors import LfdError
from lfd_ros.sim.demonstrator import Command, Observation, StickGraspDemonstrator, Variation
from lfd_ros.sim.episode import Episode, reset_world
from lfd_ros.sim.task import Outcome, TaskConfig
from lfd_ros.sim.trajectory import JointTrajectory
from lfd_ros.sim.world import SimWorld

if TYPE_CHECKING:
    from lfd_ros.sim.tasks import TaskSpec


@dataclass(frozen=True)
class DemoRun:
    config: TaskConfig
    outcome: Outcome
    timeline: tuple[tuple[str, float], ...]
    duration: float
    ik_failures: int


def episode_for(world: SimWorld, hand: str | None = None,
                spec: TaskSpec | None = None) -> Episode:
    """The task's episode for ``world``'s grasping hand (or ``hand``), judged by ``spec``'s
    success criterion (default: the stick grasp's)."""
    return Episode(hand=hand or world.robot.grasp_hand, rest_z=world.scene.rest_z,
                   monitor=None if spec is None else spec.make_monitor)


def observe(world: SimWorld, hand: str) -> Observation:
    """What the teleoperator sees in ``world`` (the episode's contact rule)."""
    return episode_for(world, hand)._read(world)


def prepare(world: SimWorld, config: TaskConfig, *, settle: float = 0.3) -> None:
    """Reset the world to ``config`` with the grasping hand at the ready pose, and settle."""
    reset_world(world, config, settle=settle)


def run_demo(world: SimWorld, config: TaskConfig, *, rate: float = 100.0,
             variation: Variation | None = None, settle: float = 0.3, after: float = 0.5,
             on_step: Callable[[SimWorld, Command], None] | None = None,
             spec: TaskSpec | None = None) -> DemoRun:
    """Perform one demonstration of ``config`` in ``world``; returns its outcome and phases.

    ``rate`` is the teleoperation command rate (Hz). ``on_step`` is called after every command
    (e.g. to record). ``spec``: the task (:mod:`lfd_ros.sim.tasks`; default the stick grasp).
    """
    hand = world.robot.grasp_hand
    reset_world(world, config, settle=settle)
    rng = np.random.default_rng(config.seed)
    demo = (StickGraspDemonstrator(config, rest_z=world.scene.rest_z, hand=hand,
                                   variation=variation, rng=rng) if spec is None else
            spec.make_demonstrator(config, rest_z=world.scene.rest_z, hand=hand, rng=rng,
                                   variation=variation))
    episode = episode_for(world, spec=spec)
    obs = episode.initialize(world, config)
    steps = max(1, int(round(1.0 / (rate * world.physics.timestep))))
    t_start = world.time
    pos, quat = world.hand_pose(hand)
    cmd = demo.start(world.time, pos, quat, obs)
    failures = 0
    while True:
        result = world.set_hand_target(hand, cmd.position, cmd.quat_wxyz)
        failures += not result.success
        world.set_gripper(hand, cmd.gripper)
        if on_step is not None:
            on_step(world, cmd)
        world.step(steps)
        obs = episode.observe(world)
        if cmd.done:
            break
        cmd = demo.update(world.time, obs)
    world.step(int(round(after / world.physics.timestep)))
    episode.observe(world)
    return DemoRun(config, episode.outcome(), tuple(demo.timeline), world.time - t_start,
                   failures)


class SimRobot:
    """The :class:`~lfd_ros.core.skills.execution.Robot` of an in-process :class:`SimWorld`:
    plans go to its JointTrajectory controller (with the gripper joint as a channel), waiting
    steps the physics and calls ``on_step`` every 10 ms (e.g. an episode's ``observe``)."""

    def __init__(self, world: SimWorld, hand: str,
                 on_step: Callable[[SimWorld], object] | None = None,
                 object_pose: Callable[[], np.ndarray | None] | None = None) -> None:
        self.world = world
        self.hand = hand
        self.on_step = on_step
        self._object = object_pose

    def now(self) -> float:
        return self.world.time

    def joint_positions(self) -> np.ndarray:
        return self.world.joint_state()[1]

    def object_pose(self) -> np.ndarray | None:
        if self._object is not None:
            return self._object()
        return np.asarray(self.world.object_pose(), dtype=float)

    def gripper(self) -> GripperMeasurement:
        g = self.world.gripper(self.hand)
        return GripperMeasurement(g.opening, g.in_contact, g.grip_force)

    def send(self, plan: SkillPlan) -> None:
        grip = self.world.robot.grippers[self.hand]
        value = grip.open + (grip.closed - grip.open) * plan.gripper
        names = (*plan.joints.joint_names, grip.joint)
        pos = np.column_stack([plan.joints.q, value])
        vel = np.column_stack([plan.joints.qd, np.gradient(value, plan.joints.t)
                               if len(value) > 2 else np.zeros(len(value))])
        times = plan.joints.t[1:]       # the first point is the current state
        self.world.set_trajectory(JointTrajectory(
            joint_names=names, times=tuple(float(v) for v in times),
            positions=tuple(tuple(r) for r in pos[1:]),
            velocities=tuple(tuple(r) for r in vel[1:])))

    def hold(self) -> None:
        names, q, _, _ = self.world.joint_state()
        arm = self.world.robot.arms[self.hand]
        self.world.set_joint_targets({n: float(q[names.index(n)]) for n in arm})
        self.world.trajectory.cancel()

    def wait(self, seconds: float) -> None:
        dt = self.world.physics.timestep
        n = max(1, int(round(seconds / dt)))
        chunk = max(1, int(round(0.01 / dt)))
        while n > 0:
            k = min(chunk, n)
            self.world.step(k)
            n -= k
            if self.on_step is not None:
                self.on_step(self.world)


@dataclass(frozen=True)
class ExecutionRun:
    config: TaskConfig
    execution: ExecutionResult | None    # None: refused before anything moved
    outcome: Outcome                     # the task's outcome in the simulation
    message: str                         # refusal, or the execution's message


def run_execution(world: SimWorld, planner: TaskPlanner, task: Task, config: TaskConfig, *,
                  execution: ExecutionConfig | None = None, settle: float = 0.3,
                  after: float = 0.5, spec: TaskSpec | None = None) -> ExecutionRun:
    """Execute ``task`` for ``config`` in ``world`` through :class:`TaskExecution`, as the
    skill server does; the task's outcome is judged by the episode from the object's state
    (by ``spec``'s success criterion, default the stick grasp's)."""
    reset_world(world, config, settle=settle)
    episode = episode_for(world, planner.hand, spec)
    episode.initialize(world, config)
    robot = SimRobot(world, planner.hand, on_step=episode.observe)
    run = TaskExecution(planner, task, config.parameters(), robot, execution)
    try:
        run.plan()
    except LfdError as err:
        return ExecutionRun(config, None, episode.outcome(), f'refused: {err}')
    result = run.run()
    robot.wait(after)
    return ExecutionRun(config, result, episode.outcome(), result.message)
