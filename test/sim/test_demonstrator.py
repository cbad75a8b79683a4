"""The scripted teleoperator succeeds on the 9 default configurations (headless, unpaced)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from lfd_ros.sim.demonstrator import StickGraspDemonstrator, Variation, min_jerk
from lfd_ros.sim.robots import jvrc1_dir
from lfd_ros.sim.runner import run_demo
from lfd_ros.sim.task import PHASES, OutcomeMonitor, default_configs
from lfd_ros.sim.world import SimWorld

needs_jvrc1 = pytest.mark.skipif(jvrc1_dir() is None, reason='JVRC1 model not found')


def _run_all(robot: str, subset: list[int] | None = None) -> None:
    world = SimWorld(robot)
    configs = default_configs(world.scene, 9)
    assert len({c.object_pose[:2] for c in configs}) == 9          # a 3 x 3 grid
    failures = []
    for config in configs if subset is None else [configs[i] for i in subset]:
        run = run_demo(world, config)
        assert [p for p, _ in run.timeline] == list(PHASES)        # every phase, in order
        if not run.outcome.success:
            failures.append(f'{config.demo_id}: {run.outcome.message}')
        assert run.outcome.max_lift >= 0.05 or not run.outcome.success
    assert not failures, failures


def test_default_robot_succeeds_in_all_9_configurations() -> None:
    _run_all('default')


@needs_jvrc1
def test_jvrc1_succeeds_in_the_default_configurations() -> None:
    """All 9 with LFD_SLOW_TESTS=1; else the grid's diagonal (two corners, the centre, each
    yaw) to keep the test set fast."""
    _run_all('jvrc1', None if os.environ.get('LFD_SLOW_TESTS') else [0, 4, 8])


def test_variation_is_seeded() -> None:
    world = SimWorld('default')
    config = default_configs(world.scene, 1)[0]
    a = StickGraspDemonstrator(config, rest_z=world.scene.rest_z, rng=np.random.default_rng(5))
    b = StickGraspDemonstrator(config, rest_z=world.scene.rest_z, rng=np.random.default_rng(5))
    c = StickGraspDemonstrator(config, rest_z=world.scene.rest_z, rng=np.random.default_rng(6))
    assert a.speed == b.speed != c.speed
    assert 0.7 <= a.speed <= 1.3
    np.testing.assert_array_equal(a.tremor(0.3), b.tremor(0.3))
    none = StickGraspDemonstrator(config, rest_z=world.scene.rest_z, variation=Variation.none())
    assert none.speed == 1.0 and not np.any(none.tremor(0.3))


def test_min_jerk_profile() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    ts = np.linspace(0, 1, 101)
    s = np.array([min_jerk(t) for t in ts])
    assert np.all(np.diff(s) >= 0)


def test_monitor_detects_a_drop_and_a_miss() -> None:
    start, goal = (0.3, -0.2, 1.1, 1, 0, 0, 0), (0.3, -0.05, 1.1, 1, 0, 0, 0)
    m = OutcomeMonitor(start, goal, 1.1)
    m.observe((0.3, -0.2, 1.2, 1, 0, 0, 0), 2)
    m.observe((0.3, -0.15, 1.2, 1, 0, 0, 0), 2)
    m.observe((0.3, -0.12, 1.19, 1, 0, 0, 0), 0)       # lost above the table
    out = m.result((0.3, -0.12, 1.1, 1, 0, 0, 0), 0)
    assert not out.success and out.dropped
    m = OutcomeMonitor(start, goal, 1.1)
    m.observe((0.3, -0.15, 1.2, 1, 0, 0, 0), 2)
    out = m.result((0.3, -0.01, 1.1, 1, 0, 0, 0), 0)                # 4 cm off
    assert not out.success and '4.0 cm' in out.message
    m = OutcomeMonitor(start, goal, 1.1)
    m.observe((0.3, -0.15, 1.2, 1, 0, 0, 0), 2)
    assert m.result((0.3, -0.06, 1.1, 1, 0, 0, 0), 0).success
    assert not m.result((0.3, -0.06, 1.1, 1, 0, 0, 0), 2).success  # not released
    m = OutcomeMonitor(start, goal, 1.1)
    m.observe((0.3, -0.15, 1.2, 1, 0, 0, 0), 0)                    # lifted, but not held
    assert 'lifted only 0.0 cm' in m.result((0.3, -0.06, 1.1, 1, 0, 0, 0), 0).message


def test_outside_configs_lie_beyond_the_ranges() -> None:
    from lfd_ros.sim.scene import SceneConfig
    from lfd_ros.sim.task import ConfigRanges, outside_configs, random_configs
    scene, r = SceneConfig(), ConfigRanges()
    for c in outside_configs(scene, 20, r, seed=2):
        x, y = c.object_pose[:2]
        inside_x = r.x[0] <= x <= r.x[1]
        inside_y = r.y[0] <= y <= r.y[1]
        assert inside_x != inside_y             # exactly one coordinate is outside
        scene.check_pose(c.object_pose, 'object')
    for c in random_configs(scene, 20, ranges=r, seed=2):
        assert r.x[0] <= c.object_pose[0] <= r.x[1] and r.y[0] <= c.object_pose[1] <= r.y[1]
    assert outside_configs(scene, 3, r, seed=5) == outside_configs(scene, 3, r, seed=5)
