"""lfd_ros.io.demos: synthetic demonstration bags written with write_bag, loaded back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from synthetic_demos import PHASES, signals, write_demo_bag

from lfd_ros.core.errors import DemoError
from lfd_ros.io.demos import load_demonstration, load_task
from lfd_ros.io.errors import BagError


def test_round_trip_features_metadata_phases(tmp_path: Path) -> None:
    duration = 4.0
    path = write_demo_bag(tmp_path / 'd0', demo_id='d0', duration=duration)
    demo = load_demonstration(path, rate=100.0)
    assert demo.name == 'd0' and demo.task == 'stick_grasp' and demo.robot == 'synthetic'
    assert demo.parameters['object_pose'] == [0.4, -0.2, 0.8, 1.0, 0.0, 0.0, 0.0]
    assert demo.outcome == {'success': True, 'message': 'placed'}
    assert demo.source == str(path)
    # time base: 100 Hz from 0 over the whole recording
    assert demo.t[0] == 0.0
    np.testing.assert_allclose(np.diff(demo.t), 0.01, atol=1e-9)
    assert demo.duration == pytest.approx(duration, abs=0.011)
    for name in ['joint/R_ELBOW_P/position', 'joint/R_ELBOW_P/velocity',
                 'joint/R_ELBOW_P/effort', 'wrench/right_hand/force_x',
                 'wrench/right_hand/torque_z', 'imu/orientation_w', 'imu/angular_velocity_x',
                 'imu/linear_acceleration_z', 'right_hand/position_x', 'right_hand/orientation_z',
                 'right_hand/linear_velocity_x', 'right_hand/angular_velocity_z',
                 'right_hand/gripper_opening', 'right_hand/grip_force']:
        assert demo.has(name), name
    expected = signals(demo.t, duration=duration)
    smooth = ['joint/R_SHOULDER_P/position', 'joint/R_ELBOW_P/position',
              'joint/L_ELBOW_P/position', 'right_hand/position_x', 'imu/linear_acceleration_z']
    for name in smooth:
        np.testing.assert_allclose(demo.column(name), expected[name], atol=1e-3, err_msg=name)
    # steps: equal except within one source sample of the switching instants
    for name in ['right_hand/gripper_opening', 'wrench/right_hand/force_z']:
        err = np.abs(demo.column(name) - expected[name])
        assert (err > 1e-9).sum() <= 4, name
    # the recorded quaternion flips sign every other sample: the feature is continuous
    qw = demo.column('right_hand/orientation_w')
    qz = demo.column('right_hand/orientation_z')
    np.testing.assert_allclose(qw, np.cos(0.25 * demo.t), atol=1e-4)
    np.testing.assert_allclose(qz, np.sin(0.25 * demo.t), atol=1e-4)
    # ground-truth phases: the 8 phases in order, switching at k * duration / 8
    assert demo.phase_names == PHASES
    assert demo.phases is not None
    np.testing.assert_array_equal(np.unique(demo.phases), np.arange(8))
    bounds = demo.phase_boundaries()
    np.testing.assert_allclose(demo.t[bounds], np.arange(1, 8) * duration / 8, atol=0.011)
    # select and column
    sub = demo.select(['right_hand/grip_force', 'joint/R_ELBOW_P/position'])
    assert sub.feature_names == ('right_hand/grip_force', 'joint/R_ELBOW_P/position')
    np.testing.assert_array_equal(sub.column('right_hand/grip_force'),
                                  demo.column('right_hand/grip_force'))
    with pytest.raises(KeyError, match='no feature'):
        demo.column('joint/NOPE/position')


def test_rate_changes_time_base(tmp_path: Path) -> None:
    path = write_demo_bag(tmp_path / 'd', duration=2.0)
    demo = load_demonstration(path, rate=50.0)
    assert demo.n_samples == 101
    assert demo.rate == pytest.approx(50.0)


def test_load_task_folder(tmp_path: Path) -> None:
    for i in range(3):
        write_demo_bag(tmp_path / 'task' / f'demo_{i}', demo_id=f'demo_{i}', duration=2.0,
                       amp=0.3 + 0.05 * i)
    demos = load_task(tmp_path / 'task')
    assert [d.name for d in demos] == ['demo_0', 'demo_1', 'demo_2']
    assert len({d.feature_names for d in demos}) == 1


def test_mixed_robots_rejected(tmp_path: Path) -> None:
    write_demo_bag(tmp_path / 'task' / 'a', demo_id='a', duration=1.0, robot='jvrc1')
    write_demo_bag(tmp_path / 'task' / 'b', demo_id='b', duration=1.0, robot='other')
    with pytest.raises(DemoError, match='different robots'):
        load_task(tmp_path / 'task')


def test_missing_topic_named(tmp_path: Path) -> None:
    write_demo_bag(tmp_path / 'task' / 'a', demo_id='a', duration=1.0)
    write_demo_bag(tmp_path / 'task' / 'b', demo_id='b', duration=1.0, with_cartesian=False)
    with pytest.raises(DemoError, match=r"'b' lacks .*right_hand/"):
        load_task(tmp_path / 'task', kinematics=None)


def test_nan_rejected(tmp_path: Path) -> None:
    path = write_demo_bag(tmp_path / 'a', duration=1.0, nan_at=0.5)
    with pytest.raises(DemoError, match='NaN.*joint/R_ELBOW_P/position'):
        load_demonstration(path)


def test_missing_bag_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='does not exist'):
        load_demonstration(tmp_path / 'nope')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no bags'):
        load_task(tmp_path / 'empty')


def assert_hand_is_fk(demo: Any, kin: Any, i: int) -> None:
    """The right hand's position at sample ``i`` is the forward kinematics of the joints."""
    q = np.zeros(len(kin.joint_names))
    for k, j in enumerate(kin.joint_names):
        if demo.has(f'joint/{j}/position'):
            q[k] = demo.column(f'joint/{j}/position')[i]
    pos, _ = kin.fk(q, 'right')
    np.testing.assert_allclose([demo.column(f'right_hand/position_{c}')[i] for c in 'xyz'], pos,
                               atol=1e-9)


