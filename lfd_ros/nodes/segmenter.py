"""``segmenter``: online BOCPD/BOCPDMS segmentation of the live sensor stream, and of bags.

Subscribes to the sensor topics, turns the messages into feature rows with the same extraction
as offline (:class:`lfd_ros.core.features.OnlineExtractor`), feeds every row to the online
segmenter (:class:`lfd_ros.core.bocpd.segmentation.OnlineSegmenter`) and publishes

- ``/lfd/changepoints`` (lfd_msgs/ChangepointEvent) for every causal detection, with its delay
  in samples and its detection latency (node clock: when the detecting row was computed minus
  when the changepoint's row was; header stamp: the changepoint sample's time);
- ``/lfd/changepoints`` again, ``source='sensory'``, for every changepoint the live sensory
  filter (:class:`lfd_ros.core.bocpd.live_filter.OnlineSensoryFilter`: the offline filter
  over the recent gripper, force and hand-velocity samples) makes final, ``filter_lag_s`` late;
- ``/lfd/segments`` (lfd_msgs/Segment) for the segment each final changepoint closes (each
  detection, with ``sensory_filter`` off or no sensory topic in the stream).

The features come from the ``features`` parameter, else from the feature scorer's selection
(``/lfd/feature_selection``, transient local: a new selection restarts the stream), else every
feature of the subscribed topics.

Demonstrations: the recorder's status (``/lfd/recorder/status``, lfd_msgs/RecorderStatus) bounds
them (``follow_recorder``, default true): a recording that starts begins a new stream, one that
stops ends it (what the sensory filter holds becomes final). The sensor topics are subscribed
only while a recording runs; with ``follow_recorder:=false`` they are subscribed always and
the stream runs until a reset. Once the stream's topics are known (the extractor froze them),
the subscriptions it does not use are dropped.

Rates: the stream subscriptions belong to a helper node that no executor spins; a timer every
``take_period`` s takes what is queued (raw CDR). A message is deserialized only when the
``rate`` Hz time base needs it: the last sample before and the first at or after each base
instant (read from the CDR header stamp), which is exactly what the linear interpolation of the
extractor uses, so the rows equal those of every message at the source rate. The rows' times
come from the messages' stamps, so the node's rclpy clock stays on wall time even with
``use_sim_time`` (it only times the detection latencies): no ``/clock`` callback runs.

Services: ``/lfd/segment_bag`` (lfd_msgs/SegmentBag: offline
MAP segmentation of a bag inside ``bag_roots``, with F1 and covering when it holds phases) and
``/lfd/segmenter/reset`` (std_srvs/Trigger: a new demonstration).

Parameters: :class:`lfd_ros.nodes.specs.segmenter.SegmenterParams` (their table is in the
README, generated from it).
"""

from __future__ import annotations

import struct
import sys
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from lfd_msgs.msg import ChangepointEvent, FeatureSelection, GripperState, RecorderStatus, Segment
from lfd_msgs.srv import SegmentBag

from lfd_ros import topics
from lfd_ros.core.bocpd.live_filter import OnlineSensoryFilter, sensory_feature_names
from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.bocpd.segmentation import (
    OnlineSegmenter,
    SegmentationResult,
    SegmenterConfig,
    segment_demonstration,
)
from lfd_ros.core.features import OnlineExtractor
from lfd_ros.errors import LfdError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.specs.segmenter import SegmenterParams

#: depth of each sensor subscription: 10 s of a 500 Hz stream. A reliable stream delivers in
#: order, so a sample lost while this process was starved holds the later ones back until the
#: writer repairs it (up to its heartbeat period, seconds); they must all fit meanwhile
STREAM_DEPTH = 5000
RECEIVE_HISTORY = 100_000


def sensor_topics(hands: list[str], wrenches: list[str]) -> list[tuple[str, Any, str]]:
    """``(topic, message class, msgtype)`` of every sensor topic the segmenter listens to."""
    out: list[tuple[str, Any, str]] = [
        (topics.JOINT_STATES, JointState, 'sensor_msgs/msg/JointState'),
        (topics.IMU, Imu, 'sensor_msgs/msg/Imu'),
        (topics.OBJECT_POSE, PoseStamped, 'geometry_msgs/msg/PoseStamped')]
    for h in hands:
        out += [(topics.hand_pose(h), PoseStamped, 'geometry_msgs/msg/PoseStamped'),
                (topics.hand_twist(h), TwistStamped, 'geometry_msgs/msg/TwistStamped'),
                (topics.gripper_state(h), GripperState, 'lfd_msgs/msg/GripperState')]
    out += [(topics.wrench(w), WrenchStamped, 'geometry_msgs/msg/WrenchStamped')
            for w in wrenches]
    return out


