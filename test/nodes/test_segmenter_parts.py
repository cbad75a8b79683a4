"""The segmenter's live stream beside its node (no graph): the time-base thinning of serialized
samples, causal changepoints on a known piecewise-constant signal, the SegmentBag limits and
answer."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message

from lfd_msgs.msg import ChangepointEvent, Segment
from lfd_msgs.srv import SegmentBag

from lfd_ros import topics
from lfd_ros.core.bocpd.segmentation import SegmenterConfig
from lfd_ros.core.validation import RequestError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import segmenter_live as live


def _stream(**kwargs: Any) -> tuple[live.LiveStream, list[Any], list[Any]]:
    cps: list[Any] = []
    segs: list[Any] = []
    stream = live.LiveStream(SegmenterConfig(), rate=100.0, features=kwargs.pop('features', ()),
                             hands=['right'], use_filter=False, lag_s=0.3,
                             on_changepoint=lambda *a: cps.append(a),
                             on_segment=lambda *a: segs.append(a), warn=print)
    return stream, cps, segs


def _sample(t: float) -> bytes:
    msg = PoseStamped()
    msg.header.stamp = Time(sec=int(t), nanosec=round((t % 1) * 1e9))
    return serialize_message(msg)


def test_stamps_and_grid() -> None:
    assert live.stamp_s(_sample(12.25)) == pytest.approx(12.25)
    assert live.grid_count(0.0, 0.0, 100.0) == 0
    assert live.grid_count(0.0199, 0.0, 100.0) == 1
    assert live.grid_count(0.02, 0.0, 100.0) == 2
    names = [t for t, _ in live.sensor_topics(['right'], ['right_hand'])]
    assert names[:3] == [topics.JOINT_STATES, topics.IMU, topics.OBJECT_POSE]
    assert topics.gripper_state('right') in names and topics.wrench('right_hand') in names


def test_offer_decodes_only_what_the_time_base_needs() -> None:
    stream, _, _ = _stream()
    stream.extractor = SimpleNamespace(wants=lambda topic: topic == '/a', t0_=None)
    fed: list[float] = []

    def feed(msg: Any) -> None:
        fed.append(round(conv.stamp_to_sec(msg.header.stamp), 4))

    def decode(data: bytes) -> Any:
        return deserialize_message(data, PoseStamped)
    stream.offer(_sample(0.0), '/b', decode, feed)          # not wanted
    stream.offer(_sample(0.0), '/a', decode, feed)          # the first: fed
    stream.extractor.t0_ = 0.0
    for t in (0.002, 0.004, 0.006, 0.008, 0.012, 0.014, 0.022):   # 500 Hz into 100 Hz
        stream.offer(_sample(t), '/a', decode, feed)
    # the last sample before each base instant (0.008, 0.014) and the first at or after it
    assert fed == [0.0, 0.008, 0.012, 0.014, 0.022]


def test_a_step_is_a_changepoint_and_closes_a_segment() -> None:
    stream, cps, segs = _stream(features=('f',))
    stream.extractor = SimpleNamespace(feature_names_=('f',), t0_=1.0)
    rng = np.random.default_rng(3)
    signal = np.concatenate([np.zeros(150), np.full(150, 5.0)]) + 0.05 * rng.normal(size=300)
    for k, v in enumerate(signal):
        stream.process_row(np.array([v]), now_ns=k * 10_000_000)
    assert stream.n_samples == 300
    indices = [det.index for det, *_ in cps]
    assert any(abs(i - 150) <= 3 for i in indices), indices
    det, stamp_ns, latency_ns, feats, source = next(c for c in cps if abs(c[0].index - 150) <= 3)
    assert source == 'detector' and feats == ('f',)
    assert stamp_ns == round((1.0 + det.index / 100.0) * 1e9)
    assert latency_ns == det.delay * 10_000_000           # rows were computed 10 ms apart
    start, _end, _start_ns, _end_ns, label, _model = next(s for s in segs if s[1] == det.index)
    assert (start, label) == (0, 'segment_0')


def test_segment_bag_limits_and_answer() -> None:
    with pytest.raises(RequestError, match='bag_path is empty'):
        live.check_segment_bag(SegmentBag.Request())
    live.check_segment_bag(SegmentBag.Request(bag_path='bags/demo_001'))
    result = SimpleNamespace(changepoints=[100, 250], n_samples=400, features=('a', 'b'),
                             segments=[SimpleNamespace(start=0, end=100, model='m0'),
                                       SimpleNamespace(start=100, end=400, model='m1')],
                             f1=0.8, covering=None)
    response = conv.segment_bag_response(result, 100.0, SegmentBag.Response, ChangepointEvent,
                                         Segment)
    assert response.success
    assert response.message == '2 changepoint(s) on 400 samples, 2 feature(s)'
    assert [c.sample_index for c in response.changepoints] == [100, 250]
    assert all(c.source == 'offline' for c in response.changepoints)
    assert [(s.start_index, s.end_index, s.label) for s in response.segments] == \
        [(0, 100, 'segment_0'), (100, 400, 'segment_1')]
    assert conv.stamp_to_sec(response.segments[1].end) == 4.0
    assert (response.has_ground_truth, response.f1, response.covering) == \
        (True, pytest.approx(0.8), 0.0)
