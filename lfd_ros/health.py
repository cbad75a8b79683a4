"""Graph health as operators read it (ROS-free): topic rates against their expected rates, and
the levels of ``diagnostic_msgs/DiagnosticStatus`` for nodes, topics and the recorder.

A topic's achieved rate is measured from the publisher's own message sequence numbers and source
stamps of the latest sample, taken once per period from a depth-1 subscription: between two takes
``(s_1, t_1)`` and ``(s_2, t_2)`` the publisher sent ``s_2 - s_1`` messages in ``t_2 - t_1``
seconds, so the rate is

    r = (s_2 - s_1) / (t_2 - t_1)

without handling every message (DDS overwrites the depth-1 history in between).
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


@dataclass
class RateMeter:
    """Achieved publication rate of one topic from sequence numbers (module docstring)."""

    expected: float
    tolerance: float = 0.1      # below (1 - tolerance) * expected is a warning
    _last: tuple[int, int] | None = None
    rate: float | None = None   # Hz, None before two samples
    stale: bool = True          # no new sample in the last period

    def update(self, sample: tuple[int, int] | None) -> None:
        """Feed the latest ``(publication_sequence_number, source_timestamp_ns)`` or None."""
        if sample is None or sample == self._last:
            self.stale = True
            if sample is not None:
                self.rate = 0.0     # a publisher once, silent for a whole period now
            return
        self.stale = False
        if self._last is not None:
            ds, dt = sample[0] - self._last[0], (sample[1] - self._last[1]) * 1e-9
            # a restarted publisher (sequence back to 1) or a clock jump: wait for the next
            self.rate = ds / dt if ds > 0 and dt > 0 else self.rate
        self._last = sample

    def level(self) -> tuple[int, str]:
        """The diagnostic level and a one-line message for the latest rate."""
        if self.rate is None:
            return STALE, f'no message yet (expected {self.expected:g} Hz)'
        if self.stale:
            return ERROR, f'no message in the last period (expected {self.expected:g} Hz)'
        if self.rate < (1 - self.tolerance) * self.expected:
            return WARN, f'{self.rate:.1f} Hz, below the expected {self.expected:g} Hz'
        return OK, f'{self.rate:.1f} Hz (expected {self.expected:g} Hz)'


def recorder_level(recording: bool, dropped: int, error: str) -> tuple[int, str]:
    """Level of the recorder's status: an error string is an error, any loss a warning."""
    if error:
        return ERROR, error
    if dropped:
        return WARN, f'{dropped} message(s) lost in the current recording'
    return OK, 'recording, nothing lost' if recording else 'idle'
