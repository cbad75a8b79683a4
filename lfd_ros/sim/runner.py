"""Run scripted demonstrations headless, in-process, without ROS (fast; used by tests and
benchmarks, and by the same FSM the ``teleop_demonstrator`` node drives over DDS)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lfd_ros.sim.demonstrator import (Command, Observation, StickGraspDemonstrator, Variation,
                                      ready_configuration)
from lfd_ros.sim.task import Outcome, OutcomeMonitor, TaskConfig
from lfd_ros.sim.world import SimWorld


@dataclass(frozen=True)
class DemoRun:
    config: TaskConfig
    outcome: Outcome
    timeline: tuple[tuple[str, float], ...]
    duration: float
    ik_failures: int


def observe(world: SimWorld, hand: str) -> Observation:
    grip = world.gripper(hand)
    return Observation(tuple(world.object_pose()), grip.contact_fingers, grip.opening)


def prepare(world: SimWorld, config: TaskConfig, *, settle: float = 0.3) -> None:
    """Reset the world to ``config`` with the grasping hand at the ready pose, and settle."""
    hand = world.robot.grasp_hand
    q = ready_configuration(world.kin, world.home(), hand, world.robot.arms[hand])
    world.reset(object_pose=config.object_pose, goal_pose=config.goal_pose, q=q)
    world.step(int(round(settle / world.physics.timestep)))


def run_demo(world: SimWorld, config: TaskConfig, *, rate: float = 100.0,
             variation: Variation | None = None, settle: float = 0.3, after: float = 0.5,
             on_step: Callable[[SimWorld, Command], None] | None = None) -> DemoRun:
    """Perform one demonstration of ``config`` in ``world``; returns its outcome and phases.

    ``rate`` is the teleoperation command rate (Hz). ``on_step`` is called after every command
    (e.g. to record).
    """
    hand = world.robot.grasp_hand
    prepare(world, config, settle=settle)
    demo = StickGraspDemonstrator(config, rest_z=world.scene.rest_z, hand=hand,
                                  variation=variation, rng=np.random.default_rng(config.seed))
    monitor = OutcomeMonitor(config.object_pose, config.goal_pose, world.scene.rest_z)
    steps = max(1, int(round(1.0 / (rate * world.physics.timestep))))
    t_start = world.time
    pos, quat = world.hand_pose(hand)
    cmd = demo.start(world.time, pos, quat, observe(world, hand))
    failures = 0
    while True:
        result = world.set_hand_target(hand, cmd.position, cmd.quat_wxyz)
        failures += not result.success
        world.set_gripper(hand, cmd.gripper)
        if on_step is not None:
            on_step(world, cmd)
        world.step(steps)
        obs = observe(world, hand)
        monitor.update(cmd.phase, obs.object_pose, obs.fingers_touching)
        if cmd.done:
            break
        cmd = demo.update(world.time, obs)
    world.step(int(round(after / world.physics.timestep)))
    obs = observe(world, hand)
    outcome = monitor.result(obs.object_pose, obs.fingers_touching)
    return DemoRun(config, outcome, tuple(demo.timeline), world.time - t_start, failures)
