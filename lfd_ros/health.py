"""Graph health as operators read it (ROS-free): topic rates against their expected rates, and
the levels of ``diagnostic_msgs/DiagnosticStatus`` for nodes, topics and the recorder.

A topic's achieved rate is measured in short windows (:class:`RateCheck`: the monitor subscribes
for about a second every few seconds, so that a publisher that computes a topic only while
someone listens, like sim_bridge, is idle in between) from the publisher's own message sequence
numbers and source stamps of the latest sample at the window's start and end: between two takes
``(s_1, t_1)`` and ``(s_2, t_2)`` the publisher sent ``s_2 - s_1`` messages in ``t_2 - t_1``
seconds, so the rate is

    r = (s_2 - s_1) / (t_2 - t_1)

without handling every message (DDS overwrites the shallow history in between). The sequence
numbers are one publisher's: a topic with several publishers is measured from whichever sent
the latest sample (not a sum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lfd_ros.errors import LfdError

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_OF_STATE = {'ok': OK, 'warn': WARN, 'error': ERROR}


class HealthError(LfdError, ValueError):
    """A malformed health configuration (e.g. a rate topic without its expected rate)."""


def parse_rate_topics(entries: list[str]) -> dict[str, float]:
    """``['/joint_states=500', ...]`` -> ``{'/joint_states': 500.0}`` (empty entries skipped).

    Raises:
        HealthError: an entry is not ``/topic=rate`` with a finite rate > 0.
    """
    out: dict[str, float] = {}
    for entry in entries:
        if not entry:
            continue
        topic, sep, rate = entry.partition('=')
        try:
            hz = float(rate)
        except ValueError:
            hz = math.nan
        if not sep or not topic.startswith('/') or not math.isfinite(hz) or hz <= 0:
            msg = (f'rate topic {entry!r}: expected "/topic=rate" with a rate > 0 Hz, '
                   f'e.g. "/joint_states=500"')
            raise HealthError(msg)
        out[topic] = hz
    return out


#: the names of the levels, as ``lfd_msgs/TopicRate.state`` gives them
STATE_OF_LEVEL = {OK: 'ok', WARN: 'warn', ERROR: 'error', STALE: 'stale'}


@dataclass(frozen=True)
class RateReport:
    """What a :class:`RateCheck` says of its topic at one moment (the /diagnostics and
    /lfd/health entry): ``rate`` the last window's (None: never measured), ``checked_ns`` when
    that window ended (None: never), ``age`` seconds since then (None: never)."""

    topic: str
    expected: float
    rate: float | None
    level: int
    message: str
    checked_ns: int | None
    age: float | None
    publishers: int
    window: float

    @property
    def state(self) -> str:
        return STATE_OF_LEVEL[self.level]


@dataclass
class RateCheck:
    """Duty-cycled rate check of one topic: a short window every ``period`` seconds.

    The caller subscribes when :meth:`due` says so and calls :meth:`open`, then feeds the
    latest ``(publication_sequence_number, source_timestamp_ns)`` sample (or None) to
    :meth:`feed` until it returns True, and unsubscribes; between windows it holds no
    subscription, so the publisher may stop computing the topic. The window starts at the
    first sample taken (discovery of the new subscription takes a moment) and lasts
    :meth:`span` seconds (``window``, at least 3 periods of the expected rate); the rate is the
    module docstring's over the window's first and last samples. No sample within ``grace``
    seconds after the span is a rate of 0. Times are one clock's integer nanoseconds.

    Between windows the last measurement stays (:meth:`report` gives its age); the publisher
    count (:meth:`set_publishers`, from the graph each period) reports a topic whose publisher
    is gone at once.
    """

    topic: str
    expected: float
    window: float = 1.0
    period: float = 10.0
    tolerance: float = 0.1      # below (1 - tolerance) * expected is a warning
    grace: float = 1.0
    rate: float | None = None           # Hz, the last window's; 0.0: no message in it
    checked_ns: int | None = None       # when the last window ended
    publishers: int = 0
    seen: bool = False                  # a publisher was in the graph once
    next_ns: int = 0                    # the next window opens at or after this time
    opened_ns: int | None = None        # the open window's start (None: no window open)
    _first: tuple[int, int, int] | None = None  # (sequence, source stamp, taken at)

    def span(self) -> float:
        """The window's length (s): ``window``, at least 3 periods of the expected rate."""
        return max(self.window, 3.0 / self.expected)

    @property
    def is_open(self) -> bool:
        return self.opened_ns is not None

    def set_publishers(self, count: int, now_ns: int) -> None:
        """The topic's publisher count in the graph now. Without one, the next window opens
        as soon as one appears (not a whole period later)."""
        self.publishers = int(count)
        if count > 0:
            self.seen = True
        elif not self.is_open:
            self.next_ns = min(self.next_ns, now_ns)

    def due(self, now_ns: int) -> bool:
        """A window should open now: none is open, the topic has a publisher and the period
        since the last window has passed."""
        return not self.is_open and self.publishers > 0 and now_ns >= self.next_ns

    def open(self, now_ns: int) -> None:
        """A window opens (the caller has just subscribed)."""
        self.opened_ns = now_ns
        self._first = None
        self.next_ns = now_ns + round(self.period * 1e9)

    def feed(self, sample: tuple[int, int] | None, now_ns: int) -> bool:
        """The latest sample taken now (None: none since the last feed); True when the window
        is over (the caller unsubscribes)."""
        if self.opened_ns is None:
            return True
        span_ns = round(self.span() * 1e9)
        first = self._first
        if first is None:
            if sample is not None:
                self._first = (sample[0], sample[1], now_ns)
                return False
            if now_ns - self.opened_ns >= span_ns + round(self.grace * 1e9):
                self._close(0.0, now_ns)     # a publisher, but nothing came
                return True
            return False
        if now_ns - first[2] < span_ns:
            return False
        if sample is None or sample[0] == first[0]:
            self._close(0.0, now_ns)         # nothing new in the whole window
            return True
        ds, dt = sample[0] - first[0], (sample[1] - first[1]) * 1e-9
        if ds > 0 and dt > 0:
            self._close(ds / dt, now_ns)
        else:   # a restarted publisher (sequence back to 1) or a clock jump: the next window
            self.opened_ns, self._first = None, None
        return True

    def abandon(self) -> None:
        """Close the open window without a measurement (the caller lost its subscription)."""
        self.opened_ns, self._first = None, None

    def _close(self, rate: float, now_ns: int) -> None:
        self.rate, self.checked_ns = rate, now_ns
        self.opened_ns, self._first = None, None

    def report(self, now_ns: int) -> RateReport:
        """The level and a one-line message now: the last measurement with its age."""
        age = None if self.checked_ns is None else max(0.0, (now_ns - self.checked_ns) * 1e-9)
        hz = f'expected {self.expected:g} Hz'
        last = '' if age is None or self.rate is None else \
            f'; last check {self.rate:.1f} Hz, {age:.0f} s ago'
        if self.publishers <= 0:
            level, message = ((ERROR, f'no publisher ({hz}){last}') if self.seen
                              else (STALE, f'no publisher yet ({hz})'))
        elif self.rate is None:
            level, message = STALE, f'not measured yet ({hz})'
        else:
            when = f'checked {age:.0f} s ago'
            if self.rate <= 0.0:
                level, message = ERROR, f'no message in the last check window ({hz}), {when}'
            elif self.rate < (1 - self.tolerance) * self.expected:
                level, message = (WARN, f'{self.rate:.1f} Hz, below the expected '
                                        f'{self.expected:g} Hz, {when}')
            else:
                level, message = OK, f'{self.rate:.1f} Hz ({hz}), {when}'
        return RateReport(topic=self.topic, expected=self.expected, rate=self.rate,
                          level=level, message=message, checked_ns=self.checked_ns, age=age,
                          publishers=self.publishers, window=self.span())


def recorder_level(recording: bool, dropped: int, error: str) -> tuple[int, str]:
    """Level of the recorder's status: an error string is an error, any loss a warning."""
    if error:
        return ERROR, error
    if dropped:
        return WARN, f'{dropped} message(s) lost in the current recording'
    return OK, 'recording, nothing lost' if recording else 'idle'
