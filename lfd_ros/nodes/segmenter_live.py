"""The segmenter's live stream: serialized sensor samples -> feature rows -> causal changepoints
and the segments they close; and the offline segmentation of a bag (:func:`segment_bag`).
ROS-free (the samples are decoded by a function given).

A sample is decoded only when the ``rate`` Hz time base needs it (:meth:`LiveStream.offer`): the
last sample before and the first at or after each base instant (read from the CDR header stamp),
which is exactly what the linear interpolation of the extractor
(:class:`lfd_ros.core.features.OnlineExtractor`) uses, so the rows equal those of every message
at the source rate. Each row goes to the online segmenter
(:class:`lfd_ros.core.bocpd.segmentation.OnlineSegmenter`); with the live sensory filter
(:class:`lfd_ros.core.bocpd.live_filter.OnlineSensoryFilter`) a detection becomes final
``lag_s`` later, and only final changepoints close segments.
"""

from __future__ import annotations

import struct
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.core.bocpd.live_filter import OnlineSensoryFilter, sensory_feature_names
from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.bocpd.segmentation import (
    OnlineSegmenter,
    SegmentationResult,
    SegmenterConfig,
    segment_demonstration,
)
from lfd_ros.core.features import OnlineExtractor

RECEIVE_HISTORY = 100_000

#: ``on_changepoint(detection, stamp_ns, latency_ns, features, source)``
ChangepointSink = Callable[[Detection, int, int, tuple[str, ...], str], None]
#: ``on_segment(start, end, start_ns, end_ns, label, model)``
SegmentSink = Callable[[int, int, int, int, str, str], None]


def sensor_topics(hands: list[str], wrenches: list[str]) -> list[tuple[str, str]]:
    """``(topic, msgtype)`` of every sensor topic the segmenter listens to."""
    out = [(topics.JOINT_STATES, 'sensor_msgs/msg/JointState'),
           (topics.IMU, 'sensor_msgs/msg/Imu'),
           (topics.OBJECT_POSE, 'geometry_msgs/msg/PoseStamped')]
    for h in hands:
        out += [(topics.hand_pose(h), 'geometry_msgs/msg/PoseStamped'),
                (topics.hand_twist(h), 'geometry_msgs/msg/TwistStamped'),
                (topics.gripper_state(h), 'lfd_msgs/msg/GripperState')]
    out += [(topics.wrench(w), 'geometry_msgs/msg/WrenchStamped') for w in wrenches]
    return out


