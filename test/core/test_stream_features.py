"""lfd_ros.core.stream_features: which features a selection may name on the robot in use."""

from __future__ import annotations

from lfd_ros.core.stream_features import (
    absent_features,
    absent_warning,
    is_task_space,
    samples_robot,
    selection_candidates,
)

# the features of the two robots' streams that matter here (names as the extractor makes them)
DEFAULT_ROBOT = ('joint/R_GRIPPER/position', 'joint/R_SHOULDER_P/velocity', 'imu/orientation_w',
                 'right_hand/gripper_opening', 'right_hand/position_z', 'object/position_z',
                 'wrench/right_hand/force_z')
JVRC1 = ('joint/R_UTHUMB/position', 'joint/R_SHOULDER_P/velocity', 'imu/orientation_w',
         'right_hand/gripper_opening', 'right_hand/position_z', 'object/position_z',
         'wrench/right_hand/force_z', 'right_hand/linear_velocity_x')


def test_task_space_features_are_named_by_hand_and_object() -> None:
    assert [n for n in JVRC1 if is_task_space(n)] == [
        'right_hand/gripper_opening', 'right_hand/position_z', 'object/position_z',
        'wrench/right_hand/force_z', 'right_hand/linear_velocity_x']
    assert not is_task_space('joint/R_ELBOW_P/effort') and not is_task_space('imu/x')


def test_candidates_of_another_robot_are_its_streamed_task_space_features() -> None:
    other = selection_candidates(JVRC1, same_robot=False)
    # the shoulder joint has the same name on both robots, but not the same arm
    assert 'joint/R_SHOULDER_P/velocity' not in other and 'imu/orientation_w' not in other
    assert other == tuple(n for n in JVRC1 if is_task_space(n))
    assert selection_candidates(JVRC1, same_robot=True) == JVRC1
    assert selection_candidates((), same_robot=False) == ()


def test_absent_features_and_the_warning_line() -> None:
    selection = ('joint/R_GRIPPER/position', 'right_hand/gripper_opening',
                 'joint/R_GRIPPER/velocity')
    assert absent_features(selection, JVRC1) == ('joint/R_GRIPPER/position',
                                                 'joint/R_GRIPPER/velocity')
    line = absent_warning(selection, JVRC1, 'the live selection')
    assert line.startswith('WARNING: the live selection names 2 of its 3 feature(s)')
    assert 'joint/R_GRIPPER/position, joint/R_GRIPPER/velocity' in line
    assert 'gripper_opening' not in line
    assert absent_warning(selection[1:2], JVRC1, 'x') == ''
    assert absent_warning(DEFAULT_ROBOT[3:], JVRC1, 'x') == ''


def test_the_robot_the_samples_were_recorded_on() -> None:
    assert samples_robot(['default', 'default']) == 'default'
    assert samples_robot(['default', 'jvrc1']) == ''          # mixed: unknown
    assert samples_robot(['', '']) == '' and samples_robot([]) == ''
