"""Pre-laid-out CDR encodings of the sim_bridge's state messages (a speed-up for rclpy).

Converting a Python message to its C struct is most of the cost of ``Publisher.publish`` in rclpy
(about 30 us per message here): at 500 Hz and 15 topics that caps the bridge's real-time factor.
Every state message of the bridge has a fixed layout once its frame id, hand name and joint names
are fixed, so its serialized form (XCDR1, little endian, as rmw_fastrtps writes it) is a template
in which only the stamp and a few float64 fields change. :class:`Template` patches them with
``struct.pack_into`` and the node publishes the bytes (``Publisher.publish(bytes)``).
``test/nodes/test_sim_bridge_cdr.py`` checks every template against
``rclpy.serialization.serialize_message`` (the slow, obvious reference).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

ENCAPSULATION = b'\x00\x01\x00\x00'     # CDR, little endian


class _Builder:
    """Appends CDR primitives with their alignment (relative to the end of the encapsulation)."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)
        self.marks: dict[str, int] = {}

    def align(self, n: int) -> None:
        self.buf += b'\x00' * ((-(len(self.buf) - 4)) % n)

    def mark(self, name: str) -> None:
        self.marks[name] = len(self.buf)

    def uint32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack('<I', v)

    def stamp(self) -> None:
        self.align(4)
        self.mark('stamp')
        self.buf += struct.pack('<iI', 0, 0)

    def string(self, s: str) -> None:
        data = s.encode() + b'\x00'
        self.uint32(len(data))
        self.buf += data

    def float64s(self, name: str, n: int) -> None:
        self.align(8)
        self.mark(name)
        self.buf += b'\x00' * (8 * n)

    def boolean(self, name: str) -> None:
        self.mark(name)
        self.buf += b'\x00'

    def header(self, frame_id: str) -> None:
        self.stamp()
        self.string(frame_id)


class Template:
    """A serialized message whose stamp and float64 blocks are patched in place."""

    def __init__(self, builder: _Builder) -> None:
        self.buf = builder.buf
        self.offsets = builder.marks

    def stamp(self, sec: int, nanosec: int) -> None:
        struct.pack_into('<iI', self.buf, self.offsets['stamp'], sec, nanosec)

    def floats(self, name: str, values: np.ndarray | Sequence[float]) -> None:
        arr = np.asarray(values, dtype='<f8')
        off = self.offsets[name]
        self.buf[off:off + 8 * arr.size] = arr.tobytes()

    def flag(self, name: str, value: bool) -> None:
        self.buf[self.offsets[name]] = 1 if value else 0

    def data(self) -> bytes:
        return bytes(self.buf)


def clock() -> Template:
    """rosgraph_msgs/Clock."""
    b = _Builder()
    b.stamp()
    return Template(b)


def pose_stamped(frame_id: str) -> Template:
    """geometry_msgs/PoseStamped; block ``pose`` = x, y, z, qx, qy, qz, qw."""
    b = _Builder()
    b.header(frame_id)
    b.float64s('pose', 7)
    return Template(b)


def vector_pair_stamped(frame_id: str) -> Template:
    """geometry_msgs/WrenchStamped (force, torque) or TwistStamped (linear, angular): block
    ``values`` of 6 float64."""
    b = _Builder()
    b.header(frame_id)
    b.float64s('values', 6)
    return Template(b)


def imu(frame_id: str) -> Template:
    """sensor_msgs/Imu; blocks ``orientation`` (x, y, z, w), ``angular_velocity``,
    ``linear_acceleration``; covariances stay zero (unknown)."""
    b = _Builder()
    b.header(frame_id)
    b.float64s('orientation', 4)
    b.float64s('orientation_covariance', 9)
    b.float64s('angular_velocity', 3)
    b.float64s('angular_velocity_covariance', 9)
    b.float64s('linear_acceleration', 3)
    b.float64s('linear_acceleration_covariance', 9)
    return Template(b)


def gripper_state(hand: str) -> Template:
    """lfd_msgs/GripperState; blocks ``opening_command`` (2), ``grip_force`` (1), flag
    ``in_contact``."""
    b = _Builder()
    b.header('')
    b.string(hand)
    b.float64s('opening_command', 2)
    b.boolean('in_contact')
    b.float64s('grip_force', 1)
    return Template(b)


def joint_state(names: Sequence[str]) -> Template:
    """sensor_msgs/JointState with fixed ``names``; blocks ``position``, ``velocity``,
    ``effort``."""
    b = _Builder()
    b.header('')
    b.uint32(len(names))
    for name in names:
        b.string(name)
    for block in ('position', 'velocity', 'effort'):
        b.uint32(len(names))
        b.float64s(block, len(names))
    return Template(b)
