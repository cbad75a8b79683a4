"""Task parameters perceived from the object poses, frames from them, skills named from signals
(lfd_ros.core.skills.task_parameters, learning)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from synthetic_task import GRASP_REL, OBJECT_NAMES, demo, grid_demos

from lfd_ros.core.skills.frames import compose, yaw_quat
from lfd_ros.core.skills.learning import choose_frame, feature_hand, learn_task, segment_label
from lfd_ros.core.skills.task_parameters import (
    TaskParameterError,
    candidate_frames,
    object_prefixes,
    perceive,
)


def without(d, prefix: str):  # type: ignore[no-untyped-def]
    keep = [n for n in d.feature_names if not n.startswith(prefix)]
    return d.select(keep)


def test_perceived_poses_are_the_object_and_its_goal() -> None:
    demos = grid_demos(9)
    for d, p in zip(demos, perceive(demos), strict=False):
        tr = p.primary_track
        assert tr.moved and tr.hand == 'right' and p.primary == 'object'
        np.testing.assert_allclose(tr.grasp_pose, d.parameters['object_pose'], atol=1e-6)
        np.testing.assert_allclose(tr.release_pose, d.parameters['goal_pose'], atol=1e-6)
        # the grasp is when the grip starts closing, the release when it starts opening
        b = d.phase_boundaries()
        assert abs(tr.grasp_index - b[0]) <= 1 and abs(tr.release_index - b[2]) <= 1
        assert p.parameters().keys() == {'object_pose', 'goal_pose'}
        assert p.warnings == ()


def test_noise_and_no_gripper_signal() -> None:
    rng = np.random.default_rng(4)
    demos = grid_demos(3)
    noisy = []
    for d in demos:
        x = d.features.copy()
        cols = [d.index(n) for n in OBJECT_NAMES[:3]]
        x[:, cols] += rng.normal(0, 0.001, (d.n_samples, 3))      # 1 mm perception noise
        noisy.append(without(d.with_features(x), 'right_hand/gripper'))
    for d, p in zip(demos, perceive(noisy), strict=False):
        tr = p.primary_track
        # without a gripper the grasp is where the object starts moving, the release where it
        # stops: the poses still within a few mm
        assert np.linalg.norm(tr.grasp_pose[:3] - d.parameters['object_pose'][:3]) < 0.004
        assert np.linalg.norm(tr.release_pose[:3] - d.parameters['goal_pose'][:3]) < 0.004


def test_the_nearest_hand_grasps() -> None:
    d = grid_demos(1)[0]
    far = np.tile([0.0, 0.6, 0.9], (d.n_samples, 1))
    left = d.with_features(np.column_stack([d.features, far]),
                           d.feature_names + tuple(f'left_hand/position_{c}' for c in 'xyz'))
    [p] = perceive([left])
    assert p.primary_track.hand == 'right'


def test_no_object_stream_or_no_motion_is_an_error_naming_the_bag() -> None:
    d = replace(without(grid_demos(1)[0], 'object/'), source='/bags/t/demo_7')
    with pytest.raises(TaskParameterError, match=r'/bags/t/demo_7.*no object pose'):
        learn_task([d])
    still = grid_demos(1)[0]
    x = still.features.copy()
    for _j, n in enumerate(OBJECT_NAMES):
        x[:, still.index(n)] = x[0, still.index(n)]
    still = replace(still.with_features(x), source='/bags/t/demo_8')
    with pytest.raises(TaskParameterError, match=r'/bags/t/demo_8.*no object moved'):
        learn_task([still])
    with pytest.raises(TaskParameterError, match='not of the form'):
        object_prefixes(['/camera/points'])


def test_annotations_far_from_the_perceived_ones_warn() -> None:
    demos = grid_demos(3)
    off = dict(demos[1].parameters)
    off['goal_pose'] = (np.array(off['goal_pose']) + [0.02, 0, 0, 0, 0, 0, 0]).tolist()
    near = dict(demos[2].parameters)
    near['object_pose'] = (np.array(near['object_pose']) + [0, 0.005, 0, 0, 0, 0, 0]).tolist()
    identity = {'object_pose': [0, 0, 0, 1, 0, 0, 0], 'goal_pose': [0, 0, 0, 1, 0, 0, 0]}
    annotated = [replace(demos[0], parameters=identity), replace(demos[1], parameters=off),
                 replace(demos[2], parameters=near)]
    task = learn_task(annotated, n_basis=10, segmentation='ground_truth')
    assert len(task.warnings) == 1, task.warnings
    assert "'demo_1'" in task.warnings[0] and 'goal_pose is 2.0 cm' in task.warnings[0]
    # the annotations change nothing else: the same skills as without any
    bare = learn_task([replace(d, parameters={}) for d in demos], n_basis=10,
                      segmentation='ground_truth')
    for a, b in zip(task.skills, bare.skills, strict=False):
        assert a.frame == b.frame
        np.testing.assert_allclose(a.goal_relative, b.goal_relative, atol=1e-9)
        np.testing.assert_allclose(a.demo_parameters, b.demo_parameters, atol=1e-12)


def test_frames_come_from_the_perceived_parameters() -> None:
    rng = np.random.default_rng(1)
    params = []
    for _ in range(6):
        params.append({k: np.concatenate([[*rng.uniform(-0.3, 0.3, 2), 0.7],
                                          yaw_quat(rng.uniform(-1, 1))]).tolist()
                       for k in ('object_pose', 'goal_pose', 'cup_pose')})
    assert candidate_frames(params[0]) == ('object', 'goal', 'cup', 'world')
    rel = np.array([0.05, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0])
    for key, frame in (('cup_pose', 'cup'), ('goal_pose', 'goal'), ('object_pose', 'object')):
        ends = [compose(np.array(p[key]) * [1, 1, 0, 1, 1, 1, 1], rel) for p in params]
        got, goal = choose_frame(ends, params)
        assert got == frame
        np.testing.assert_allclose(goal[:3], rel[:3], atol=1e-9)
    fixed = [np.array([0.4, -0.1, 0.9, 1.0, 0, 0, 0])] * 6
    assert choose_frame(fixed, params)[0] == 'world'


def test_a_second_object_gives_its_own_frames_and_the_moving_one_is_primary() -> None:
    demos = []
    for k, d in enumerate(grid_demos(4)):
        cup = np.tile(np.concatenate([[0.6 + 0.01 * k, 0.1, 0.75], yaw_quat(0.0)]),
                      (d.n_samples, 1))
        demos.append(d.with_features(np.column_stack([d.features, cup]),
                                     d.feature_names + tuple(n.replace('object', 'cup')
                                                             for n in OBJECT_NAMES)))
    ps = perceive(demos, object_topics=['/lfd/cup/pose', '/lfd/object/pose'])
    assert all(p.primary == 'object' for p in ps)        # the cup never moved
    assert set(ps[0].parameters()) == {'object_pose', 'goal_pose', 'cup_pose', 'cup_goal_pose'}
    np.testing.assert_allclose(ps[0].parameters()['cup_pose'][:3], [0.6, 0.1, 0.75], atol=1e-9)
    task = learn_task(demos, n_basis=10, segmentation='ground_truth',
                      object_topics=['/lfd/cup/pose', '/lfd/object/pose'])
    assert task.skills[0].parameter_frames == ('cup', 'cup_goal', 'object', 'goal')
    assert task.skills[0].frame == 'object' and task.skills[2].frame == 'goal'
    assert task.skills[0].demo_parameters.shape == (4, 12)


def test_generalizes_with_perceived_parameters_only() -> None:
    from lfd_ros.core.skills.generalize import plan_cartesian, skill_goal
    demos = [replace(d, parameters={}) for d in grid_demos(9)]
    task = learn_task(demos, n_basis=20)
    new = demo((0.52, -0.13), 0.1, (0.48, 0.22), seed=99)
    truth = compose(np.array(new.parameters['object_pose']), GRASP_REL)
    np.testing.assert_allclose(skill_goal(task.skills[0], new.parameters), truth, atol=1e-3)
    tr = plan_cartesian(task.skills[0], start=new.features[0, :7], parameters=new.parameters)
    assert np.linalg.norm(tr.position[-1] - truth[:3]) < 0.01


def test_segment_labels_from_signals() -> None:
    n = 100
    obj = np.zeros((n, 3))
    closed = np.zeros(n, dtype=bool)
    assert segment_label(closed, obj, 0, n, grasp=150, release=300) == 'reach'
    assert segment_label(closed, obj, 0, n, grasp=10, release=40) == 'retreat'
    closed[50:] = True
    assert segment_label(closed, obj, 0, n, grasp=50, release=300) == 'grasp'
    assert segment_label(~closed, obj, 0, n, grasp=0, release=50) == 'release'
    held = np.ones(n, dtype=bool)
    assert segment_label(held, obj, 0, n, grasp=0, release=n) == 'hold'
    up = np.column_stack([np.zeros(n), np.zeros(n), np.linspace(0, 0.1, n)])
    assert segment_label(held, up, 0, n, grasp=0, release=n) == 'lift'
    assert segment_label(held, up[::-1], 0, n, grasp=0, release=n) == 'place'
    side = np.column_stack([np.linspace(0, 0.2, n), np.zeros(n), np.linspace(0, 0.05, n)])
    assert segment_label(held, side, 0, n, grasp=0, release=n) == 'transport'


def test_the_selection_names_the_hand_and_is_stored() -> None:
    assert feature_hand(['wrench/left_hand/force_z', 'left_hand/position_x',
                         'joint/R_ELBOW_P/position', 'right_hand/gripper_opening',
                         'left_hand/gripper_opening']) == 'left'
    assert feature_hand(['joint/R_ELBOW_P/position']) is None
    demos = grid_demos(3)
    sel = ['right_hand/position_z', 'right_hand/gripper_opening', 'object/position_z']
    task = learn_task(demos, n_basis=10, features=sel)
    assert task.features == tuple(sel) and task.hand == 'right'
    assert all(t.shape == (d.n_samples, 3) for t, d in zip(task.templates, demos, strict=False))
    with pytest.raises(Exception, match='none of the selected features'):
        learn_task(demos, features=['nope/x'])


def test_a_demonstration_whose_object_fell_after_the_release_is_left_out() -> None:
    """The object dropped 8 cm after the gripper let it go (it fell over): that demonstration is
    left out of learning with a warning naming its bag; the others are learned. Left with fewer
    than two, learning is refused."""
    from lfd_ros.core.skills.task_parameters import settled
    demos = grid_demos(5)
    d = demos[2]
    [p] = perceive([d])
    k = p.primary_track.release_index
    x = d.features.copy()
    z = d.index('object/position_z')
    fall = np.clip((np.arange(d.n_samples) - k - 5) / 20.0, 0.0, 1.0) * 0.08
    x[:, z] -= fall
    fell = replace(d.with_features(x), source='/bags/t/demo_fell')
    demos[2] = fell
    tracks = [q.primary_track for q in perceive(demos)]
    assert tracks[2].drift == pytest.approx(0.08, abs=0.01)
    assert all(t.drift < 0.015 for j, t in enumerate(tracks) if j != 2)
    task = learn_task(demos)
    assert any('/bags/t/demo_fell' in w and 'left out' in w for w in task.warnings)
    assert all(s.demo_weights.shape[0] == 4 for s in task.skills)
    with pytest.raises(TaskParameterError, match='only 1 of 2 demonstrations'):
        settled(perceive([fell, demos[0]]))
