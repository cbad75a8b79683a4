"""The episode protocol: one contact rule, the outcome judged from the stick's own state."""

from __future__ import annotations

import pytest

from lfd_ros.sim.episode import Episode, GripperSample, LatestState, fingers_touching
from lfd_ros.sim.errors import SimError
from lfd_ros.sim.task import OutcomeMonitor, TaskConfig

START = (0.30, -0.20, 1.10, 1.0, 0.0, 0.0, 0.0)
GOAL = (0.30, -0.05, 1.10, 1.0, 0.0, 0.0, 0.0)


def at(x: float, y: float, z: float) -> tuple[float, ...]:
    return (x, y, z, 1.0, 0.0, 0.0, 0.0)


def test_contact_rule() -> None:
    assert fingers_touching(False, 3.0) == 0
    assert fingers_touching(True, 0.1) == 1
    assert fingers_touching(True, 0.5) == 2


def carry(episode: Episode, world: LatestState, path: list[tuple[tuple[float, ...], bool]]
          ) -> None:
    for pose, held in path:
        world.set_object(pose)
        world.set_gripper('right', GripperSample(0.04 if held else 0.08, held,
                                                 2.0 if held else 0.0))
        episode.observe(world)


def test_episode_judges_a_carried_stick_whatever_the_skills_are_called() -> None:
    world = LatestState()
    world.set_object(START)
    episode = Episode(hand='right', rest_z=1.10)
    episode.initialize(world, TaskConfig('x', START, GOAL, 0))
    lift = [(at(0.30, -0.20 + 0.15 * k / 10, 1.10 + 0.08 * min(k, 3) / 3), True)
            for k in range(11)]
    carry(episode, world, [(START, True)] + lift + [(at(0.30, -0.055, 1.10), True),
                                                    (at(0.30, -0.055, 1.10), False)])
    out = episode.outcome()
    assert out.success, out.message
    assert out.max_lift == pytest.approx(0.08)
    assert out.place_error == pytest.approx(0.005, abs=1e-9)


def test_episode_failures_name_the_reason() -> None:
    world = LatestState()
    world.set_object(START)
    # never lifted 5 cm while held (pushed along the table)
    ep = Episode(hand='right', rest_z=1.10)
    ep.initialize(world, TaskConfig('x', START, GOAL, 0))
    carry(ep, world, [(at(0.30, -0.12, 1.11), True), (at(0.30, -0.05, 1.10), False)])
    out = ep.outcome()
    assert not out.success and 'lifted only 1.0 cm' in out.message
    # lost 8 cm above the table
    ep.initialize(world, TaskConfig('x', START, GOAL, 0))
    carry(ep, world, [(at(0.30, -0.18, 1.18), True), (at(0.30, -0.15, 1.18), False),
                      (at(0.30, -0.15, 1.10), False)])
    out = ep.outcome()
    assert not out.success and out.dropped and 'lost the stick' in out.message
    # set down 4 cm off, then not released
    ep.initialize(world, TaskConfig('x', START, GOAL, 0))
    carry(ep, world, [(at(0.30, -0.18, 1.18), True), (at(0.30, -0.01, 1.10), False)])
    assert '4.0 cm from the goal' in ep.outcome().message
    ep.initialize(world, TaskConfig('x', START, GOAL, 0))
    carry(ep, world, [(at(0.30, -0.18, 1.18), True), (at(0.30, -0.05, 1.10), True)])
    assert ep.outcome().message == 'the stick was not released'


def test_episode_needs_initialize_and_an_object() -> None:
    ep = Episode(hand='right', rest_z=1.1)
    with pytest.raises(SimError, match='initialize'):
        ep.outcome()
    with pytest.raises(SimError, match='no object pose'):
        ep.initialize(LatestState(), TaskConfig('x', START, GOAL, 0))


def test_monitor_ignores_the_phase_argument() -> None:
    a, b = OutcomeMonitor(START, GOAL, 1.1), OutcomeMonitor(START, GOAL, 1.1)
    for pose, fingers in ((at(0.3, -0.2, 1.17), 2), (at(0.3, -0.06, 1.1), 2)):
        a.update('segment_3', pose, fingers)
        b.observe(pose, fingers)
    assert a.result(at(0.3, -0.06, 1.1), 0) == b.result(at(0.3, -0.06, 1.1), 0)
    assert a.result(at(0.3, -0.06, 1.1), 0).success


def test_an_observation_not_judged_leaves_the_outcome_alone() -> None:
    """A stale stick pose (still lifted) with the gripper opening at the goal is a drop when
    judged; ``judge=False`` (the ROS teleoperator's unsynchronized observation) is not."""
    lift = [(at(0.30, -0.20 + 0.15 * k / 10, 1.18), True) for k in range(11)]
    outcomes = []
    for judge in (True, False):
        world = LatestState()
        world.set_object(START)
        ep = Episode(hand='right', rest_z=1.10)
        ep.initialize(world, TaskConfig('x', START, GOAL, 0))
        carry(ep, world, [(START, True), *lift, (at(0.30, -0.05, 1.10), True)])
        world.set_object(at(0.30, -0.05, 1.18))         # an old pose, from the carry
        world.set_gripper('right', GripperSample(0.08, False, 0.0))
        obs = ep.observe(world, judge=judge)
        assert obs.fingers_touching == 0                # the teleoperator still sees it
        world.set_object(at(0.30, -0.05, 1.10))         # then the fresh one
        ep.observe(world)
        outcomes.append(ep.outcome())
    assert not outcomes[0].success and 'lost the stick 8.0 cm' in outcomes[0].message
    assert outcomes[1].success, outcomes[1].message
