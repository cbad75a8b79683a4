"""Sensory filtering of changepoints: event extraction, move, add, confirm, merge."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.errors import SegmentationError
from lfd_ros.core.sensory import SensoryEvent, SensoryFilter, contact_events, gripper_events


def test_gripper_and_contact_events() -> None:
    g = np.r_[np.zeros(50), np.ones(100), np.nan, np.zeros(49)]      # closure steps
    assert gripper_events(g, closed_above=True) == [
        SensoryEvent(50, 'gripper_close'), SensoryEvent(50, 'gripper_closed'),
        SensoryEvent(150, 'gripper_open'), SensoryEvent(151, 'gripper_opened')]
    # closure 0.125 (still open within the hysteresis), 0.375, 0.625, 0.875, 1.0
    opening = np.r_[np.full(20, 0.08), [0.07, 0.05, 0.03, 0.01], np.zeros(20)]
    ev = gripper_events(opening)
    # refined: closing starts after the last open sample (20), is closed at 24
    assert ev == [SensoryEvent(20, 'gripper_close'), SensoryEvent(24, 'gripper_closed')]
    noisy = opening + np.random.default_rng(1).normal(0, 0.002, len(opening))
    assert [e.kind for e in gripper_events(noisy)] == ['gripper_close', 'gripper_closed']
    assert gripper_events(np.full(10, 0.05)) == []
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
    events.append(SensoryEvent(420, 'contact_release'))      # moves only: 420 is not added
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