def stamp_s(data: bytes) -> float:
    """The header stamp (s) of a serialized stamped message (CDR bytes 4..12)."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return float(sec + nanosec * 1e-9)


def grid_count(t: float, t0: float, rate: float) -> int:
    """How many base instants ``t0 + k / rate`` (k >= 0) lie at or before ``t``, minus one."""
    return int(np.floor((t - t0) * rate + 1e-9))


class LiveStream:
    """One demonstration's stream: ``features`` (empty: every feature of the topics) at
    ``rate`` Hz, the sensory filter of ``hands`` when ``use_filter``; detections and segments
    go to ``on_changepoint`` and ``on_segment``, warnings to ``warn``."""

    def __init__(self, config: SegmenterConfig, *, rate: float, features: tuple[str, ...],
                 hands: Sequence[str], use_filter: bool, lag_s: float,
                 on_changepoint: ChangepointSink, on_segment: SegmentSink,
                 warn: Callable[[str], None]) -> None:
        self.config, self.rate, self.features = config, rate, features
        self.hands, self.use_filter, self.lag_s = list(hands), use_filter, lag_s
        self.on_changepoint, self.on_segment, self.warn = on_changepoint, on_segment, warn
        optional = sensory_feature_names(self.hands) if use_filter else ()
        self.extractor = OnlineExtractor(rate=rate, feature_names=features or None,
                                         optional=optional)
        self.online: OnlineSegmenter | None = None
        self.live_filter: OnlineSensoryFilter | None = None
        self.n_detector = 0                       # the detector's columns come first in a row
        self.sensory_cols: list[int] = []
        self.last_final = 0
        self.last_model = ''
        self.received: deque[int] = deque(maxlen=RECEIVE_HISTORY)   # receive time per row
        self._held: dict[str, tuple[bytes, float]] = {}     # topic -> last skipped sample
        self._fed_t: dict[str, float] = {}                   # topic -> time of the last fed

    @property
    def n_samples(self) -> int:
        return self.online.n_samples_ if self.online is not None else 0

    def offer(self, data: bytes, topic: str, decode: Callable[[bytes], Any],
              feed: Callable[[Any], None]) -> None:
        """One serialized sample of ``topic``; ``feed(decode(data))`` only when the time base
        needs it (and the held last sample before a base instant first)."""
        ex = self.extractor
        if not ex.wants(topic):
            return
        if ex.t0_ is None:
            self._fed_t[topic] = stamp_s(data)
            feed(decode(data))
            return
        t = stamp_s(data)
        last = self._fed_t.get(topic)
        held = self._held.get(topic)
        base = (held[1] if held is not None else last)
        if base is not None and t > base and \
                grid_count(t, ex.t0_, self.rate) == grid_count(base, ex.t0_, self.rate):
            self._held[topic] = (data, t)   # no base instant in (base, t]: not needed yet
            return
        if held is not None:       # the last sample before a base instant
            del self._held[topic]
            feed(decode(held[0]))
        self._fed_t[topic] = t
        feed(decode(data))

    def _start(self, names: tuple[str, ...]) -> None:
        """The first row: which columns feed the detector, which the sensory filter."""
        det = names[:len(self.features)] if self.features else names
        self.n_detector = len(det)
        self.online = OnlineSegmenter(self.config, rate=self.rate, n_features=len(det),
                                      feature_names=det)
        if self.use_filter:
            wanted = sensory_feature_names(self.hands)
            self.sensory_cols = [names.index(n) for n in wanted if n in names]
            if self.sensory_cols:
                self.live_filter = OnlineSensoryFilter(
                    self.config, self.rate, [names[i] for i in self.sensory_cols],
                    lag_s=self.lag_s)
            else:
                self.warn(f'no gripper, force or hand velocity among {list(names)[:8]}: the '
                          'live sensory filter is off for this stream')

    def _stamp_ns(self, index: int) -> int:
        return round(((self.extractor.t0_ or 0.0) + index / self.rate) * 1e9)

    def _seen_ns(self, index: int, now_ns: int) -> int:
        back = len(self.received) - 1 - (self.online.n_samples_ - 1 - index) \
            if self.online is not None else -1
        return self.received[back] if 0 <= back < len(self.received) else now_ns

    def process_row(self, row: np.ndarray, now_ns: int) -> None:
        """One feature row, computed at ``now_ns`` (the node's clock)."""
        if self.online is None:
            self._start(self.extractor.feature_names_)
        assert self.online is not None
        self.received.append(now_ns)
        feats = self.extractor.feature_names_[:self.n_detector]
        found = self.online.update(row[:self.n_detector])
        for det, (start, end) in found:
            change_ns = self._stamp_ns(det.index)
            self.last_model = det.model
            self.on_changepoint(det, change_ns, now_ns - self._seen_ns(det.index, now_ns),
                                feats, 'detector')
            if self.live_filter is None:
                self.on_segment(start, end, self._stamp_ns(start), change_ns,
                                f'segment_{start}', det.model)
        if self.live_filter is not None:
            final = self.live_filter.update(row[self.sensory_cols], [d.index for d, _ in found])
            self.finalize(final, now_ns)

    def finalize(self, final: list[int], now_ns: int) -> None:
        """Changepoints the live sensory filter made final: events and closed segments."""
        if self.online is None:
            return
        n = self.online.n_samples_
        feats = self.extractor.feature_names_[:self.n_detector]
        for c in final:
            det = Detection(index=c, detected_at=n - 1, delay=n - 1 - c, probability=1.0,
                            model=self.last_model, run_length=n - 1 - c)
            change_ns = self._stamp_ns(c)
            self.on_changepoint(det, change_ns, now_ns - self._seen_ns(c, now_ns), feats,
                                'sensory')
            self.on_segment(self.last_final, c, self._stamp_ns(self.last_final), change_ns,
                            f'segment_{self.last_final}', self.last_model)
            self.last_final = c

    def flush(self, now_ns: int) -> None:
        """The stream ended: what the live filter holds becomes final."""
        if self.live_filter is not None:
            self.finalize(self.live_filter.flush(), now_ns)


def check_segment_bag(request: Any) -> None:
    """The limits of SegmentBag.srv, checked before the bag is read (RequestError)."""
    val.check_path(request.bag_path, 'bag_path')
    if not request.bag_path:
        raise val.RequestError('bag_path is empty: give a bag')
    val.check_features(list(request.features))
    val.check_text(request.model, 'model', 64)


def segment_bag(request: Any, roots: Sequence[Path], *, rate: float, features: tuple[str, ...],
                config: SegmenterConfig) -> SegmentationResult:
    """The offline (MAP) segmentation of the bag of a SegmentBag ``request`` (inside
    ``roots``): its features (else ``features``, else all), z-scored (and differenced as
    ``config`` says) when it asks for preprocessing, with its model or detector."""
    from lfd_ros.io.demos import load_demonstration
    from lfd_ros.io.paths import resolve_in_roots
    path = resolve_in_roots(request.bag_path, list(roots))
    demo = load_demonstration(path, rate=rate)
    feats = tuple(request.features) or features or None
    cfg = config.with_(preprocess='zscore' if request.preprocess else 'raw',
                       diff=bool(request.preprocess) and config.diff)
    if request.model:
        cfg = (cfg.with_(detector='bocpdms') if request.model == 'bocpdms'
               else cfg.with_(detector='bocpd', model=request.model))
    return segment_demonstration(demo, features=feats, config=cfg)
