"""The skill server's state streams, subscribed on demand and read when needed.

The robot's state streams at up to 1 kHz, and the skill server reads it only to plan and execute:
a stream is subscribed when it is first read (waiting up to :data:`FIRST_SAMPLE_S` for its first
sample) and released after ``idle_timeout`` s unread, so an idle server costs the robot's driver
no reader. While subscribed, a depth-1 subscription on a helper node that no executor spins keeps
the latest sample (raw CDR), taken when read: no per-message cost in this process (DDS
overwrites), and a message is deserialized once, when first read.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from lfd_ros.client import latched_qos, take_latest
from lfd_ros.nodes import conversions as conv

#: the robot's state streams: the latest sample (best effort, depth 1)
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
#: a latched stream (the e-stop): the latest sample, transient local and reliable
LATCHED_QOS = latched_qos()
#: s a state stream read while unsubscribed (after the ``idle_timeout``) waits for its first
#: sample
FIRST_SAMPLE_S = 0.5


class StateStreams:
    """The latest sample of each named stream (``key``: message class and topic), taken when
    read. Streams added with :meth:`add` are subscribed on first read and released when idle;
    :meth:`latch` subscribes one for good (transient local)."""

    def __init__(self, node: Node, *, idle_timeout: float,
                 stopping: Callable[[], bool]) -> None:
        self._node = node
        self.idle_timeout = idle_timeout
        self._stopping = stopping
        self._helper = rclpy.create_node(
            f'_{node.get_name()}_state', context=node.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._streams: dict[str, tuple[Any, str]] = {}
        self._subs: dict[str, Any] = {}         # the streams subscribed now, + the latched
        self._used: dict[str, float] = {}       # monotonic time each stream was last read
        self._raw: dict[str, bytes] = {}
        self._fresh: dict[str, float] = {}      # monotonic time a new sample was taken
        self._decoded: dict[str, Any] = {}
        self._joints: dict[str, float] = {}
        self._lock = threading.Lock()

    def add(self, key: str, cls: Any, topic: str) -> None:
        """Stream ``key``: ``cls`` messages on ``topic`` (resolved by the node's name)."""
        self._streams[key] = (cls, self._node.resolve_topic_name(topic))

    def __contains__(self, key: str) -> bool:
        return key in self._streams

    def latch(self, key: str, cls: Any, topic: str) -> None:
        """Subscribe ``key`` now and for good (:data:`LATCHED_QOS`: the latest sample sent
        before this subscription came too)."""
        self._subs[key] = self._helper.create_subscription(
            cls, self._node.resolve_topic_name(topic), lambda *_: None, LATCHED_QOS, raw=True)

    def subscribed(self, key: str) -> bool:
        return key in self._subs

    def take(self, key: str) -> None:
        """Take the pending sample of stream ``key``; a stream not subscribed now is
        subscribed, and its first sample awaited for up to ``FIRST_SAMPLE_S`` (discovery and
        one period of the publisher)."""
        now = time.monotonic()
        with self._lock:
            sub = self._subs.get(key)
            fresh = sub is None
            if fresh:
                cls, topic = self._streams[key]
                # the latest sample only: best effort, so that a sample lost while this
                # process was starved does not hold the later ones back until it is repaired
                sub = self._helper.create_subscription(cls, topic, lambda *_: None,
                                                       LATEST_QOS, raw=True)
                self._subs[key] = sub
            self._used[key] = now
            if self._drain(key, sub) or not fresh:
                return
        while time.monotonic() - now < FIRST_SAMPLE_S and not self._stopping():
            time.sleep(0.005)
            with self._lock:
                if self._subs.get(key) is not sub or self._drain(key, sub):
                    return

    def _drain(self, key: str, sub: Any) -> bool:
        """Take every pending sample of ``sub`` into stream ``key``; whether one came."""
        latest = take_latest(sub)
        if latest is None:
            return False
        self._raw[key] = latest
        self._fresh[key] = time.monotonic()
        return True

    def release_idle(self) -> None:
        """Unsubscribe the streams not read for ``idle_timeout`` (their samples go: a stream
        read again is taken fresh); latched ones stay."""
        now = time.monotonic()
        with self._lock:
            for key in [k for k in self._subs if k in self._streams]:
                if now - self._used.get(key, now) > self.idle_timeout:
                    self._helper.destroy_subscription(self._subs.pop(key))
                    for cache in (self._raw, self._fresh, self._decoded):
                        cache.pop(key, None)
                    if key == 'joints':
                        self._joints.clear()

    def latest(self, key: str, cls: Any) -> Any:
        """The latest message of stream ``key``, deserialized once (None before the first)."""
        self.take(key)
        data = self._raw.get(key)
        if data is None:
            return None
        cached = self._decoded.get(key)
        if cached is not None and cached[0] is data:
            return cached[1]
        msg = deserialize_message(data, cls)
        self._decoded[key] = (data, msg)
        return msg

    def last_sample(self, key: str) -> float:
        """Monotonic time the latest sample of ``key`` came (-inf: none yet)."""
        self.take(key)
        return self._fresh.get(key, -math.inf)

    def joints(self) -> dict[str, float]:
        """Measured joint positions of stream ``joints`` (the latest message merged into those
        seen before; emptied when the stream is released)."""
        msg = self.latest('joints', JointState)
        if msg is not None:
            names, pos, _, _ = conv.joint_state_to_arrays(msg)
            self._joints.update({n: float(v) for n, v in zip(names, pos, strict=False)
                                 if np.isfinite(v)})
        return self._joints

    def joints_seen(self) -> bool:
        """Whether a joint position was measured (since the stream was last released)."""
        return bool(self._joints)

    def pose(self, key: str, cls: Any) -> np.ndarray | None:
        """The latest pose of stream ``key`` (``cls`` PoseStamped), ``[x, y, z, qw, qx, qy,
        qz]``; None before the first."""
        msg = self.latest(key, cls)
        return None if msg is None else conv.pose_to_array(msg.pose)