def test_forward_kinematics_of_the_robot_when_cartesian_topics_are_missing(
        tmp_path: Path) -> None:
    robots = pytest.importorskip('lfd_ros.sim.robots')
    pytest.importorskip('lfd_ros.core.kinematics')
    from lfd_ros.io.demos import robot_kinematics
    try:
        robots.load_robot('default')
    except Exception as err:  # the sim engineer's model may not be there yet
        pytest.skip(f'default robot not loadable: {err}')
    found = robot_kinematics('default')
    assert found is not None
    kin, hands = found
    path = write_demo_bag(tmp_path / 'fk', duration=1.0, with_cartesian=False, robot='default')
    demo = load_demonstration(path)  # kinematics='auto': the robot named in the metadata
    for hand in hands:
        assert demo.has(f'{hand}_hand/position_x') and demo.has(f'{hand}_hand/orientation_w')
    assert_hand_is_fk(demo, kin, demo.n_samples // 2)


def test_a_hand_topic_that_ended_early_is_read_from_the_joints(tmp_path: Path) -> None:
    """A recording whose hand pose stream stopped before the others (the recorder names it in
    ``incomplete_end``) keeps its whole length: the hand is read from the joints by forward
    kinematics, not the demonstration cut at the stream's last message."""
    robots = pytest.importorskip('lfd_ros.sim.robots')
    pytest.importorskip('lfd_ros.core.kinematics')
    from synthetic_demos import NS, demo_messages

    from lfd_ros.io import bags
    from lfd_ros.io.demos import robot_kinematics
    try:
        robots.load_robot('default')
    except Exception as err:  # the model may not be there
        pytest.skip(f'default robot not loadable: {err}')
    kin, _hands = robot_kinematics('default')  # type: ignore[misc]
    late = {'/lfd/right_hand/pose', '/lfd/wrench/left_hand'}
    cut_ns = 5 * NS + NS // 2                     # these two stop 0.5 s into a 2 s recording
    msgs = [m for m in demo_messages(duration=2.0, demo_id='d1')
            if not (m[0] in late and m[2] > cut_ns)]
    meta = {'task': 'stick_grasp', 'demo_id': 'd1', 'robot': 'default',
            'incomplete_end': sorted(late)}
    path = bags.write_bag(tmp_path / 'late', iter(msgs), metadata=meta)
    whole = bags.write_bag(tmp_path / 'whole', demo_messages(duration=2.0, demo_id='d2'),
                           metadata={**meta, 'demo_id': 'd2', 'incomplete_end': []})
    demo = load_demonstration(path)
    assert demo.t[-1] > 1.9, demo.t[-1]           # not cut at 0.5 s
    assert not demo.has('wrench/left_hand/force_x')
    assert_hand_is_fk(demo, kin, demo.n_samples - 5)   # after the pose stream ended
    # with a complete recording of the same task: the features every one has
    both = load_task([path, whole])
    assert both[0].feature_names == both[1].feature_names
    assert not both[1].has('wrench/left_hand/force_x') and both[1].t[-1] > 1.9
