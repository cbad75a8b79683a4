"""Liveliness of the graph's nodes: DDS heartbeats, no Python per beat.

Each node owns a publisher on ``/lfd/heartbeat/<node name>`` with AUTOMATIC liveliness and a
lease of :data:`LEASE_S`: the DDS library asserts it in its own threads, and nothing is ever
published. A subscriber with the same QoS (the monitor) gets a liveliness-changed event when the
writer appears and when its lease runs out, so a node that dies, even by SIGKILL, is seen dead
within about one lease (0.2-0.5 s measured on the 2-core machine under load), long before DDS
discovery forgets its participant (tens of seconds).
"""

from __future__ import annotations

from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSProfile
from std_msgs.msg import Empty

from lfd_ros import topics

LEASE_S = 0.5
QOS = QoSProfile(depth=1, liveliness=LivelinessPolicy.AUTOMATIC,
                 liveliness_lease_duration=Duration(seconds=LEASE_S))


def announce(node: Node) -> Any:
    """Give ``node`` its heartbeat publisher (keep the returned handle alive with the node)."""
    return node.create_publisher(Empty, topics.heartbeat(node.get_name()), QOS)
