"""``segmenter``: online BOCPD/BOCPDMS segmentation of the live sensor stream, and of bags.

Subscribes to the sensor topics, turns the messages into feature rows with the same extraction
as offline (:class:`lfd_ros.core.features.OnlineExtractor`), feeds every row to the online
segmenter (:class:`lfd_ros.core.bocpd.segmentation.OnlineSegmenter`) and publishes

- ``/lfd/changepoints`` (lfd_msgs/ChangepointEvent) for every causal detection, with its delay
  in samples and its detection latency (node clock: when the detecting row was computed minus
  when the changepoint's row was; header stamp: the changepoint sample's time);
- ``/lfd/segments`` (lfd_msgs/Segment) for the segment each detection closes.

The features come from the ``features`` parameter, else from the feature scorer's selection
(``/lfd/feature_selection``, transient local: a new selection restarts the stream), else every
feature of the subscribed topics. Services: ``/lfd/segment_bag`` (lfd_msgs/SegmentBag: offline
MAP segmentation of a bag inside ``bag_roots``, with F1 and covering when it holds phases) and
``/lfd/segmenter/reset`` (std_srvs/Trigger: a new demonstration).

Parameters: ``features`` ([]), ``detector`` ('bocpdms'), ``model`` ('independent', for
'bocpd'), ``preprocess`` ('running' online; the bag service uses 'zscore'), ``diff`` (True),
``lam_s`` (1.5), ``rate`` (100.0 Hz), ``min_delay`` (5), ``hands`` (['right', 'left']),
``wrench_sensors`` (['right_hand', 'left_hand']), ``bag_roots`` (['bags']).
"""

from __future__ import annotations

import sys
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from lfd_msgs.msg import ChangepointEvent, FeatureSelection, GripperState, Segment
from lfd_msgs.srv import SegmentBag
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from lfd_ros import topics
from lfd_ros.nodes.spin import run_node
from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.bocpd.segmentation import (OnlineSegmenter, SegmentationResult,
                                             SegmenterConfig, segment_demonstration)
from lfd_ros.core.features import OnlineExtractor
from lfd_ros.errors import LfdError
from lfd_ros.nodes.conversions import ns_to_stamp, sec_to_stamp, stamp_to_ns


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


def changepoint_msg(det: Detection, stamp_ns: int, latency_ns: int,
                    features: tuple[str, ...]) -> ChangepointEvent:
    msg = ChangepointEvent()
    msg.header.stamp = ns_to_stamp(stamp_ns, Time)
    msg.sample_index = int(det.index)
    msg.probability = float(det.probability)
    msg.map_run_length = int(det.run_length)
    msg.features = list(features)
    msg.model = det.model
    msg.delay_samples = int(det.delay)
    msg.detection_latency = ns_to_stamp(max(latency_ns, 0), Duration)
    return msg


def segment_msg(start: int, end: int, start_ns: int, end_ns: int, label: str,
                model: str) -> Segment:
    msg = Segment()
    msg.start = ns_to_stamp(start_ns, Time)
    msg.end = ns_to_stamp(end_ns, Time)
    msg.start_index = int(start)
    msg.end_index = int(end)
    msg.label = label
    msg.model = model
    return msg