class SegmenterNode(Node):
    def __init__(self) -> None:
        super().__init__('segmenter')
        self.params = p = params.declare(self, SegmenterParams)
        if bool(self.get_parameter('use_sim_time').value):    # wall clock: see the module doc
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.follow_recorder = p.follow_recorder
        take_period = p.take_period
        self.rate = p.rate
        self.config = SegmenterConfig(
            detector=p.detector, model=p.model, preprocess=p.preprocess, diff=p.diff,
            diff_positions=p.diff_positions, lam_s=p.lam_s, min_delay=p.min_delay)
        self.param_features = tuple(f for f in p.features if f)
        self.selection: tuple[str, ...] = ()
        self.bag_roots = [Path(r).resolve() for r in p.bag_roots]
        self.hands = list(p.hands)
        self.use_filter = p.sensory_filter and self.config.sensory
        self.filter_lag_s = p.filter_lag_s
        self.cp_pub = self.create_publisher(ChangepointEvent, topics.CHANGEPOINTS, 10)
        self.seg_pub = self.create_publisher(Segment, topics.SEGMENTS, 10)
        self.sensors = sensor_topics(list(p.hands), list(p.wrench_sensors))
        self.stream_node = rclpy.create_node(
            f'_{self.get_name()}_streams', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self.streams: dict[str, tuple[Any, Any, str]] = {}   # topic -> (sub, cls, msgtype)
        self._held: dict[str, tuple[bytes, float]] = {}     # topic -> last skipped sample
        self._fed_t: dict[str, float] = {}                   # topic -> time of the last fed
        self.recording = False
        self.recording_id = ''
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(FeatureSelection, topics.FEATURE_SELECTION,
                                 self.selection_callback, latched)
        self.create_service(SegmentBag, topics.SEGMENT_BAG, self.segment_bag_callback)
        self.create_service(Trigger, topics.SEGMENTER_RESET, self.reset_callback)
        self.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self.recorder_callback,
                                 10)
        self.n_errors = 0
        # the sweep runs only while a stream is subscribed: idle, the node has no timer (each
        # wake of the executor costs ~1 ms of Python: 50 Hz of them were 5 % of a core)
        self.take_timer = self.create_timer(take_period, self.take_callback)
        self.take_timer.cancel()
        self.restart()
        if not self.follow_recorder:
            self.subscribe_streams()
        self.get_logger().info(
            f'segmenter ready: {self.config.detector}, features '
            f'{list(self.features) or "all of the subscribed topics"}')

    @property
    def features(self) -> tuple[str, ...]:
        return self.param_features or self.selection

    def restart(self) -> None:
        """A new stream: new extractor and segmenter (a new demonstration)."""
        optional = sensory_feature_names(self.hands) if self.use_filter else ()
        self.extractor = OnlineExtractor(rate=self.rate, feature_names=self.features or None,
                                         optional=optional)
        self.online: OnlineSegmenter | None = None
        self.live_filter: OnlineSensoryFilter | None = None
        self.n_detector = 0                       # the detector's columns come first in a row
        self.sensory_cols: list[int] = []
        self.last_final = 0
        self.last_model = ''
        self.received: deque[int] = deque(maxlen=RECEIVE_HISTORY)   # receive time per row
        self._held, self._fed_t = {}, {}
        if self.streams or (not self.follow_recorder or self.recording):
            self.subscribe_streams()    # a new stream may need topics the last one dropped

    # --- stream subscriptions ----------------------------------------------------------------
    def subscribe_streams(self) -> None:
        for topic, cls, msgtype in self.sensors:
            if topic not in self.streams:
                sub = self.stream_node.create_subscription(cls, self.resolve_topic_name(topic),
                                                           lambda *_: None, STREAM_DEPTH,
                                                           raw=True)
                self.streams[topic] = (sub, cls, msgtype)
        if self.streams and self.take_timer.is_canceled():
            self.take_timer.reset()

    def unsubscribe_streams(self, keep: tuple[str, ...] | None = None) -> None:
        for topic in list(self.streams):
            if keep is None or topic not in keep:
                self.stream_node.destroy_subscription(self.streams.pop(topic)[0])
        if not self.streams:
            self.take_timer.cancel()

    def take_callback(self) -> None:
        """Take every queued sensor message; feed the ones the time base needs."""
        for topic, (sub, cls, msgtype) in list(self.streams.items()):
            handle = sub.handle
            while True:
                with handle:
                    taken = handle.take_message(cls, True)
                if taken is None:
                    break
                self.raw_callback(taken[0], topic, cls, msgtype)
                if topic not in self.streams:
                    break
        required = self.extractor._required
        if required is not None and len(self.streams) > len(required):
            self.unsubscribe_streams(keep=required)     # the stream does not use the others

    def _start_stream(self, names: tuple[str, ...]) -> None:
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
                    lag_s=self.filter_lag_s)
            else:
                self.get_logger().warning(
                    f'no gripper, force or hand velocity among {list(names)[:8]}: the live '
                    'sensory filter is off for this stream')

    # --- callbacks ---------------------------------------------------------------------------
    def selection_callback(self, msg: FeatureSelection) -> None:
        feats = tuple(msg.features)
        if self.param_features or feats == self.selection:
            return
        self.selection = feats
        self.get_logger().info(f'feature selection for task {msg.task!r}: {list(feats)}')
        self.restart()

    def raw_callback(self, data: bytes, topic: str, cls: Any, msgtype: str) -> None:
        """One serialized sensor message; deserialized only when the time base needs it."""
        ex = self.extractor
        if not ex.wants(topic):
            return
        if ex.t0_ is None:
            self._fed_t[topic] = _stamp_s(data)
            self.sensor_callback(deserialize_message(data, cls), topic, msgtype)
            return
        t = _stamp_s(data)
        last = self._fed_t.get(topic)
        held = self._held.get(topic)
        base = (held[1] if held is not None else last)
        if base is not None and t > base and \
                _grid_count(t, ex.t0_, self.rate) == _grid_count(base, ex.t0_, self.rate):
            self._held[topic] = (data, t)   # no base instant in (base, t]: not needed yet
            return
        if held is not None:       # the last sample before a base instant
            del self._held[topic]
            self.sensor_callback(deserialize_message(held[0], cls), topic, msgtype)
        self._fed_t[topic] = t
        self.sensor_callback(deserialize_message(data, cls), topic, msgtype)

    def recorder_callback(self, msg: RecorderStatus) -> None:
        """Demonstration boundaries: a recording that starts or stops."""
        if not self.follow_recorder:
            return
        ident = f'{msg.bag_path}|{msg.demo_id}'
        if msg.recording and (not self.recording or ident != self.recording_id):
            if self.recording:
                self.end_stream()
            self.recording, self.recording_id = True, ident
            self.restart()
            self.get_logger().info(f'recording {msg.task}/{msg.demo_id} started: a new stream')
        elif not msg.recording and self.recording:
            self.recording = False
            self.take_callback()
            n = self.end_stream()
            self.unsubscribe_streams()
            self.get_logger().info(f'recording stopped: stream of {n} samples ended')

    def end_stream(self) -> int:
        """The stream ended: what the live filter holds becomes final; a fresh stream."""
        n = self.online.n_samples_ if self.online is not None else 0
        if self.live_filter is not None:
            self.publish_final(self.live_filter.flush(), self.get_clock().now().nanoseconds)
        self.restart()
        return n

    def sensor_callback(self, msg: Any, topic: str, msgtype: str) -> None:
        now = self.get_clock().now().nanoseconds
        try:
            _, rows = self.extractor.update(topic, msgtype, now, msg)
            for row in rows:
                self.process_row(row, now)
        except LfdError as err:
            self.n_errors += 1
            if self.n_errors <= 5 or self.n_errors % 1000 == 0:
                self.get_logger().error(f'sample rejected ({self.n_errors} so far): {err}')

    def _stamp_ns(self, index: int) -> int:
        return round(((self.extractor.t0_ or 0.0) + index / self.rate) * 1e9)

    def _seen_ns(self, index: int, now_ns: int) -> int:
        back = len(self.received) - 1 - (self.online.n_samples_ - 1 - index) \
            if self.online is not None else -1
        return self.received[back] if 0 <= back < len(self.received) else now_ns

    def process_row(self, row: np.ndarray, now_ns: int) -> None:
        if self.online is None:
            self._start_stream(self.extractor.feature_names_)
        assert self.online is not None
        self.received.append(now_ns)
        feats = self.extractor.feature_names_[:self.n_detector]
        found = self.online.update(row[:self.n_detector])
        for det, (start, end) in found:
            change_ns = self._stamp_ns(det.index)
            self.last_model = det.model
            self.cp_pub.publish(conv.changepoint_event(
                det, change_ns, now_ns - self._seen_ns(det.index, now_ns), feats,
                ChangepointEvent, Duration))
            if self.live_filter is None:
                self.seg_pub.publish(conv.segment(start, end, self._stamp_ns(start), change_ns,
                                                  f'segment_{start}', det.model, Segment))
        if self.live_filter is not None:
            final = self.live_filter.update(row[self.sensory_cols], [d.index for d, _ in found])
            self.publish_final(final, now_ns)

    def publish_final(self, final: list[int], now_ns: int) -> None:
        """Changepoints the live sensory filter made final: events and closed segments."""
        if self.online is None:
            return
        n = self.online.n_samples_
        feats = self.extractor.feature_names_[:self.n_detector]
        for c in final:
            det = Detection(index=c, detected_at=n - 1, delay=n - 1 - c, probability=1.0,
                            model=self.last_model, run_length=n - 1 - c)
            change_ns = self._stamp_ns(c)
            self.cp_pub.publish(conv.changepoint_event(
                det, change_ns, now_ns - self._seen_ns(c, now_ns), feats, ChangepointEvent,
                Duration, source='sensory'))
            self.seg_pub.publish(conv.segment(self.last_final, c, self._stamp_ns(self.last_final),
                                              change_ns, f'segment_{self.last_final}',
                                              self.last_model, Segment))
            self.last_final = c

    def reset_callback(self, request: Trigger.Request,
                       response: Trigger.Response) -> Trigger.Response:
        n = self.end_stream()            # the stream ended: what is pending is final
        response.success = True
        response.message = f'segmenter reset after {n} samples'
        return response

    def segment_bag_callback(self, request: SegmentBag.Request,
                             response: SegmentBag.Response) -> SegmentBag.Response:
        from lfd_ros.core import validation as val
        try:
            # the limits of SegmentBag.srv, checked before the bag is read
            val.check_path(request.bag_path, 'bag_path')
            if not request.bag_path:
                raise val.RequestError('bag_path is empty: give a bag')
            val.check_features(list(request.features))
            val.check_text(request.model, 'model', 64)
            result = self.segment_bag(request)
        except Exception as err:  # noqa: BLE001 - every error answered, the node lives
            response = SegmentBag.Response(success=False, message=val.error_message(err))
            if response.message.startswith('internal error'):
                self.get_logger().error(f'segment_bag: {response.message}')
            return response
        response.success = True
        response.message = (f'{len(result.changepoints)} changepoint(s) on '
                            f'{result.n_samples} samples, {len(result.features)} feature(s)')
        rate = self.rate
        for c in result.changepoints:
            response.changepoints.append(conv.offline_changepoint(c, rate, result.features,
                                                                  ChangepointEvent))
        for i, s in enumerate(result.segments):
            response.segments.append(conv.segment(s.start, s.end, round(s.start / rate * 1e9),
                                                  round(s.end / rate * 1e9), f'segment_{i}',
                                                  s.model, Segment))
        response.has_ground_truth = result.f1 is not None
        response.f1 = float(result.f1 or 0.0)
        response.covering = float(result.covering or 0.0)
        return response

    def segment_bag(self, request: SegmentBag.Request) -> SegmentationResult:
        from lfd_ros.io.demos import load_demonstration
        from lfd_ros.io.paths import resolve_in_roots
        path = resolve_in_roots(request.bag_path, self.bag_roots)
        demo = load_demonstration(path, rate=self.rate)
        feats = tuple(request.features) or self.features or None
        cfg = self.config.with_(preprocess='zscore' if request.preprocess else 'raw',
                                diff=bool(request.preprocess) and self.config.diff)
        if request.model:
            cfg = (cfg.with_(detector='bocpdms') if request.model == 'bocpdms'
                   else cfg.with_(detector='bocpd', model=request.model))
        return segment_demonstration(demo, features=feats, config=cfg)


def _stamp_s(data: bytes) -> float:
    """The header stamp (s) of a serialized stamped message (CDR bytes 4..12)."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec + nanosec * 1e-9


def _grid_count(t: float, t0: float, rate: float) -> int:
    """How many base instants ``t0 + k / rate`` (k >= 0) lie at or before ``t``, minus one."""
    return int(np.floor((t - t0) * rate + 1e-9))


def main(args: list[str] | None = None) -> None:
    sys.exit(runtime.run(SegmenterNode, 'segmenter', args))


if __name__ == '__main__':
    main(sys.argv)
