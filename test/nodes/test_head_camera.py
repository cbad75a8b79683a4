"""sim_bridge's head camera over real DDS: Image, CompressedImage and CameraInfo at the configured
rate and size; off by default; the recorder records it when listed; features ignore it."""

from __future__ import annotations

import io
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402
from sensor_msgs.msg import CameraInfo, CompressedImage, Image  # noqa: E402

from lfd_msgs.srv import StartRecording, StopRecording  # noqa: E402

from lfd_ros.client import call as client_call  # noqa: E402
from lfd_ros.core.features import is_feature_topic  # noqa: E402
from lfd_ros.io.bags import bag_info, read_bag  # noqa: E402
from lfd_ros.nodes import conversions as conv  # noqa: E402
from lfd_ros.nodes.head_camera import COMPRESSED, IMAGE, INFO  # noqa: E402


def test_features_ignore_images() -> None:
    for topic, t in ((IMAGE, 'sensor_msgs/msg/Image'),
                     (COMPRESSED, 'sensor_msgs/msg/CompressedImage'),
                     (INFO, 'sensor_msgs/msg/CameraInfo')):
        assert not is_feature_topic(topic, t)
    assert is_feature_topic('/joint_states', 'sensor_msgs/msg/JointState')


def test_head_camera_topics_and_recording(tmp_path: Path) -> None:
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    bags = tmp_path / 'bags'
    bridge = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'rate:=100.0', '-p', 'camera_rate:=10.0',
                          '-p', 'camera_width:=160', '-p', 'camera_height:=120'],
                         tmp_path / 'bridge.log')
    recorder = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.recorder', '--ros-args',
                            '-p', f'bag_root:={bags}',
                            '-p', r'topic_regex:=^/joint_states$|^/lfd/head_camera/'],
                           tmp_path / 'recorder.log')
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node(f'head_camera_test_{os.getpid()}', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: dict[str, list] = {'img': [], 'jpg': [], 'info': []}
    node.create_subscription(Image, IMAGE, lambda m: got['img'].append(m), 10)
    node.create_subscription(CompressedImage, COMPRESSED, lambda m: got['jpg'].append(m), 10)
    node.create_subscription(CameraInfo, INFO, lambda m: got['info'].append(m), 10)
    start = node.create_client(StartRecording, '/lfd/recorder/start')
    stop = node.create_client(StopRecording, '/lfd/recorder/stop')

    def spin() -> None:
        ex.spin_once(timeout_sec=0.02)

    def call(client, req):  # type: ignore[no-untyped-def]
        return client_call(node, client, req, 30, spinner=ex, ready_timeout=60)
    try:
        wait_for(lambda: len(got['img']) >= 12 and len(got['jpg']) >= 5, 120, step=spin,
                 what='camera frames')
        img, info = got['img'][-1], got['info'][-1]
        assert (img.width, img.height, img.encoding, img.step) == (160, 120, 'rgb8', 480)
        rgb = np.frombuffer(bytes(img.data), np.uint8).reshape(120, 160, 3)
        assert rgb.reshape(-1, 3).std(axis=0).max() > 10          # a scene, not a flat frame
        stamps = np.array([conv.stamp_to_sec(m.header.stamp) for m in got['img'][-10:]])
        assert np.median(np.diff(stamps)) == pytest.approx(0.1, abs=0.011)
        from PIL import Image as PILImage
        jpg = PILImage.open(io.BytesIO(bytes(got['jpg'][-1].data)))
        assert jpg.format == 'JPEG' and jpg.size == (160, 120)
        assert (info.width, info.height) == (160, 120)
        assert info.k[2] == 80.0 and info.k[5] == 60.0 and info.k[0] > 0 and info.k[8] == 1.0
        # the recorder records it when its topic list names it
        res = call(start, StartRecording.Request(task='cam'))
        assert res.success, res.message
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            spin()
        res = call(stop, StopRecording.Request())
        assert res.success, res.message
        info_bag = bag_info(res.bag_path)
        assert info_bag.topics[IMAGE][1] >= 10 and info_bag.topics[COMPRESSED][1] >= 10
        assert info_bag.topics['/joint_states'][1] >= 100
        first = next(m for m in read_bag(res.bag_path, topics=[IMAGE]))
        assert (first.data.width, first.data.height) == (160, 120)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        for p in (recorder, bridge):
            p.stop()
    assert 'head camera: 160x120 at 10 Hz' in bridge.output()


def test_head_camera_is_off_by_default(tmp_path: Path) -> None:
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    bridge = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'rate:=100.0'], tmp_path / 'bridge.log')
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node(f'head_camera_off_{os.getpid()}', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    seen: list[object] = []
    node.create_subscription(JointState, '/joint_states', seen.append, 10)
    try:
        wait_for(lambda: len(seen) > 20, 120, step=lambda: ex.spin_once(timeout_sec=0.05),
                 what='/joint_states')
        names = [n for n, _ in node.get_topic_names_and_types()]
        assert not [n for n in names if n.startswith('/lfd/head_camera')], names
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        bridge.stop()
