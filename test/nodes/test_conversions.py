"""The message builders of lfd_ros.nodes.conversions, on the real message classes (no graph)."""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, TimeReference
from synthetic_demos import known_answer_demos

from lfd_msgs.msg import DemoOutcome, DemoPhase, FeatureScore, FeatureSelection, TaskParameters

from lfd_ros.core.selection import score_and_select
from lfd_ros.nodes import conversions as conv

POSE = [0.3, -0.2, 0.81, 0.5, 0.5, -0.5, 0.5]
GOAL = [0.35, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]


def test_pose_stamped_round_trip() -> None:
    stamp = conv.sec_to_stamp(12.25, Time)
    msg = conv.array_to_pose_stamped(np.array(POSE), stamp, PoseStamped)
    assert isinstance(msg, PoseStamped)
    assert msg.header.frame_id == 'world'
    assert conv.stamp_to_ns(msg.header.stamp) == 12_250_000_000
    np.testing.assert_allclose(conv.pose_to_array(msg.pose), POSE)
    other = conv.array_to_pose_stamped(POSE, stamp, PoseStamped, frame_id='base_link')
    assert other.header.frame_id == 'base_link'


def test_task_parameters_hold_both_poses() -> None:
    msg = conv.task_parameters(POSE, GOAL, TaskParameters)
    np.testing.assert_allclose(conv.pose_to_array(msg.object_pose), POSE)
    np.testing.assert_allclose(conv.pose_to_array(msg.goal_pose), GOAL)


def test_demo_phase() -> None:
    stamp = conv.ns_to_stamp(3_000_000_001, Time)
    msg = conv.demo_phase('demo_007', np.int64(2), 'grasp', stamp, DemoPhase)
    assert (msg.demo_id, msg.index, msg.phase) == ('demo_007', 2, 'grasp')
    assert conv.stamp_to_ns(msg.header.stamp) == 3_000_000_001


def test_demo_outcome() -> None:
    params = conv.task_parameters(POSE, GOAL, TaskParameters)
    outcome = {'success': 1, 'message': 'placed', 'max_lift': np.float64(0.07),
               'place_error': 0.012, 'ignored': 'not a field'}
    msg = conv.demo_outcome('demo_001', outcome, params, conv.sec_to_stamp(1.5, Time),
                            DemoOutcome)
    assert msg.success is True
    assert (msg.demo_id, msg.message) == ('demo_001', 'placed')
    assert msg.max_lift == pytest.approx(0.07)
    assert msg.place_error == pytest.approx(0.012)
    np.testing.assert_allclose(conv.pose_to_array(msg.parameters.goal_pose), GOAL)
    assert conv.stamp_to_sec(msg.header.stamp) == 1.5


def test_time_reference() -> None:
    msg = conv.time_reference(5 * conv.NS + 7, 4 * conv.NS, 'engaged', TimeReference)
    assert conv.stamp_to_ns(msg.header.stamp) == 5 * conv.NS + 7
    assert conv.stamp_to_ns(msg.time_ref) == 4 * conv.NS
    assert msg.source == 'engaged'


def test_feature_selection_ranks_every_feature() -> None:
    result = score_and_select(known_answer_demos(3, seed=1))
    stamp = conv.sec_to_stamp(2.0, Time)
    msg = conv.feature_selection(result, 'stick_grasp', stamp, FeatureSelection, FeatureScore)
    s = result.scores
    assert msg.task == 'stick_grasp'
    assert msg.method == result.selection.method
    assert msg.threshold == pytest.approx(result.selection.threshold)
    assert list(msg.features) == list(result.selection.features)
    assert [m.name for m in msg.scores] == [s.feature_names[k] for k in s.ranking()]
    assert {m.name for m in msg.scores if m.selected} == set(result.selection.features)
    best = s.ranking()[0]
    assert msg.scores[0].weighted_score == pytest.approx(float(s.weighted[best]))
    assert msg.scores[0].dtw_distance == pytest.approx(float(s.distance_normalized[best]))
    assert [m.name for m in conv.feature_scores(result, FeatureScore)] == \
        [m.name for m in msg.scores]


def test_images() -> None:
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    stamp = conv.sec_to_stamp(0.5, Time)
    img = conv.rgb_image(rgb, stamp, 'head_camera', Image)
    assert (img.height, img.width, img.step, img.encoding) == (2, 3, 9, 'rgb8')
    assert img.header.frame_id == 'head_camera'
    assert bytes(img.data) == rgb.tobytes()
    jpeg = conv.jpeg_image(b'\xff\xd8\xff', stamp, 'head_camera', CompressedImage)
    assert jpeg.format == 'jpeg'
    assert bytes(jpeg.data) == b'\xff\xd8\xff'
    assert conv.stamp_to_sec(jpeg.header.stamp) == 0.5


def test_camera_info() -> None:
    k = [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
    p = [500.0, 0.0, 320.0, 0.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    info = conv.camera_info(640, 480, k, p, 'head_camera', CameraInfo)
    assert (info.width, info.height, info.distortion_model) == (640, 480, 'plumb_bob')
    np.testing.assert_allclose(info.k, k)
    np.testing.assert_allclose(info.p, p)
    np.testing.assert_allclose(info.d, np.zeros(5))
    np.testing.assert_allclose(info.r, np.eye(3).ravel())
    assert info.header.frame_id == 'head_camera'
