"""Sensory filtering of changepoints: event extraction, move, add, confirm, merge."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.errors import SegmentationError
from lfd_ros.core.sensory import SensoryEvent, SensoryFilter, contact_events, gripper_events


def test_gripper_and_contact_events() -> None:
    g = np.r_[np.zeros(50), np.ones(100), np.nan, np.zeros(49)]
    assert gripper_events(g) == [SensoryEvent(50, 'gripper_close'), SensoryEvent(151, 'gripper_open')]
    f = np.r_[np.zeros(30), np.full(40, 5.0), np.full(5, 1.5), np.full(25, 0.1)]
    f = f + np.random.default_rng(0).normal(0, 0.05, len(f))
    assert contact_events(f, onset=2.0) == [SensoryEvent(30, 'contact_onset'),
                                            SensoryEvent(75, 'contact_release')]
    with pytest.raises(SegmentationError, match='above the onset'):
        contact_events(f, onset=1.0, release=2.0)


def test_filter_moves_adds_merges() -> None:
    events = [SensoryEvent(100, 'gripper_close'), SensoryEvent(300, 'gripper_open')]
    filt = SensoryFilter(snap=10, min_segment=20)
    # 95 moves onto 100; 104 merges into it; 200 stays; 300 added; 490 too close to the end
    assert filt.filter([95, 104, 200, 490], events, 500) == [100, 200, 300]
    strict = SensoryFilter(snap=10, min_segment=20, require_confirmation=True,
                           add_unmatched=False)
    assert strict.filter([95, 200], events, 500) == [100]


def test_merge_prefers_the_event_anchored_point() -> None:
    events = [SensoryEvent(120, 'contact_onset')]
    filt = SensoryFilter(snap=5, min_segment=30)
    assert filt.filter([100, 121], events, 400) == [120]
    with pytest.raises(ValueError, match='valid'):
        SensoryFilter(kinds=['beep'])
