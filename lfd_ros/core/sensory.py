"""Filtering changepoints with discrete sensory events (Sec. III-C of the paper).

Events come from the gripper state (:func:`gripper_events`: the gripper starts closing, is
closed, starts opening, is open), from the contact force (:func:`contact_events`: its norm
rises above an onset threshold or falls below a release threshold, with hysteresis) and from
the end effector's own motion (:func:`motion_events`: it starts or stops moving; a hand at rest
between two movements is where a teleoperator ends one sub-task and begins the next).
:class:`SensoryFilter` then

1. **moves** every changepoint within ``snap`` samples of an event onto that event (nearest);
2. **adds** the events no changepoint explains (``add_unmatched``: a grasp or a release is a
   phase change even when the signal model missed it);
3. **confirms**: with ``require_confirmation``, drops changepoints that no event supports;
4. **merges** changepoints less than ``min_segment`` samples after the first of their group
   into one (groups taken left to right): the mean of its events of the ``add_kinds`` (the
   events that mark phase changes), else of its other event-anchored ones, else the earliest;
   and drops those closer than ``min_segment`` to either end or to the previous one.

All indices are sample indices; a changepoint is the first sample of a new segment.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import numpy as np

from lfd_ros.core.errors import ChoiceError, SegmentationError

EVENT_KINDS = ('gripper_close', 'gripper_closed', 'gripper_open', 'gripper_opened',
               'contact_onset', 'contact_release', 'motion_stop', 'motion_start', 'motion_pause')


class SensoryEvent(NamedTuple):
    """A discrete sensory event at sample ``index``; ``kind`` in :data:`EVENT_KINDS`."""

    index: int  # type: ignore[assignment]  # a field named like tuple.index
    kind: str


def _series(x: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        msg = f'{what} must be a 1-D series, got shape {a.shape}'
        raise SegmentationError(msg)
    return a


def gripper_events(opening: np.ndarray, *, low: float = 0.1, high: float = 0.9,
                   hysteresis: float = 0.05, refine: float = 0.02,
                   closed_above: bool = False, min_range: float = 1e-3,
                   min_snr: float = 20.0) -> list[SensoryEvent]:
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
    never moves (its range below ``min_range``, in the series' units: 1 mm or 1 mrad by
    default, less than any grasp, or below ``min_snr`` times its noise level, from the median
    absolute first difference) gives no event.
    """
    a = _series(opening, 'gripper series')
    fin = a[np.isfinite(a)]
    if fin.size == 0:
        return []
    lo, hi = np.percentile(fin, [1.0, 99.0])       # robust to a few noisy extremes
    if float(hi - lo) <= max(min_range, 1e-12):
        return []
    d = np.diff(fin)
    noise = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / np.sqrt(2.0) if d.size else 0.0
    if float(hi - lo) <= min_snr * noise:          # only sensor noise so far: no grasp yet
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

    Raises:
        SegmentationError: the release threshold is above the onset threshold.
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


def smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over ``width`` samples (edges: the available samples only)."""
    a = np.asarray(x, dtype=float)
    if width <= 1 or a.size == 0:
        return a.copy()
    ok = np.isfinite(a)
    k = np.ones(int(width))
    num = np.convolve(np.where(ok, a, 0.0), k, mode='same')
    den = np.convolve(ok.astype(float), k, mode='same')
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(den > 0, num / np.maximum(den, 1.0), np.nan)


def _movement_events(s: np.ndarray, resting: np.ndarray, hi: float,
                     min_len: int) -> list[SensoryEvent]:
    """The start (the last resting sample before) and the stop (the first resting sample
    after) of each movement of the speed ``s`` above ``hi`` lasting at least ``min_len``
    samples."""
    out: list[SensoryEvent] = []
    n, i = len(s), 0
    while i < n:
        if s[i] <= hi:
            i += 1
            continue
        a = i                                  # back to the last resting sample
        while a > 0 and not resting[a]:
            a -= 1
        c = i                                  # forward to the first resting sample
        while c < n - 1 and not resting[c]:
            c += 1
        if c - a >= min_len:
            if resting[a]:
                out.append(SensoryEvent(int(a), 'motion_start'))
            if resting[c]:
                out.append(SensoryEvent(int(c), 'motion_stop'))
        i = c + 1
    return out


def motion_events(velocity: np.ndarray, rate: float, *, smooth_s: float = 0.2,
                  rest: float = 0.05, moving: float = 0.25, min_peak: float = 0.03,
                  min_move_s: float = 0.2, trim: bool = True) -> list[SensoryEvent]:
    r"""Where an end effector starts and stops moving, from its linear velocity ``(n, 3)``.

    Each velocity component is smoothed by a centred moving average of ``smooth_s`` seconds
    (tremor averages out of a vector, not out of its norm), then
    :math:`s_t = \lVert \bar v_t \rVert`. With :math:`s_{max}` its 95th percentile, the
    effector *moves* while :math:`s_t >` ``moving`` :math:`s_{max}` and *rests* while
    :math:`s_t <` ``rest`` :math:`s_{max}` (hysteresis in between). Each movement of at least
    ``min_move_s`` seconds gives a ``motion_start`` at the last resting sample before it and a
    ``motion_stop`` at the first resting sample after it; a mere slow-down between two
    movements (the speed never rests) gives no event. With ``trim``, the first start and the
    last stop are left out: they bound the demonstration (the lead-in and lead-out at rest
    belong to its first and last phases). An effector whose :math:`s_{max}` is below
    ``min_peak`` (m/s) does not move: no events.

    Raises:
        SegmentationError: the velocity is not an (n, 3) series.
    """
    v = np.asarray(velocity, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        msg = f'velocity must be an (n, 3) series, got shape {v.shape}'
        raise SegmentationError(msg)
    width = max(1, int(round(smooth_s * rate)))
    sv = np.column_stack([smooth(v[:, k], width) for k in range(3)])
    sp = np.linalg.norm(sv, axis=1)
    fin = sp[np.isfinite(sp)]
    if fin.size == 0:
        return []
    peak = float(np.percentile(fin, 95.0))
    if peak < min_peak:
        return []
    lo, hi = rest * peak, moving * peak
    s = np.where(np.isfinite(sp), sp, 0.0)
    resting = s < lo
    out = _movement_events(s, resting, hi, int(round(min_move_s * rate)))
    if trim and out:
        # the first start and the last stop bound the demonstration, not a phase of it
        if out[0].kind == 'motion_start':
            out = out[1:]
        if out and out[-1].kind == 'motion_stop':
            out = out[:-1]
    return sorted(set(out))


def pair_pauses(events: Iterable[SensoryEvent], max_pause: int) -> list[SensoryEvent]:
    """A ``motion_stop`` soon followed by a ``motion_start`` becomes one ``motion_pause``.

    When the effector rests for at most ``max_pause`` samples and nothing else happens
    meanwhile (no gripper or contact event), the rest is one transition between two movements:
    the pair becomes a ``motion_pause`` at its middle. A longer rest, or one in which the
    gripper acts (a grasp, a release), keeps both ends.
    """
    ev = sorted(events)
    out: list[SensoryEvent] = []
    i = 0
    while i < len(ev):
        e = ev[i]
        if (e.kind == 'motion_stop' and i + 1 < len(ev) and ev[i + 1].kind == 'motion_start'
                and ev[i + 1].index - e.index <= max_pause):
            out.append(SensoryEvent((e.index + ev[i + 1].index) // 2, 'motion_pause'))
            i += 2
            continue
        out.append(e)
        i += 1
    return out


def continuation(velocity: np.ndarray, index: int, rate: float, *, smooth_s: float = 0.2,
                 gap_s: float = 0.15, window_s: float = 0.3) -> float:
    r"""How straight a movement goes on through a rest at ``index``: a cosine in [-1, 1].

    :math:`\cos\angle(\bar v^-, \bar v^+)` of the mean smoothed velocities over ``window_s``
    seconds ending ``gap_s`` before ``index`` and starting ``gap_s`` after it (0 when either
    is still). Near 1, the hand paused and carried on along the same path (a hesitation);
    lower, a new movement began.
    """
    v = np.asarray(velocity, dtype=float)
    width = max(1, int(round(smooth_s * rate)))
    gap, win = int(round(gap_s * rate)), max(1, int(round(window_s * rate)))
    a0, b0 = max(0, index - gap - win), min(len(v), index + gap)
    before = v[a0:max(a0, index - gap)]
    after = v[b0:b0 + win]
    if len(before) == 0 or len(after) == 0:
        return 0.0
    sb = np.column_stack([smooth(before[:, k], width) for k in range(3)])
    sa = np.column_stack([smooth(after[:, k], width) for k in range(3)])
    mb, ma = np.nanmean(sb, axis=0), np.nanmean(sa, axis=0)
    nb, na = float(np.linalg.norm(mb)), float(np.linalg.norm(ma))
    if nb < 1e-9 or na < 1e-9 or not np.isfinite(nb * na):
        return 0.0
    return float(mb @ ma / (nb * na))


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

    Raises:
        ChoiceError: an unknown event kind (the message lists the valid ones; a ``ValueError``
            too).
        SegmentationError: ``snap`` < 0 or ``min_segment`` < 1.
    """

    def __init__(self, *, snap: int = 25, min_segment: int = 20, add_unmatched: bool = True,
                 require_confirmation: bool = False,
                 kinds: Sequence[str] = EVENT_KINDS,
                 add_kinds: Sequence[str] = ('gripper_close', 'gripper_closed', 'gripper_open',
                                             'gripper_opened')) -> None:
        bad = [k for k in (*kinds, *add_kinds) if k not in EVENT_KINDS]
        if bad:
            msg = f'unknown sensory event kinds {bad}; valid: {list(EVENT_KINDS)}'
            raise ChoiceError(msg)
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
        for group in self._groups(sorted(set(moved))):  # 4. merge
            pinned = ([c for c in group if c in addable] or
                      [c for c in group if c in anchored])
            c = int(round(float(np.mean(pinned)))) if pinned else group[0]
            if c < self.min_segment or n_samples - c < self.min_segment:
                continue
            if out and c - out[-1] < self.min_segment:
                continue
            out.append(c)
        return out

    def _groups(self, points: list[int]) -> list[list[int]]:
        """Consecutive points within ``min_segment`` of their group's first one."""
        groups: list[list[int]] = []
        for c in points:
            if groups and c - groups[-1][0] < self.min_segment:
                groups[-1].append(c)
            else:
                groups.append([c])
        return groups
