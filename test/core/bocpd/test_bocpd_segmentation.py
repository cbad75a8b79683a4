"""Segmentation pipeline: synthetic stick-grasp demos, online segmenter, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.segmentation import (
    OnlineSegmenter,
    SegmenterConfig,
    segment_demonstration,
    segment_signal,
)
from lfd_ros.sim.synthetic_demos import synthetic_stick_grasp

SEL = ('right_hand/linear_velocity_x', 'right_hand/linear_velocity_y',
       'right_hand/linear_velocity_z', 'right_hand/gripper_opening', 'right_hand/grip_force')


def test_demonstration_segmented_near_its_phases() -> None:
    demo = synthetic_stick_grasp(np.random.default_rng(1))
    res = segment_demonstration(demo, features=SEL)
    assert res.ground_truth == demo.phase_boundaries()
    assert res.f1 is not None and res.f1 >= 0.75
    assert res.covering is not None and res.covering >= 0.6
    assert [s.start for s in res.segments[1:]] == res.changepoints
    assert {s.model for s in res.segments} <= {'ar(1)', 'ar(2)', 'ar(3)'}
    # the sensory events are gripper closing/closed/opening/opened and contact onset/release
    kinds = {e.kind for e in res.events}
    assert {'gripper_close', 'gripper_closed', 'gripper_open', 'gripper_opened'} <= kinds


def test_online_segmenter_no_false_alarm_after_warmup() -> None:
    rng = np.random.default_rng(0)
    x = np.r_[rng.normal(0, 0.002, (200, 3)), rng.normal(0.1, 0.002, (200, 3))] + 0.5
    seg = OnlineSegmenter(SegmenterConfig(detector='bocpd'), n_features=3)
    found = [d for row in x for d, _ in seg.update(row)]
    assert [d.index for d in found if abs(d.index - 200) <= 3] and len(found) == 1
    assert found[0].delay >= 5
    with pytest.raises(InputShapeError, match='expects 3'):
        seg.update(np.zeros(2))


def test_bad_inputs() -> None:
    demo = synthetic_stick_grasp(np.random.default_rng(2))
    with pytest.raises(InputShapeError, match='no feature'):
        segment_demonstration(demo, features=['joint/NOPE/position'])
    with pytest.raises(InputShapeError, match='non-empty'):
        segment_signal(np.zeros((0, 2)))
    with pytest.raises(ValueError, match='valid'):
        SegmenterConfig(detector='hmm')
    with pytest.raises(HyperparameterError, match='valid'):
        SegmenterConfig(detector='bocpd', model='gp')
    x = np.r_[np.zeros((100, 2)), np.ones((100, 2))] + np.random.default_rng(3).normal(0, .1,
                                                                                       (200, 2))
    x[[5, 150]] = np.nan
    cps, _, det = segment_signal(x, config=SegmenterConfig(detector='bocpd', diff=False))
    assert det.n_skipped_ == 2 and len(cps) == 1 and abs(cps[0] - 100) <= 2
