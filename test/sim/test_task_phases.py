"""observed_phase: named skills give their phase; unlabeled ones get it from gripper and lift."""

from lfd_ros.sim.task import observed_phase


def test_named_and_unlabeled_skills() -> None:
    assert observed_phase('03_lift', gripper_closed=False, lift=0.0) == 'lift'
    assert observed_phase('01_pre_grasp', gripper_closed=True, lift=0.2) == 'pre_grasp'
    assert observed_phase('04_segment_4', gripper_closed=False, lift=0.2) == 'approach'
    assert observed_phase('04_segment_4', gripper_closed=True, lift=0.01) == 'lift'
    assert observed_phase('04_segment_4', gripper_closed=True, lift=0.08) == 'transport'
    assert observed_phase('segment_4', gripper_closed=True, lift=0.08,
                          lift_threshold=0.1) == 'lift'
