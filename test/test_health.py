"""Graph health arithmetic (ROS-free): rate topics, rate meters, recorder levels."""

from __future__ import annotations

import pytest

from lfd_ros import health


def test_parse_rate_topics() -> None:
    assert health.parse_rate_topics(['/joint_states=500', '', '/clock=100.5']) == {
        '/joint_states': 500.0, '/clock': 100.5}
    for bad in ('/joint_states', 'joint_states=500', '/x=0', '/x=-1', '/x=nan', '/x=fast'):
        with pytest.raises(health.HealthError, match='rate topic'):
            health.parse_rate_topics([bad])


def test_rate_meter_from_sequence_numbers() -> None:
    meter = health.RateMeter(expected=500.0)
    assert meter.level()[0] == health.STALE            # nothing ever published
    meter.update(None)
    assert meter.level()[0] == health.STALE
    meter.update((10, 1_000_000_000))
    meter.update((510, 2_000_000_000))                 # 500 messages in 1 s
    assert meter.rate == pytest.approx(500.0)
    assert meter.level()[0] == health.OK
    meter.update((810, 3_000_000_000))                 # 300 Hz: below 90 % of 500
    level, message = meter.level()
    assert level == health.WARN and '300.0 Hz' in message
    meter.update((810, 3_000_000_000))                 # nothing new for a whole period
    assert meter.level()[0] == health.ERROR
    meter.update((5, 4_000_000_000))                   # publisher restarted: no negative rate
    assert meter.rate == 0.0
    meter.update((505, 5_000_000_000))
    assert meter.rate == pytest.approx(500.0)


def test_recorder_level() -> None:
    assert health.recorder_level(False, 0, '')[0] == health.OK
    assert health.recorder_level(True, 2, '')[0] == health.WARN
    assert health.recorder_level(True, 0, 'disk full')[0] == health.ERROR
