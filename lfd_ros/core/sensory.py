"""Filtering changepoints with discrete sensory events (Sec. III-C of the paper).

Events come from the gripper state (:func:`gripper_events`: the gripper starts closing, is
closed, starts opening, is open) and
from the contact force (:func:`contact_events`: its norm rises above an onset threshold or
falls below a release threshold, with hysteresis). :class:`SensoryFilter` then

1. **moves** every changepoint within ``snap`` samples of an event onto that event (nearest);
2. **adds** the events no changepoint explains (``add_unmatched``: a grasp or a release is a
   phase change even when the signal model missed it);
3. **confirms**: with ``require_confirmation``, drops changepoints that no event supports;
4. **merges** changepoints closer than ``min_segment`` samples (an event-anchored one wins,
   else the earlier), and drops those closer than ``min_segment`` to either end.

All indices are sample indices; a changepoint is the first sample of a new segment.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import numpy as np

from lfd_ros.core.errors import SegmentationError

EVENT_KINDS = ('gripper_close', 'gripper_closed', 'gripper_open', 'gripper_opened',
               'contact_onset', 'contact_release')


class SensoryEvent(NamedTuple):
    """A discrete sensory event at sample ``index``; ``kind`` in :data:`EVENT_KINDS`."""

    index: int
    kind: str


def _series(x: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        msg = f'{what} must be a 1-D series, got shape {a.shape}'
        raise SegmentationError(msg)
    return a


def gripper_events(opening: np.ndarray, *, low: float = 0.1, high: float = 0.9,
                   hysteresis: float = 0.05, refine: float = 0.02,
                   closed_above: bool = False) -> list[SensoryEvent]:
    r"""Gripper events from an opening (or closure) series, normalized to its own range.

    With the closure :math:`c \in [0, 1]` (1 closed; the range is that of the 1st-99th
    percentiles; an opening series, the default ``closed_above=False``, is flipped), the gripper
    is *open* below ``low``, *closed* above ``high``, moving in between; it leaves a state only
    past the threshold by ``hysteresis`` (no chatter from sensor noise). Events:
    ``gripper_close`` when it leaves open (starts closing), ``gripper_closed`` when it becomes
    closed, ``gripper_open`` when it leaves closed (starts opening), ``gripper_opened`` when it
    is open again. Each index is then refined to where the movement really starts or ends: back
    to the last sample within ``refine`` of the state it left, forward to the first sample
    within ``refine`` of the state it reached. NaN samples keep the last state; a series that
    never moves gives no event.
    """
    a = _series(opening, 'gripper series')
    fin = a[np.isfinite(a)]
    if fin.size == 0:
        return []
    lo, hi = np.percentile(fin, [1.0, 99.0])       # robust to a few noisy extremes
    if float(hi - lo) <= 1e-9:
        return []
    c = (a - lo) / (hi - lo)
    if not closed_above:
        c = 1.0 - c
    state: str | None = None                    # 'open' | 'closed' | 'moving'
    out = []
    for i, v in enumerate(c):
        if not np.isfinite(v):
            continue
        if state == 'open' and v < low + hysteresis:
            continue
        if state == 'closed' and v > high - hysteresis:
            continue
        new = 'open' if v < low else 'closed' if v > high else 'moving'
        if state is not None and new != state:
            if state == 'open':
                out.append(SensoryEvent(_back(c, i, lambda u: u < refine), 'gripper_close'))
            elif state == 'closed':
                out.append(SensoryEvent(_back(c, i, lambda u: u > 1 - refine), 'gripper_open'))
            if new == 'closed':
                out.append(SensoryEvent(_fwd(c, i, lambda u: u > 1 - refine, high - hysteresis,
                                             above=True), 'gripper_closed'))
            elif new == 'open':
                out.append(SensoryEvent(_fwd(c, i, lambda u: u < refine, low + hysteresis,
                                             above=False), 'gripper_opened'))
        state = new
    return sorted(out)


def _back(c: np.ndarray, i: int, ok: Callable[[float], bool]) -> int:
    """The sample after the last one before ``i`` that satisfies ``ok`` (else ``i``)."""
    for j in range(i - 1, -1, -1):
        if np.isfinite(c[j]) and ok(float(c[j])):
            return j + 1
    return i


def _fwd(c: np.ndarray, i: int, ok: Callable[[float], bool], bound: float, *,
         above: bool) -> int:
    """The first sample from ``i`` that satisfies ``ok``, while the state holds (else ``i``)."""
    for j in range(i, len(c)):
        v = float(c[j])
        if not np.isfinite(v):
            continue
        if ok(v):
            return j
        if (v < bound) if above else (v > bound):
            break
    return i


def contact_events(force: np.ndarray, *, onset: float = 2.0,
                   release: float | None = None) -> list[SensoryEvent]:
    """Contact onset/release from a force series (a norm, or ``(n, 3)`` vectors).

    Onset when the norm rises above ``onset``; release when it falls below ``release``
    (default ``onset / 2``: hysteresis, so noise at the threshold gives no chatter).
    """
    f = np.asarray(force, dtype=float)
    if f.ndim == 2:
        f = np.linalg.norm(f, axis=1)
    f = _series(f, 'force series')
    rel = onset / 2.0 if release is None else release
    if rel > onset:
        msg = f'contact release threshold {rel} is above the onset threshold {onset}'
        raise SegmentationError(msg)
    touching = False
    out = []
    for i, v in enumerate(f):
        if not np.isfinite(v):
            continue
        if not touching and v > onset:
            touching = True
            if i:
                out.append(SensoryEvent(i, 'contact_onset'))
        elif touching and v < rel:
            touching = False
            out.append(SensoryEvent(i, 'contact_release'))
    return out


class SensoryFilter:
    """Confirm, move and merge changepoints with sensory events (see the module docstring).

    Args:
        snap: a changepoint within this many samples of an event moves onto it.
        min_segment: minimum segment length in samples (merging and end trimming).
        add_unmatched: add events that no changepoint explains.
        require_confirmation: keep only changepoints supported by an event.
        kinds: event kinds that move and confirm changepoints (default: all).
        add_kinds: event kinds that add a changepoint when none is near (default: the gripper
            events, which mark phase changes of a manipulation; contact onset and release
            happen within a grasp or a release, so they only move and confirm).
    """

    def __init__(self, *, snap: int = 25, min_segment: int = 20, add_unmatched: bool = True,
                 require_confirmation: bool = False,
                 kinds: Sequence[str] = EVENT_KINDS,
                 add_kinds: Sequence[str] = ('gripper_close', 'gripper_closed', 'gripper_open',
                                             'gripper_opened')) -> None:
        bad = [k for k in (*kinds, *add_kinds) if k not in EVENT_KINDS]
        if bad:
            msg = f'unknown sensory event kinds {bad}; valid: {list(EVENT_KINDS)}'
            raise ValueError(msg)
        if snap < 0 or min_segment < 1:
            msg = f'snap must be >= 0 and min_segment >= 1, got {snap}, {min_segment}'
            raise SegmentationError(msg)
        self.snap = snap
        self.min_segment = min_segment
        self.add_unmatched = add_unmatched
        self.require_confirmation = require_confirmation
        self.kinds = tuple(kinds)
        self.add_kinds = tuple(add_kinds)

    def filter(self, changepoints: Iterable[int], events: Iterable[SensoryEvent],
               n_samples: int) -> list[int]:
        """The filtered, sorted changepoints."""
        events = list(events)
        ev = sorted({int(e.index) for e in events if e.kind in self.kinds
                     and 0 < e.index < n_samples})
        addable = {int(e.index) for e in events if e.kind in self.add_kinds}
        cps = sorted({int(c) for c in changepoints if 0 < c < n_samples})
        anchored: set[int] = set()
        moved: list[int] = []
        used: set[int] = set()
        for c in cps:                                   # 1. move
            near = [e for e in ev if abs(e - c) <= self.snap]
            if near:
                e = min(near, key=lambda v: (abs(v - c), v))
                moved.append(e)
                anchored.add(e)
                used.add(e)
            elif not self.require_confirmation:        # 3. confirm
                moved.append(c)
        if self.add_unmatched:                          # 2. add
            for e in ev:
                if e not in used and e in addable:
                    moved.append(e)
                    anchored.add(e)
        out: list[int] = []
        for c in sorted(set(moved)):                    # 4. merge
            if c < self.min_segment or n_samples - c < self.min_segment:
                continue
            if out and c - out[-1] < self.min_segment:
                if c in anchored and out[-1] not in anchored:
                    out[-1] = c
                continue
            out.append(c)
        return out