class SegmenterNode(Node):
    def __init__(self) -> None:
        super().__init__('segmenter')
        self.declare_parameter('features', [''])
        self.declare_parameter('detector', 'bocpdms')
        self.declare_parameter('model', 'independent')
        self.declare_parameter('preprocess', 'zscore')
        self.declare_parameter('diff', False)
        self.declare_parameter('diff_positions', True)
        self.declare_parameter('lam_s', 1.5)
        self.declare_parameter('rate', 100.0)
        self.declare_parameter('min_delay', 5)
        self.declare_parameter('hands', ['right', 'left'])
        self.declare_parameter('wrench_sensors', ['right_hand', 'left_hand'])
        self.declare_parameter('bag_roots', ['bags'])
        p = self.get_parameter
        self.rate = float(p('rate').value)
        self.config = SegmenterConfig(
            detector=str(p('detector').value), model=str(p('model').value),
            preprocess=str(p('preprocess').value), diff=bool(p('diff').value),
            diff_positions=bool(p('diff_positions').value),
            lam_s=float(p('lam_s').value), min_delay=int(p('min_delay').value))
        self.param_features = tuple(f for f in p('features').value if f)
        self.selection: tuple[str, ...] = ()
        self.bag_roots = [Path(r).resolve() for r in p('bag_roots').value]
        self.cp_pub = self.create_publisher(ChangepointEvent, topics.CHANGEPOINTS, 10)
        self.seg_pub = self.create_publisher(Segment, topics.SEGMENTS, 10)
        for topic, cls, msgtype in sensor_topics(list(p('hands').value),
                                                 list(p('wrench_sensors').value)):
            self.create_subscription(
                cls, topic, lambda m, t=topic, mt=msgtype: self.sensor_callback(m, t, mt), 200)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(FeatureSelection, topics.FEATURE_SELECTION,
                                 self.selection_callback, latched)
        self.create_service(SegmentBag, topics.SEGMENT_BAG, self.segment_bag_callback)
        self.create_service(Trigger, topics.SEGMENTER_RESET, self.reset_callback)
        self.n_errors = 0
        self.restart()
        self.get_logger().info(
            f'segmenter ready: {self.config.detector}, features '
            f'{list(self.features) or "all of the subscribed topics"}')

    @property
    def features(self) -> tuple[str, ...]:
        return self.param_features or self.selection

    def restart(self) -> None:
        """A new stream: new extractor and segmenter (a new demonstration)."""
        self.extractor = OnlineExtractor(rate=self.rate, feature_names=self.features or None)
        self.online: OnlineSegmenter | None = None
        self.received: deque[int] = deque(maxlen=RECEIVE_HISTORY)   # receive time per row

    # --- callbacks ---------------------------------------------------------------------------
    def selection_callback(self, msg: FeatureSelection) -> None:
        feats = tuple(msg.features)
        if self.param_features or feats == self.selection:
            return
        self.selection = feats
        self.get_logger().info(f'feature selection for task {msg.task!r}: {list(feats)}')
        self.restart()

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

    def process_row(self, row: np.ndarray, now_ns: int) -> None:
        if self.online is None:
            self.online = OnlineSegmenter(self.config, rate=self.rate, n_features=len(row),
                                          feature_names=self.extractor.feature_names_)
        self.received.append(now_ns)
        n = self.online.n_samples_ + 1             # rows so far, this one included
        for det, (start, end) in self.online.update(row):
            back = n - 1 - det.index
            seen_ns = self.received[-1 - back] if back < len(self.received) else now_ns
            t0 = self.extractor.t0_ or 0.0
            change_ns = round((t0 + det.index / self.rate) * 1e9)
            start_ns = round((t0 + start / self.rate) * 1e9)
            feats = self.extractor.feature_names_
            self.cp_pub.publish(changepoint_msg(det, change_ns, now_ns - seen_ns, feats))
            self.seg_pub.publish(segment_msg(start, end, start_ns, change_ns,
                                             f'segment_{start}', det.model))

    def reset_callback(self, request: Trigger.Request,
                       response: Trigger.Response) -> Trigger.Response:
        n = self.online.n_samples_ if self.online is not None else 0
        self.restart()
        response.success = True
        response.message = f'segmenter reset after {n} samples'
        return response

    def segment_bag_callback(self, request: SegmentBag.Request,
                             response: SegmentBag.Response) -> SegmentBag.Response:
        try:
            result = self.segment_bag(request)
        except (LfdError, ValueError, KeyError) as err:
            response.success = False
            response.message = str(err).strip("'\"")
            return response
        response.success = True
        response.message = (f'{len(result.changepoints)} changepoint(s) on '
                            f'{result.n_samples} samples, {len(result.features)} feature(s)')
        rate = self.rate
        for c in result.changepoints:
            ev = ChangepointEvent()
            ev.header.stamp = sec_to_stamp(c / rate, Time)
            ev.sample_index = int(c)
            ev.features = list(result.features)
            ev.probability = 1.0
            response.changepoints.append(ev)
        for i, s in enumerate(result.segments):
            response.segments.append(segment_msg(s.start, s.end, round(s.start / rate * 1e9),
                                                 round(s.end / rate * 1e9), f'segment_{i}',
                                                 s.model))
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


def main(args: list[str] | None = None) -> None:
    run_node(SegmenterNode, 'segmenter', args)


if __name__ == '__main__':
    main(sys.argv)
