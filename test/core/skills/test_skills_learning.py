"""Segments -> skills -> task, generalization to new task parameters (lfd_ros.core.skills)."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_task import GRASP_REL, PLACE_REL, demo, grid_demos

from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills import SkillError
from lfd_ros.core.skills.frames import compose, inverse, relative, yaw_quat
from lfd_ros.core.skills.generalize import plan_cartesian, regress_weights, skill_goal
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.segments import match_segments


def test_frames_round_trip() -> None:
    a = np.concatenate([[0.3, -0.2, 0.5], yaw_quat(0.7)])
    b = np.concatenate([[0.1, 0.2, 0.0], quat.normalize(np.array([0.9, 0.1, -0.2, 0.3]))])
    np.testing.assert_allclose(relative(a, compose(a, b)), b, atol=1e-12)
    np.testing.assert_allclose(compose(a, inverse(a))[:3], 0, atol=1e-12)


def test_match_segments_agrees_on_count_and_carries_changepoints() -> None:
    demos = grid_demos(5)
    feats = [d.features[:, :3] for d in demos]
    truth = [d.phase_boundaries() for d in demos]
    noisy = [list(b) for b in truth]
    noisy[1] = noisy[1] + [noisy[1][-1] + 30]      # a spurious extra changepoint
    noisy[2] = noisy[2][:-1]                        # a missed one
    out = match_segments(feats, noisy)
    assert all(len(b) == 3 for b in out)
    for b, tb in zip(out, truth, strict=False):
        assert np.max(np.abs(np.array(b) - tb)) <= 12, (b, tb)


def test_match_segments_does_not_trust_a_coincidental_count() -> None:
    # one demonstration has an extra cut inside its first segment and misses its last one:
    # as many changepoints as the others, but not the same boundaries (a person's recording
    # cut at arbitrary moments); matched by index, its segments would be paired with the
    # others' wrong ones
    demos = grid_demos(5)
    feats = [d.features[:, :3] for d in demos]
    truth = [d.phase_boundaries() for d in demos]
    noisy = [list(b) for b in truth]
    noisy[3] = [truth[3][0] // 2, *truth[3][:-1]]
    assert len(noisy[3]) == len(truth[3])
    out = match_segments(feats, noisy)
    for b, tb in zip(out, truth, strict=False):
        assert np.max(np.abs(np.array(b) - tb)) <= 12, (b, tb)
    # a demonstration whose changepoints do correspond keeps them exactly
    assert out[0] == truth[0]


def test_gripper_event_lands_in_the_same_skill_despite_a_shifted_cut() -> None:
    # the same coincidence in the learner: the grasp (the gripper closes) must fall between
    # the same two skills in every demonstration, so each skill's gripper at its ends is what
    # every demonstration did there, not a mean of open and closed
    demos = grid_demos(9)
    truth = [d.phase_boundaries() for d in demos]
    cps = [list(b) for b in truth]
    cps[4] = [truth[4][0] // 2, *truth[4][:-1]]
    task = learn_task(demos, n_basis=20, changepoints=cps)
    ends = [(s.name, round(s.gripper_start, 2), round(s.gripper_end, 2)) for s in task.skills]
    for s in task.skills:
        for g in (s.gripper_start, s.gripper_end):
            assert g < 0.05 or g > 0.95, ends


def test_learned_task_frames_and_gripper_channel() -> None:
    task = learn_task(grid_demos(9), n_basis=20, segmentation='ground_truth')
    # named from the signals (the recorded phase 'approach' is a reach), not the phase names
    assert [s.name for s in task.skills] == ['stick_grasp/00_reach', 'stick_grasp/01_lift',
                                             'stick_grasp/02_transport',
                                             'stick_grasp/03_retreat']
    assert {s.segmentation for s in task.skills} == {'ground_truth'}
    frames = [s.frame for s in task.skills]
    assert frames[0] == 'object' and frames[2] == 'goal'
    d0 = grid_demos(1)[0]
    truth = compose(np.array(d0.parameters['object_pose']), GRASP_REL)
    np.testing.assert_allclose(skill_goal(task.skills[0], d0.parameters), truth, atol=1e-4)
    assert task.skills[0].gripper_end < 0.5 < task.skills[1].gripper_start
    assert task.skills[2].gripper_end > 0.5 > task.skills[3].gripper_end


def test_generalizes_to_new_object_and_goal() -> None:
    demos = grid_demos(9)
    task = learn_task(demos, n_basis=20)
    new = demo((0.52, -0.13), 0.1, (0.48, 0.22), seed=99)
    params = new.parameters
    approach = task.skills[0]
    tr = plan_cartesian(approach, start=new.features[0, :7], parameters=params, dt=0.01)
    truth = compose(np.array(params['object_pose']), GRASP_REL)
    np.testing.assert_allclose(skill_goal(approach, params), truth, atol=1e-4)
    assert np.linalg.norm(tr.position[-1] - truth[:3]) < 0.01
    # the generalized path resembles the new (held-out) demonstration
    true_path = new.features[new.phases == 0, :3]
    n = min(len(true_path), len(tr.position))
    mid = np.linspace(0, 1, 20)
    a = np.array([np.interp(mid, np.linspace(0, 1, len(tr.position)), tr.position[:, k])
                  for k in range(3)]).T
    b = np.array([np.interp(mid, np.linspace(0, 1, len(true_path)), true_path[:, k])
                  for k in range(3)]).T
    assert n > 10 and np.max(np.linalg.norm(a - b, axis=1)) < 0.03
    place = task.skills[2]
    truth = compose(np.array(params['goal_pose']), PLACE_REL)
    tr = plan_cartesian(place, parameters=params, dt=0.01)
    assert np.linalg.norm(tr.position[-1] - truth[:3]) < 0.01


def test_lwr_recovers_a_linear_map_and_needs_parameters() -> None:
    rng = np.random.default_rng(3)
    theta = rng.uniform(-1, 1, (9, 2))
    w = (theta @ np.array([[1.0, 2.0], [-0.5, 0.3]]) + 0.2).reshape(9, 1, 2)
    q = np.array([0.1, -0.3])
    pred = regress_weights(w, theta, q, k=9, bandwidth=10.0, ridge=0.0)
    np.testing.assert_allclose(pred[0], q @ np.array([[1.0, 2.0], [-0.5, 0.3]]) + 0.2,
                               atol=1e-9)
    task = learn_task(grid_demos(3), n_basis=10)
    with pytest.raises(SkillError, match='object_pose'):
        skill_goal(task.skills[0], {'goal_pose': [0, 0, 0, 1, 0, 0, 0]})


def test_learn_errors_are_clear() -> None:
    with pytest.raises(SkillError, match='no demonstrations'):
        learn_task([])
    d = demo((0.5, 0.0), 0.0, (0.5, 0.2), seed=1)
    bare = type(d)(name='x', task='t', robot='r', t=d.t, features=d.features,
                   feature_names=d.feature_names, parameters=d.parameters)
    with pytest.raises(SkillError, match='no ground-truth phases'):
        learn_task([bare], segmentation='ground_truth')


def test_segmentation_registry_and_the_segmenter_by_default() -> None:
    demos = grid_demos(3)
    with pytest.raises(ValueError, match='valid'):
        learn_task(demos, segmentation='magic')
    task = learn_task(demos, n_basis=10)                 # default: the segmenter
    assert {s.segmentation for s in task.skills} == {'bocpd'}
    assert len(task.skills) >= 2
    labels = [s.name.split('/')[1].split('_', 1)[1] for s in task.skills]
    assert set(labels) <= {'reach', 'grasp', 'lift', 'transport', 'place', 'release',
                           'retreat', 'hold'}
    assert labels[0] == 'reach' and labels[-1] == 'retreat'
    assert sum(s.duration for s in task.skills) == pytest.approx(
        np.mean([d.duration for d in demos]), rel=0.05)
    alias = learn_task(demos, n_basis=10, segmentation='phases')
    assert {s.segmentation for s in alias.skills} == {'ground_truth'}


def test_phase_names_in_the_bags_never_name_the_skills() -> None:
    from dataclasses import replace
    demos = [replace(d, phase_names=('p_zero', 'p_one', 'p_two', 'p_three'))
             for d in grid_demos(3)]
    for seg in ('bocpd', 'ground_truth'):
        task = learn_task(demos, n_basis=10, segmentation=seg)
        assert not any('p_' in s.name for s in task.skills), [s.name for s in task.skills]


def test_the_selection_names_the_hand_and_recognition_not_the_cut() -> None:
    """The skills are cut on what they reproduce (the hand's position and gripper), whatever
    the selection holds: a selection of signals that say nothing of the phases (here the
    object's orientation, constant while it stands) still gives the reach, the grasp and the
    transport, and the selection is what recognition compares."""
    demos = grid_demos(5)
    plain = learn_task(demos, n_basis=10)
    sel = ['object/orientation_w', 'right_hand/orientation_x']
    task = learn_task(demos, n_basis=10, features=sel)
    assert list(task.features) == sel
    assert [s.name for s in task.skills] == [s.name for s in plain.skills]
    assert [s.frame for s in task.skills] == [s.frame for s in plain.skills]
    assert any(s.gripper_start < 0.5 < s.gripper_end or s.gripper_switch >= 0
               or (s.gripper_start > 0.5) for s in task.skills)
    assert {s.hand for s in task.skills} == {'right'}
