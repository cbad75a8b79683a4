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
feature of the subscribed topics. Each sensor topic is read from its 100 Hz throttled copy
``<topic>_throttle`` where one is published (``throttled``): a fifth of sim_bridge's writes.

Demonstrations: the recorder's status (``/lfd/recorder/status``, lfd_msgs/RecorderStatus) bounds
them (``follow_recorder``, default true): a recording that starts begins a new stream, one that
stops ends it (what the sensory filter holds becomes final). The sensor topics are subscribed
only while a recording runs; with ``follow_recorder:=false`` they are subscribed always and
the stream runs until a reset. Once the stream's topics are known (the extractor froze them),
the subscriptions it does not use are dropped.

Rates: a timer every ``take_period`` s takes what is queued (raw CDR) on a helper node that no
executor spins, decoded only when the ``rate`` Hz time base needs it
(:class:`lfd_ros.nodes.segmenter_live.LiveStream`). The node's rclpy clock stays on wall time
even with ``use_sim_time`` (the rows' times are the messages' stamps; the clock only times the
detection latencies): no ``/clock`` callback runs.

Services: ``/lfd/segment_bag`` (lfd_msgs/SegmentBag: offline MAP segmentation of a bag inside
``bag_roots``, with F1 and covering when it holds phases) and ``/lfd/segmenter/reset``
(std_srvs/Trigger: a new demonstration).

Parameters: :class:`lfd_ros.nodes.specs.segmenter.SegmenterParams` (table in the README).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from lfd_msgs.msg import ChangepointEvent, FeatureSelection, RecorderStatus, Segment
from lfd_msgs.srv import SegmentBag

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.bocpd.segmentation import SegmenterConfig
from lfd_ros.errors import LfdError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime, throttle
from lfd_ros.nodes import segmenter_live as live
from lfd_ros.nodes.specs.segmenter import SegmenterParams

#: depth of each sensor subscription: 10 s at 500 Hz (a reliable stream holds later samples back
#: while a lost one is repaired, up to seconds: they must all fit meanwhile)
STREAM_DEPTH = 5000


class SegmenterNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('segmenter', **kwargs)
        self.params = p = params.declare(self, SegmenterParams)
        if bool(self.get_parameter('use_sim_time').value):    # wall clock: see the module doc
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.follow_recorder = p.follow_recorder
        self.rate = p.rate
        self.config = SegmenterConfig(
            detector=p.detector, model=p.model, preprocess=p.preprocess, diff=p.diff,
            diff_positions=p.diff_positions, lam_s=p.lam_s, min_delay=p.min_delay)
        self.param_features = tuple(f for f in p.features if f)
        self.selection: tuple[str, ...] = ()
        self.bag_roots = [Path(r).resolve() for r in p.bag_roots]
        self.hands, self.filter_lag_s = list(p.hands), p.filter_lag_s
        self.use_filter = p.sensory_filter and self.config.sensory
        self.cp_pub = self.create_publisher(ChangepointEvent, topics.CHANGEPOINTS, 10)
        self.seg_pub = self.create_publisher(Segment, topics.SEGMENTS, 10)
        self.sensors = [(t, conv.import_message(mt), mt)
                        for t, mt in live.sensor_topics(list(p.hands), list(p.wrench_sensors))]
        self.stream_node = rclpy.create_node(
            f'_{self.get_name()}_streams', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self.streams: dict[str, tuple[Any, Any, str]] = {}   # topic -> (sub, cls, msgtype)
        self.recording, self.recording_id = False, ''
        latched = latched_qos()
        self.create_subscription(FeatureSelection, topics.FEATURE_SELECTION,
                                 self.selection_callback, latched)
        self.create_service(SegmentBag, topics.SEGMENT_BAG, self.segment_bag_callback)
        self.create_service(Trigger, topics.SEGMENTER_RESET, self.reset_callback)
        self.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self.recorder_callback,
                                 10)
        self.n_errors = 0
        # the sweep runs only while a stream is subscribed: idle, the node has no timer (each
        # wake of the executor costs ~1 ms of Python: 50 Hz of them were 5 % of a core)
        self.take_timer = self.create_timer(p.take_period, self.take_callback)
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
        self.live = live.LiveStream(self.config, rate=self.rate, features=self.features,
                               hands=self.hands, use_filter=self.use_filter,
                               lag_s=self.filter_lag_s, on_changepoint=self.publish_changepoint,
                               on_segment=self.publish_segment, warn=self.get_logger().warning)
        if self.streams or (not self.follow_recorder or self.recording):
            self.subscribe_streams()    # a new stream may need topics the last one dropped

    # --- stream subscriptions ----------------------------------------------------------------
    def subscribe_streams(self) -> None:
        """Subscribe the sensor topics not yet subscribed (throttled copies: :mod:`throttle`)."""
        for topic, cls, msgtype in self.sensors:
            if topic not in self.streams:
                name = throttle.source(self, topic, self.params.throttled)
                sub = self.stream_node.create_subscription(cls, name, lambda *_: None,
                                                           STREAM_DEPTH, raw=True)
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
                self.live.offer(taken[0], topic,
                                functools.partial(deserialize_message, message_type=cls),
                                functools.partial(self.sensor_callback, topic=topic,
                                                  msgtype=msgtype))
                if topic not in self.streams:
                    break
        required = self.live.extractor._required
        if required is not None and len(self.streams) > len(required):
            self.unsubscribe_streams(keep=required)     # the stream does not use the others

    # --- callbacks ---------------------------------------------------------------------------
    def selection_callback(self, msg: FeatureSelection) -> None:
        feats = tuple(msg.features)
        if self.param_features or feats == self.selection:
            return
        self.selection = feats
        self.get_logger().info(f'feature selection for task {msg.task!r}: {list(feats)}')
        self.restart()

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
        n = self.live.n_samples
        self.live.flush(self.get_clock().now().nanoseconds)
        self.restart()
        return n

    def sensor_callback(self, msg: Any, topic: str, msgtype: str) -> None:
        now = self.get_clock().now().nanoseconds
        try:
            _, rows = self.live.extractor.update(topic, msgtype, now, msg)
            for row in rows:
                self.live.process_row(row, now)
        except LfdError as err:
            self.n_errors += 1
            if self.n_errors <= 5 or self.n_errors % 1000 == 0:
                self.get_logger().error(f'sample rejected ({self.n_errors} so far): {err}')

    def publish_changepoint(self, det: Detection, stamp_ns: int, latency_ns: int,
                            features: tuple[str, ...], source: str) -> None:
        self.cp_pub.publish(conv.changepoint_event(det, stamp_ns, latency_ns, features,
                                                   ChangepointEvent, Duration, source=source))

    def publish_segment(self, start: int, end: int, start_ns: int, end_ns: int, label: str,
                        model: str) -> None:
        self.seg_pub.publish(conv.segment(start, end, start_ns, end_ns, label, model, Segment))

    def reset_callback(self, request: Trigger.Request,
                       response: Trigger.Response) -> Trigger.Response:
        n = self.end_stream()            # the stream ended: what is pending is final
        response.success = True
        response.message = f'segmenter reset after {n} samples'
        return response

    def segment_bag_callback(self, request: SegmentBag.Request,
                             response: SegmentBag.Response) -> SegmentBag.Response:
        try:
            live.check_segment_bag(request)
            result = live.segment_bag(request, self.bag_roots, rate=self.rate,
                                 features=self.features, config=self.config)
        except Exception as err:  # noqa: BLE001 - every error answered, the node lives
            response = SegmentBag.Response(success=False, message=val.error_message(err))
            if response.message.startswith('internal error'):
                self.get_logger().error(f'segment_bag: {response.message}')
            return response
        return conv.segment_bag_response(result, self.rate, SegmentBag.Response,
                                         ChangepointEvent, Segment)


COMPONENT = runtime.Component(SegmenterNode, 'segmenter')
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
