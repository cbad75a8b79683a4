"""Recording one demonstration to a bag from a live stream of serialized messages (no rclpy).

The recorder node hands every received message (CDR bytes, as rclpy gives them with
``raw=True``) to :meth:`RecordingWriter.put`, which only appends to a queue: the ROS executor never
waits for the disk. A writer thread drains the queue into a :class:`lfd_ros.io.bags.BagWriter`
(MCAP, optional zstd chunk compression) and flushes the pending MCAP chunk at least every
``flush_period`` seconds, so that a killed recorder loses at most that much data
(``lfd bag repair`` then rebuilds the bag's metadata, see :mod:`lfd_ros.io.repair`).

Bag layout: ``<root>/<task>/<task>_<demo_id>_<YYYYmmdd-HHMMSS>/`` with the MCAP file and
``metadata.yaml`` inside; while recording, ``recording.json`` beside them holds the demonstration
metadata so that a bag interrupted by SIGKILL can be repaired with it (removed on a clean close).

Drop counting (:class:`SequenceTracker`): DDS numbers the samples of each writer (publisher)
``1, 2, 3, ...`` and rmw_fastrtps delivers that number with every message
(``publication_sequence_number`` of the message info). A jump from ``s`` to ``s + k + 1`` means
``k`` samples of that publisher never reached us (lost on the wire, or overwritten in a full
subscription queue). Messages published before the first one we received, or after the last one,
are not counted (they are outside the recording). Several publishers on one topic are told apart
heuristically: a message continues the stream whose last number is the largest one below its own;
a number not above any stream's last number starts a new stream. Messages the writer itself could
not keep (the backlog exceeded ``max_backlog`` messages) are counted as dropped too.

Threads: ``put`` appends to a ``collections.deque`` (atomic in CPython, no lock, no wake-up); the
writer thread wakes every ``batch_period`` seconds and writes everything queued. Waking the
writer per message (a ``queue.Queue``) cost a thread switch and a GIL hand-over per message,
which at 8 000 messages/s starved the executor thread.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.io.bags import BagWriter
from lfd_ros.io.errors import BagError, RecordingArgumentError, RecordingError

NAME_RE = re.compile(r'^[A-Za-z0-9_-]+$')
SIDECAR = 'recording.json'
UNSUPPORTED_SEQ = 0  # rclpy reports 0 (or 2**64 - 1) when the RMW has no sequence numbers
_MAX_SEQ = 2**64 - 1


def check_name(value: str, what: str) -> str:
    """Return ``value`` if it is a valid task / demonstration name (``[A-Za-z0-9_-]+``).

    Raises:
        RecordingError: ``value`` is empty or has characters other than letters, digits, '_' and
            '-'.
    """
    if not NAME_RE.match(value or ''):
        msg = f'bad {what} {value!r}: expected letters, digits, "_" or "-" (and not empty)'
        raise RecordingError(msg)
    return value


def next_index(task_dir: Path, task: str) -> int:
    """The next free demonstration index in ``task_dir`` (0 when it is empty)."""
    pattern = re.compile(rf'^{re.escape(task)}_(\d+)_')
    used = [int(m.group(1)) for p in task_dir.glob(f'{task}_*') if (m := pattern.match(p.name))]
    return max(used) + 1 if used else 0


def bag_path_for(root: str | Path, task: str, demo_id: str = '', *,
                 now: datetime | None = None) -> tuple[Path, str]:
    """``(bag directory, demo_id)`` of a new demonstration of ``task`` under ``root``.

    An empty ``demo_id`` takes the next free index of the task (``'000'``, ``'001'``, ...).

    Raises:
        RecordingError: a bad task or demonstration name (:func:`check_name`), or the bag already
            exists.
    """
    check_name(task, 'task name')
    task_dir = Path(root) / task
    if demo_id:
        check_name(demo_id, 'demo_id')
    else:
        demo_id = f'{next_index(task_dir, task):03d}'
    stamp = (now or datetime.now(UTC)).strftime('%Y%m%d-%H%M%S')
    path = task_dir / f'{task}_{demo_id}_{stamp}'
    if path.exists():
        msg = f'bag {path} already exists'
        raise RecordingError(msg)
    return path, demo_id


def check_writable(folder: Path, *, min_free_bytes: int) -> None:
    """Raise :class:`RecordingError` when ``folder`` cannot hold a new recording.

    Raises:
        RecordingError: ``folder`` cannot be created or written, or has less than
            ``min_free_bytes`` free.
    """
    probe_dir = folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        msg = f'cannot create {folder}: {err.strerror or err}'
        raise RecordingError(msg) from None
    probe = probe_dir / f'.write_test_{threading.get_ident()}'
    try:
        probe.write_bytes(b'x')
        probe.unlink()
    except OSError as err:
        msg = f'{folder} is not writable: {err.strerror or err}'
        raise RecordingError(msg) from None
    free = shutil.disk_usage(folder).free
    if free < min_free_bytes:
        msg = (f'not enough free disk space in {folder}: {free / 1e6:.0f} MB free, '
               f'at least {min_free_bytes / 1e6:.0f} MB wanted')
        raise RecordingError(msg)


@dataclass
class _Stream:
    last: int


class SequenceTracker:
    """Count messages lost on one topic from the publishers' sequence numbers (see module doc).

    ``published_`` is what the publishers sent over the recording: for each publisher's
    stream, last - first + 1 of its sequence numbers (messages without numbers count as sent).
    """

    def __init__(self) -> None:
        self.streams_: list[_Stream] = []
        self.dropped_ = 0
        self.unknown_ = 0  # messages without a sequence number
        self.received_ = 0

    @property
    def published_(self) -> int:
        return self.received_ + self.dropped_

    def update(self, seq: int) -> int:
        """Account for one received message with publication sequence number ``seq``.

        Returns the number of messages found missing before it.
        """
        self.received_ += 1
        if seq in (UNSUPPORTED_SEQ, _MAX_SEQ):
            self.unknown_ += 1
            return 0
        best: _Stream | None = None
        for stream in self.streams_:
            if stream.last < seq and (best is None or stream.last > best.last):
                best = stream
        if best is None:
            self.streams_.append(_Stream(seq))
            return 0
        gap = seq - best.last - 1
        best.last = seq
        self.dropped_ += gap
        return gap


def stamp_gaps(stamps: list[int], *, factor: float = 1.5) -> int:
    """Samples missing from a periodic stream, judged from its stamps (ns): each interval
    longer than ``factor`` times the median interval counts ``round(interval / median) - 1``.
    Streams of fewer than 20 samples, or not periodic, count 0."""
    if len(stamps) < 20:
        return 0
    arr = np.sort(np.asarray(stamps, dtype=np.int64))
    dt = np.diff(arr)
    dt = dt[dt > 0]
    if dt.size < 10:
        return 0
    med = float(np.median(dt))
    if np.mean(np.abs(dt - med) < 0.1 * med) < 0.8:
        return 0     # not periodic (events): nothing is "missing"
    big = dt[dt > factor * med]
    return int(np.sum(np.round(big / med) - 1))


def stream_rates(streams: dict[str, list[int]]) -> dict[str, dict[str, float]]:
    """Per topic: ``achieved`` (messages per second over its span) and ``expected`` (1 / the
    median interval, for periodic streams), in Hz."""
    out: dict[str, dict[str, float]] = {}
    for topic, stamps in streams.items():
        if len(stamps) < 2:
            continue
        arr = np.sort(np.asarray(stamps, dtype=np.int64))
        span = (arr[-1] - arr[0]) / 1e9
        dt = np.diff(arr)
        dt = dt[dt > 0]
        rec = {'achieved': round((len(arr) - 1) / span, 3) if span > 0 else 0.0}
        if dt.size >= 10:
            med = float(np.median(dt))
            if np.mean(np.abs(dt - med) < 0.1 * med) >= 0.8:
                rec['expected'] = round(1e9 / med, 3)
        out[topic] = rec
    return out


@dataclass(frozen=True)
class RecordingSummary:
    """What a finished recording holds."""

    path: Path
    counts: dict[str, int]
    duration: float  # seconds between the first and the last message
    dropped: int
    error: str = ''
    lost: dict[str, int] = field(default_factory=dict)       # per topic, every cause
    published: dict[str, int] = field(default_factory=dict)  # per topic, sent by the publishers
    skipped: dict[str, int] = field(default_factory=dict)    # per topic, gaps in the stamps


@dataclass
class _State:
    counts: dict[str, int] = field(default_factory=dict)
    first_ns: int | None = None
    last_ns: int | None = None
    dropped_backlog: int = 0
    backlog_by_topic: dict[str, int] = field(default_factory=dict)
    error: str = ''
    skipped: set[str] = field(default_factory=set)
    stamps: dict[str, list[int]] = field(default_factory=dict)
    gaps: dict[str, int] = field(default_factory=dict)


class RecordingWriter:
    """One recording at a time: a deque in front of a writer thread and a bag.

    ``put`` may be called from any thread (the ROS executor's) and never blocks. Errors of the
    disk (full, unwritable) stop the writing, close the bag with what it has, and show in
    :attr:`error`; they are never raised into the caller of ``put``.

    Raises:
        RecordingArgumentError: ``flush_period`` outside (0, 1] s (a ``ValueError`` too).
    """

    def __init__(self, *, compress: bool = False, flush_period: float = 0.5,
                 batch_period: float = 0.05, max_backlog: int = 250_000,
                 min_free_bytes: int = 50 * 2**20) -> None:
        if flush_period <= 0 or flush_period > 1.0:
            msg = f'flush_period must be in (0, 1] s, got {flush_period}'
            raise RecordingArgumentError(msg)
        self.compress = compress
        self.flush_period = flush_period
        self.min_free_bytes = min_free_bytes
        self.batch_period = min(batch_period, flush_period)
        self.max_backlog = max_backlog
        self._pending: deque[tuple[str, str, int, bytes]] = deque()
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        self._bag: BagWriter | None = None
        self._path: Path | None = None
        self._types: dict[str, str] = {}
        self._trackers: dict[str, SequenceTracker] = {}
        self._metadata: dict[str, Any] = {}
        self._state = _State()
        self._accepting = False

    # -- state ---------------------------------------------------------------------------
    @property
    def recording(self) -> bool:
        return self._accepting

    @property
    def path(self) -> Path | None:
        """The bag being written (None when idle)."""
        return self._path

    @property
    def active(self) -> bool:
        """A bag is open (recording, or stopped writing after an error until ``stop``)."""
        return self._thread is not None

    @property
    def error(self) -> str:
        return self._state.error

    @property
    def message_count(self) -> int:
        return sum(self._state.counts.values())

    @property
    def dropped(self) -> int:
        """Messages lost in transport, publisher history or the queue (all topics)."""
        return (sum(t.dropped_ for t in self._trackers.values())
                + self._state.dropped_backlog)

    @property
    def lost(self) -> dict[str, int]:
        """Per topic: messages lost so far (sequence gaps, the writer's full queue) and, once
        the recording stopped, samples its publisher skipped (gaps in the stamps)."""
        out = {t: tr.dropped_ for t, tr in list(self._trackers.items())}
        for t, n in list(self._state.backlog_by_topic.items()):
            out[t] = out.get(t, 0) + n
        for t, n in list(self._state.gaps.items()):
            out[t] = out.get(t, 0) + n
        return out

    @property
    def published(self) -> dict[str, int]:
        """Per topic: messages its publishers sent during the recording (sequence numbers)."""
        return {t: tr.published_ + self._state.gaps.get(t, 0)
                for t, tr in list(self._trackers.items())}

    @property
    def duration(self) -> float:
        s = self._state
        if s.first_ns is None or s.last_ns is None:
            return 0.0
        return (s.last_ns - s.first_ns) / 1e9

    # -- control -------------------------------------------------------------------------
    def start(self, path: str | Path, *, metadata: dict[str, Any]) -> Path:
        """Open a new bag at ``path`` and start the writer thread.

        Raises:
            RecordingError: a recording is already running, or the bag or its sidecar file cannot
                be created.
        """
        if self._accepting or self._thread is not None:
            msg = f'already recording {self._path}'
            raise RecordingError(msg)
        path = Path(path)
        check_writable(path.parent, min_free_bytes=self.min_free_bytes)
        bag = BagWriter(path, compress=self.compress, metadata=metadata)
        try:
            bag.open()
        except BagError as err:
            raise RecordingError(str(err)) from None
        self._bag, self._path = bag, path
        self._metadata = dict(metadata)
        self._types = {}
        self._trackers = {}
        self._state = _State()
        self._pending.clear()
        self._stop_event.clear()
        try:
            self._write_sidecar()
        except OSError as err:
            bag.close()
            msg = f'cannot write {path / SIDECAR}: {err.strerror or err}'
            raise RecordingError(msg) from None
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._accepting = True
        self._thread.start()
        return path

    @property
    def metadata(self) -> dict[str, Any]:
        """The demonstration metadata of the current recording (a copy)."""
        return dict(self._metadata)

    def set_metadata(self, **items: Any) -> None:
        """Update the demonstration metadata (stored in the bag at ``stop``)."""
        self._metadata.update(items)

    def put(self, topic: str, msgtype: str, timestamp_ns: int, data: bytes,
            seq: int = UNSUPPORTED_SEQ, source_ns: int | None = None) -> bool:
        """Queue one serialized message; ``False`` when it is not recorded (idle, error, full).

        ``source_ns``: the message's own stamp (its header), if it has one; the rates and the
        gaps a publisher left are judged from it (else from ``timestamp_ns``).
        """
        if not self._accepting:
            return False
        tracker = self._trackers.get(topic)
        if tracker is None:
            tracker = self._trackers[topic] = SequenceTracker()
        tracker.update(seq)
        if len(self._pending) >= self.max_backlog:
            self._state.dropped_backlog += 1
            by_topic = self._state.backlog_by_topic
            by_topic[topic] = by_topic.get(topic, 0) + 1
            return False
        self._pending.append((topic, msgtype, timestamp_ns, data))
        stamps = self._state.stamps.get(topic)
        if stamps is None:
            stamps = self._state.stamps[topic] = []
        stamps.append(timestamp_ns if source_ns is None else source_ns)
        return True

    def stop(self, *, timeout: float = 30.0) -> RecordingSummary:
        """Write what is queued, close the bag (metadata.yaml) and return its summary.

        Raises:
            RecordingError: nothing is being recorded.
        """
        if self._thread is None or self._path is None:
            msg = 'not recording'
            raise RecordingError(msg)
        self._accepting = False
        self._stop_event.set()
        self._thread.join(timeout)
        if self._thread.is_alive():
            self._state.error = self._state.error or f'bag writer did not finish in {timeout} s'
        self._thread = None
        path, self._path = self._path, None
        return RecordingSummary(path=path, counts=dict(self._state.counts),
                                   duration=self.duration, dropped=self.dropped,
                                   error=self._state.error, lost=self.lost,
                                   published=self.published, skipped=dict(self._state.gaps))

    # -- writer thread -------------------------------------------------------------------
    def _write_sidecar(self) -> None:
        assert self._path is not None
        tmp = self._path / f'{SIDECAR}.tmp'
        tmp.write_text(json.dumps({'lfd': self._metadata, 'compress': self.compress},
                                  sort_keys=True, default=str))
        tmp.replace(self._path / SIDECAR)

    def _fail(self, err: BaseException) -> None:
        text = getattr(err, 'strerror', None) or str(err)
        self._state.error = f'writing {self._path} failed: {text}'
        self._accepting = False

    def _run(self) -> None:
        bag = self._bag
        assert bag is not None and self._path is not None
        state, pending = self._state, self._pending
        next_flush = time.monotonic() + self.flush_period
        next_space_check = time.monotonic()
        failed = False
        while True:
            stopping = self._stop_event.wait(self.batch_period)
            while pending:
                topic, msgtype, stamp, data = pending.popleft()
                if failed:
                    continue
                if topic in state.skipped:
                    continue
                try:
                    bag.write(topic, msgtype, stamp, data)
                except BagError:  # a type the bag cannot describe: leave the topic out
                    state.skipped.add(topic)
                    continue
                except OSError as err:
                    self._fail(err)
                    failed = True
                    continue
                state.counts[topic] = state.counts.get(topic, 0) + 1
                if state.first_ns is None or stamp < state.first_ns:
                    state.first_ns = stamp
                if state.last_ns is None or stamp > state.last_ns:
                    state.last_ns = stamp
            if stopping:
                break
            now = time.monotonic()
            if now >= next_flush and not failed:
                next_flush = now + self.flush_period
                try:
                    bag.flush()
                    if now >= next_space_check:
                        next_space_check = now + 1.0
                        free = shutil.disk_usage(self._path).free
                        if free < self.min_free_bytes // 2:
                            msg = f'disk almost full ({free / 1e6:.0f} MB free)'
                            raise OSError(28, msg)
                except OSError as err:
                    self._fail(err)
                    failed = True
        self._close(bag)

    def _close(self, bag: BagWriter) -> None:
        state = self._state
        state.gaps = {}
        for topic, stamps in state.stamps.items():
            # the messages lost in transport or the queue leave gaps in the stamps too
            known = (self._trackers[topic].dropped_ if topic in self._trackers else 0) \
                + state.backlog_by_topic.get(topic, 0)
            n = stamp_gaps(stamps) - known
            if n > 0:
                state.gaps[topic] = n
        bag.set_metadata(**self._metadata)
        bag.set_metadata(recording={'dropped': self.dropped, 'counts': dict(state.counts),
                                    'lost': self.lost, 'published': self.published,
                                    'skipped_by_publisher': dict(state.gaps),
                                    'rates': stream_rates(state.stamps),
                                    'error': state.error,
                                    'skipped_topics': sorted(state.skipped)})
        try:
            bag.close()
        except Exception as err:  # noqa: BLE001 - a full disk must not kill the node
            text = getattr(err, 'strerror', None) or str(err)
            state.error = state.error or f'closing {self._path} failed: {text}'
            return
        finally:
            self._bag = None
        if self._path is not None:
            with contextlib.suppress(OSError):
                (self._path / SIDECAR).unlink()
