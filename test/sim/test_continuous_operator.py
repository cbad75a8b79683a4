"""The continuous (person-like) operator style, in MuJoCo, headless.

Its style is checked on what it did in the simulation (the recorded hand and gripper), and the
learning chain is checked on its demonstrations: recorded with no task parameters and no phases,
learned without ground truth, then executed at new poses and judged by the simulation's outcome.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from lfd_ros.sim.continuous_operator import ContinuousOperator, PersonStyle
from lfd_ros.sim.demonstrator import Observation, _hand_yaw
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.person_demo import make_operator, record_person_demo
from lfd_ros.sim.task import PHASES, ConfigRanges, TaskConfig, random_configs
from lfd_ros.sim.world import SimWorld

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def world() -> SimWorld:
    return SimWorld('default')


@pytest.fixture(scope='module')
def run(world: SimWorld):  # type: ignore[no-untyped-def]
    cfg = random_configs(world.scene, 1, seed=41)[0]
    return record_person_demo(world, cfg, style='continuous', rng=np.random.default_rng(3))


def _speed(demo, hand: str = 'right') -> np.ndarray:  # type: ignore[no-untyped-def]
    v = np.column_stack([demo.column(f'{hand}_hand/linear_velocity_{c}') for c in 'xyz'])
    k = 15                        # 0.15 s moving average: above the tremor's period
    return np.convolve(np.linalg.norm(v, axis=1), np.ones(k) / k, mode='same')


def test_a_continuous_demonstration_succeeds_and_records_sensors_only(run) -> None:  # type: ignore[no-untyped-def]
    assert run.outcome.success, run.outcome.message
    d = run.demo
    assert d.phases is None and d.parameters == {} and d.outcome == {}
    for name in ('object/position_x', 'object/orientation_w', 'right_hand/position_z',
                 'right_hand/linear_velocity_x', 'right_hand/gripper_opening',
                 'wrench/right_hand/force_z'):
        assert d.has(name), name
    assert [p for p, _ in run.timeline] == list(PHASES)
    times = [t for _, t in run.timeline]
    assert times == sorted(times) and times[-1] < d.duration


def test_no_rest_between_the_approach_and_the_descent(run) -> None:  # type: ignore[no-untyped-def]
    speed = _speed(run.demo)
    rate = run.demo.rate
    t_pre = dict(run.timeline)['pre_grasp']
    i = int(t_pre * rate)
    window = speed[i - int(0.3 * rate): i + int(0.3 * rate)]
    assert window.min() > 0.03, f'the hand nearly stops at the approach/descent boundary: ' \
                                f'{window.min():.3f} m/s'


def test_overshoot_past_the_grasp_point_then_corrected(run) -> None:  # type: ignore[no-untyped-def]
    d = run.demo
    hand = np.column_stack([d.column(f'right_hand/position_{c}') for c in 'xy'])
    stick = np.array([d.column('object/position_x')[0], d.column('object/position_y')[0]])
    t = dict(run.timeline)
    i_lift = int(t['lift'] * d.rate)
    quat = [d.column(f'right_hand/orientation_{c}')[i_lift] for c in 'wxyz']
    grip_yaw = _hand_yaw(quat)                    # where the fingers point at the grasp
    fwd = np.array([math.cos(grip_yaw), math.sin(grip_yaw)])
    along = (hand[:i_lift] - stick) @ fwd          # hand's advance along its approach
    final = float(np.median(along[-10:]))
    assert along.max() - final > 0.004, f'no overshoot: {along.max() - final:.4f} m'


def test_the_gripper_closes_while_the_hand_still_moves(run) -> None:  # type: ignore[no-untyped-def]
    d = run.demo
    speed = _speed(d)
    opening = d.column('right_hand/gripper_opening')
    i_close = int(np.argmax(opening < opening.max() - 0.005))   # fingers start closing
    assert speed[i_close] > 0.01, f'the hand was at rest when the gripper closed ' \
                                  f'({speed[i_close]:.3f} m/s)'


def test_style_varies_with_the_seed_and_repeats_with_it(world: SimWorld) -> None:
    cfg = random_configs(world.scene, 1, seed=5)[0]
    a = record_person_demo(world, cfg, style='continuous', rng=np.random.default_rng(1))
    b = record_person_demo(world, cfg, style='continuous', rng=np.random.default_rng(1))
    c = record_person_demo(world, cfg, style='continuous', rng=np.random.default_rng(2))
    assert a.timeline == b.timeline
    assert a.timeline != c.timeline


def test_bad_input_is_refused() -> None:
    cfg = TaskConfig('x', (0.35, -0.24, 1.1, 1, 0, 0, 0), (0.35, -0.1, 1.1, 1, 0, 0, 0), 0)
    op = ContinuousOperator(cfg, rest_z=1.1, style=PersonStyle.steady())
    obs = Observation((0.35, -0.24, 1.1, 1, 0, 0, 0))
    with pytest.raises(DemonstrationError, match='start'):
        op.update(0.0, obs)
    with pytest.raises(DemonstrationError, match='3 values'):
        op.start(0.0, [0.2, -0.26], [1, 0, 0, 0], obs)
    with pytest.raises(DemonstrationError, match='style'):
        make_operator('jerky', cfg, rest_z=1.1, hand='right', rng=np.random.default_rng(0))


def _bench():  # type: ignore[no-untyped-def]
    """benchmarks/bench_person.py: its executor (judged by the simulation) and its ADAPTER."""
    spec = importlib.util.spec_from_file_location('bench_person',
                                                  ROOT / 'benchmarks' / 'bench_person.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# issue 11: a person's demonstrations (sensors only) are learned and the task then succeeds
def test_learned_from_person_demonstrations_succeeds_at_new_poses(world: SimWorld) -> None:
    from lfd_ros.core.skills.learning import learn_task
    from lfd_ros.core.skills.planner import TaskPlanner
    bench = _bench()
    hand = world.robot.grasp_hand
    ranges = ConfigRanges()
    runs = [record_person_demo(world, cfg, style='continuous')
            for cfg in random_configs(world.scene, 5, ranges=ranges, seed=21)]
    assert all(r.outcome.success for r in runs), [r.outcome.message for r in runs]
    # what the learner reads: sensors only (no parameters, no phases); learn_task perceives
    # the task parameters from the object's pose features
    demos = [r.demo for r in runs]
    assert all(d.phases is None and not d.parameters for d in demos)
    task = learn_task(demos, hand=hand, segmentation='bocpd')
    planner = TaskPlanner(world.kin, hand=hand, joints=world.robot.arms[hand], dt=0.01)
    outcomes = [bench.execute(world, planner, task, cfg)
                for cfg in random_configs(world.scene, 3, ranges=ranges, seed=22)]
    assert all(ok for ok, _ in outcomes), outcomes
