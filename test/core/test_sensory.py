"""Sensory filtering of changepoints: event extraction, move, add, confirm, merge."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.errors import SegmentationError
from lfd_ros.core.sensory import (
    SensoryEvent,
    SensoryFilter,
    contact_events,
    continuation,
    gripper_events,
    motion_events,
    pair_pauses,
)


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


def _strokes(*parts: tuple[str, float, np.ndarray | None], rate: float = 100.0,
             tremor: float = 0.0, seed: int = 0) -> np.ndarray:
    """A hand velocity (n, 3): ('rest', s, None) or ('move', s, direction) pieces, each move a
    minimum-jerk bell of peak 0.2 m/s; optional 8 Hz tremor and sensor noise."""
    rows = []
    for kind, dur, direction in parts:
        n = int(round(dur * rate))
        if kind == 'rest':
            rows.append(np.zeros((n, 3)))
        else:
            tau = np.linspace(0.0, 1.0, n)
            bell = 30 * tau**2 * (1 - tau)**2 / 1.875 * 0.2
            d = np.asarray(direction, float)
            rows.append(bell[:, None] * d / np.linalg.norm(d))
    v = np.vstack(rows)
    t = np.arange(len(v)) / rate
    v = v + tremor * np.sin(2 * np.pi * 8.0 * t)[:, None]
    return v + np.random.default_rng(seed).normal(0, 0.003, v.shape)


def test_motion_events_start_stop_and_trim() -> None:
    up, fwd = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    v = _strokes(('rest', 0.5, None), ('move', 1.0, up), ('rest', 1.0, None),
                 ('move', 1.0, fwd), ('rest', 0.5, None), tremor=0.03)
    ev = motion_events(v, 100.0)
    kinds = [e.kind for e in ev]
    # the first start (150 -> 50) and the last stop bound the demonstration: trimmed
    assert kinds == ['motion_stop', 'motion_start'], ev
    stop, start = (e.index for e in ev)
    assert abs(stop - 150) <= 12 and abs(start - 250) <= 12
    full = motion_events(v, 100.0, trim=False)
    assert [e.kind for e in full] == ['motion_start', 'motion_stop', 'motion_start',
                                      'motion_stop']
    assert abs(full[0].index - 50) <= 12 and abs(full[-1].index - 350) <= 12
    # a hand that only trembles does not move
    assert motion_events(_strokes(('rest', 3.0, None), tremor=0.01), 100.0) == []
    with pytest.raises(SegmentationError, match=r'\(n, 3\)'):
        motion_events(np.zeros((10, 2)), 100.0)


def test_pauses_pair_and_continuation_tells_hesitation_from_turn() -> None:
    up, fwd = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    turn = _strokes(('rest', 0.5, None), ('move', 1.0, up), ('rest', 0.3, None),
                    ('move', 1.0, fwd), ('rest', 0.5, None))
    same = _strokes(('rest', 0.5, None), ('move', 1.0, up), ('rest', 0.3, None),
                    ('move', 1.0, up), ('rest', 0.5, None))
    for v, straight in ((turn, False), (same, True)):
        paired = pair_pauses(motion_events(v, 100.0), max_pause=80)
        assert [e.kind for e in paired] == ['motion_pause']
        assert abs(paired[0].index - 165) <= 12
        cos = continuation(v, paired[0].index, 100.0)
        assert (cos > 0.9) == straight, cos
    # a rest in which the gripper acts keeps both of its ends; so does a long one
    ev = motion_events(turn, 100.0)
    grip = SensoryEvent(ev[0].index + 10, 'gripper_close')
    assert [e.kind for e in pair_pauses([*ev, grip], max_pause=80)] == [
        'motion_stop', 'gripper_close', 'motion_start']
    assert [e.kind for e in pair_pauses(ev, max_pause=10)] == ['motion_stop', 'motion_start']


def test_motionless_gripper_gives_no_events() -> None:
    still = 0.0883 + np.random.default_rng(2).normal(0, 1e-6, 300)      # noise, no grasp
    assert gripper_events(still) == []


def test_merged_group_lands_between_a_stop_and_a_start() -> None:
    filt = SensoryFilter(snap=25, min_segment=50, require_confirmation=True,
                         add_kinds=('motion_stop', 'motion_start', 'gripper_close'))
    events = [SensoryEvent(224, 'motion_stop'), SensoryEvent(256, 'motion_start'),
              SensoryEvent(400, 'contact_onset')]
    # the detector's 230 and 398 confirm; 600 has no event and goes; the pair becomes 240
    assert filt.filter([230, 398, 600], events, 1000) == [240, 400]
