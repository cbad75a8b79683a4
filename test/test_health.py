"""Graph health arithmetic (ROS-free): rate topics, duty-cycled rate checks, recorder levels."""

from __future__ import annotations

import pytest

from lfd_ros import health


def test_parse_rate_topics() -> None:
    assert health.parse_rate_topics(['/joint_states=500', '', '/clock=100.5']) == {
        '/joint_states': 500.0, '/clock': 100.5}
    for bad in ('/joint_states', 'joint_states=500', '/x=0', '/x=-1', '/x=nan', '/x=fast'):
        with pytest.raises(health.HealthError, match='rate topic'):
            health.parse_rate_topics([bad])


S = 1_000_000_000     # ns


def window(check: health.RateCheck, now: int, samples: list[tuple[int, tuple[int, int] | None]]
           ) -> int:
    """Open a window at ``now`` and feed ``(offset_ns, sample)`` until it closes; the close
    time."""
    assert check.due(now)
    check.open(now)
    for offset, sample in samples:
        if check.feed(sample, now + offset):
            assert not check.is_open
            return now + offset
    raise AssertionError('the window did not close')


def test_rate_check_windows_from_sequence_numbers() -> None:
    check = health.RateCheck('/joint_states', expected=500.0, window=1.0, period=10.0)
    assert check.report(0).level == health.STALE                 # no publisher yet
    assert not check.due(0)
    check.set_publishers(1, 0)
    assert check.due(0) and check.report(0).level == health.STALE   # not measured yet
    # the first sample comes 0.2 s after subscribing; 500 messages over the next second
    end = window(check, 0, [(S // 10, None), (S // 5, (10, 5 * S)),
                            (S, (400, 5 * S + 780_000_000)), (S + S // 5, (510, 6 * S))])
    assert end == S + S // 5
    assert check.rate == pytest.approx(500.0) and check.checked_ns == end
    got = check.report(end + 3 * S)                                  # between windows
    assert got.level == health.OK and got.age == pytest.approx(3.0)
    assert '500.0 Hz' in got.message and '3 s ago' in got.message
    assert not check.due(9 * S) and check.due(10 * S)               # every period
    # 300 Hz: below 90 % of 500
    window(check, 10 * S, [(0, (1000, 20 * S)), (S, (1300, 21 * S))])
    level, message = check.report(11 * S).level, check.report(11 * S).message
    assert level == health.WARN and '300.0 Hz' in message
    # nothing new in a whole window: a publisher that stopped sending
    window(check, 20 * S, [(0, (1300, 21 * S)), (S, None)])
    assert check.rate == 0.0 and check.report(21 * S).level == health.ERROR
    # a publisher, but no sample at all within the span and the grace
    end = window(check, 30 * S, [(S, None), (2 * S - 1, None), (2 * S, None)])
    assert end == 32 * S and check.report(end).level == health.ERROR
    # a restarted publisher (sequence back to 1) measures nothing; the next window does
    window(check, 40 * S, [(0, (900, 40 * S)), (S, (5, 41 * S))])
    assert check.checked_ns == end and check.rate == 0.0
    window(check, 50 * S, [(0, (5, 50 * S)), (S, (505, 51 * S))])
    assert check.rate == pytest.approx(500.0)
    # an abandoned window (its subscription lost) keeps the last measurement
    check.open(60 * S)
    check.abandon()
    assert not check.is_open and check.checked_ns == 51 * S and check.rate == pytest.approx(500.0)


def test_rate_check_reports_a_gone_publisher_at_once() -> None:
    check = health.RateCheck('/clock', expected=100.0)
    check.set_publishers(1, 0)
    window(check, 0, [(0, (1, 0)), (S, (101, S))])
    check.set_publishers(0, 2 * S)
    got = check.report(2 * S)
    assert got.level == health.ERROR and 'no publisher' in got.message
    assert 'last check 100.0 Hz' in got.message and got.state == 'error'
    # without a publisher the next window waits for none: it opens as soon as one is back
    check.set_publishers(1, 3 * S)
    assert check.due(3 * S)


def test_rate_check_window_spans_three_periods_of_a_slow_topic() -> None:
    assert health.RateCheck('/slow', expected=1.0, window=1.0).span() == 3.0
    assert health.RateCheck('/fast', expected=500.0, window=0.5).span() == 0.5


def test_recorder_level() -> None:
    assert health.recorder_level(False, 0, '')[0] == health.OK
    assert health.recorder_level(True, 2, '')[0] == health.WARN
    assert health.recorder_level(True, 0, 'disk full')[0] == health.ERROR
