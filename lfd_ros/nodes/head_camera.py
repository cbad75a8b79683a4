"""The head camera of ``sim_bridge`` as ROS topics (off by default: ``camera_rate:=0``).

Parameters of sim_bridge (in its spec, :mod:`lfd_ros.nodes.specs.sim_bridge`):
``camera_rate`` (Hz of simulation time; 0 = off), ``camera_width``, ``camera_height``,
``camera_fovy`` (deg), ``camera_jpeg_quality``.
Publishes, stamped with the simulation time, frame ``head_camera``:

- ``/lfd/head_camera/image_raw``: sensor_msgs/Image, ``rgb8``;
- ``/lfd/head_camera/image_raw/compressed``: sensor_msgs/CompressedImage, ``jpeg``;
- ``/lfd/head_camera/camera_info``: sensor_msgs/CameraInfo (plumb_bob, no distortion).

The frame is rendered by :class:`lfd_ros.sim.camera.HeadCamera` in the simulation loop (the one
thread that touches the world). The recorder does not record these topics by default; name them
in its ``topics`` list or ``topic_regex``. Feature extraction ignores them (no extractor for
image types: :func:`lfd_ros.core.features.is_feature_topic`).
"""

from __future__ import annotations

import io
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from lfd_ros.nodes import conversions as conv
from lfd_ros.sim.camera import HeadCamera

FRAME = 'head_camera'
IMAGE = '/lfd/head_camera/image_raw'
COMPRESSED = '/lfd/head_camera/image_raw/compressed'
INFO = '/lfd/head_camera/camera_info'


class HeadCameraPublisher:
    """Renders and publishes the head camera at ``rate`` Hz of simulation time."""

    def __init__(self, node: Node, world: object, *, rate: float, width: int, height: int,
                 fovy: float, jpeg_quality: int) -> None:
        self.camera = HeadCamera(world.physics, width=width, height=height,  # type: ignore
                                 fovy=fovy)
        self.node = node
        self.period = 1.0 / rate
        self.quality = int(jpeg_quality)
        self.image_pub = node.create_publisher(Image, IMAGE, 5)
        self.compressed_pub = node.create_publisher(CompressedImage, COMPRESSED, 5)
        self.info_pub = node.create_publisher(CameraInfo, INFO, 5)
        k = self.camera.intrinsics()
        self.info = conv.camera_info(k.width, k.height, k.k, k.p, FRAME, CameraInfo)
        self._next = 0.0
        self.frames = 0
        node.get_logger().info(f'head camera: {width}x{height} at {rate:g} Hz on {IMAGE}')

    def tick(self, sim_time: float) -> None:
        """Publish a frame when one is due (call from the simulation loop)."""
        if sim_time < self._next:
            return
        self._next = max(self._next + self.period, sim_time)
        rgb = self.camera.render()
        sec, nanosec = divmod(round(sim_time * 1e9), 1_000_000_000)
        stamp = self.info.header.stamp
        stamp.sec, stamp.nanosec = int(sec), int(nanosec)
        if self.image_pub.get_subscription_count():
            self.image_pub.publish(conv.rgb_image(rgb, stamp, FRAME, Image))
        if self.compressed_pub.get_subscription_count():
            from PIL import Image as PILImage
            buf = io.BytesIO()
            PILImage.fromarray(rgb).save(buf, format='JPEG', quality=self.quality)
            self.compressed_pub.publish(conv.jpeg_image(buf.getvalue(), stamp, FRAME,
                                                        CompressedImage))
        self.info_pub.publish(self.info)
        self.frames += 1


def from_parameters(node: Node, world: object, params: Any) -> HeadCameraPublisher | None:
    """The publisher of sim_bridge's ``camera_*`` parameters (validated by its spec,
    :class:`lfd_ros.nodes.specs.sim_bridge.SimBridgeParams`), or None when off."""
    if params.camera_rate == 0:
        return None
    return HeadCameraPublisher(node, world, rate=params.camera_rate, width=params.camera_width,
                               height=params.camera_height, fovy=params.camera_fovy,
                               jpeg_quality=params.camera_jpeg_quality)
