"""Message <-> numpy conversions for the nodes (the one module that does them).

Written against message attributes only, so the same functions work on rclpy messages and on the
rosbags message objects read from bags. Constructors take the message class to build, so this
module imports no ROS package either.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfd_ros.nodes.errors import ConversionError

NS = 1_000_000_000


def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (or ``Duration``) -> integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def stamp_to_sec(stamp: Any) -> float:
    return stamp_to_ns(stamp) / NS


def ns_to_stamp(ns: int, cls: Any) -> Any:
    """Integer nanoseconds -> an instance of ``cls`` (Time or Duration)."""
    sec, nanosec = divmod(int(ns), NS)
    return cls(sec=sec, nanosec=nanosec)


def sec_to_stamp(seconds: float, cls: Any) -> Any:
    return ns_to_stamp(round(seconds * NS), cls)


def pose_to_array(pose: Any) -> np.ndarray:
    """``geometry_msgs/Pose`` -> ``[x, y, z, qw, qx, qy, qz]``."""
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=float)


def array_to_pose(values: Any, cls: Any) -> Any:
    """``[x, y, z, qw, qx, qy, qz]`` -> ``geometry_msgs/Pose`` (``cls`` is the Pose class)."""
    v = [float(x) for x in values]
    pose = cls()
    pose.position.x, pose.position.y, pose.position.z = v[0], v[1], v[2]
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = v[3:7]
    return pose


def vector3_to_array(vec: Any) -> np.ndarray:
    return np.array([vec.x, vec.y, vec.z], dtype=float)


def joint_state_to_arrays(msg: Any) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """``sensor_msgs/JointState`` -> names, positions, velocities, efforts (NaN where absent)."""
    names = list(msg.name)
    n = len(names)

    def column(values: Any) -> np.ndarray:
        arr = np.asarray(values, dtype=float)
        return arr if arr.shape == (n,) else np.full(n, np.nan)

    return names, column(msg.position), column(msg.velocity), column(msg.effort)


def joint_trajectory_points(msg: Any) -> tuple[list[str], list[float], list[list[float]],
                                               list[list[float]], list[list[float]]]:
    """``trajectory_msgs/JointTrajectory`` -> names, point times (s), positions, velocities,
    accelerations (per point; empty lists where a point gives none). No validation here."""
    times = [stamp_to_sec(p.time_from_start) for p in msg.points]
    pos = [[float(v) for v in p.positions] for p in msg.points]
    vel = [[float(v) for v in p.velocities] for p in msg.points]
    acc = [[float(v) for v in p.accelerations] for p in msg.points]
    return list(msg.joint_names), times, pos, vel, acc


def arrays_to_joint_trajectory(names: Any, t: Any, q: Any, qd: Any, cls: Any, point_cls: Any,
                               duration_cls: Any) -> Any:
    """Names, times (s from start, (n,)), positions and velocities ((n, k)) ->
    ``trajectory_msgs/JointTrajectory`` (``header.stamp`` 0: start now)."""
    msg = cls()
    msg.joint_names = [str(n) for n in names]
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    for k, tk in enumerate(np.asarray(t, dtype=float)):
        point = point_cls()
        point.positions = [float(v) for v in q[k]]
        point.velocities = [float(v) for v in qd[k]]
        point.time_from_start = sec_to_stamp(float(tk), duration_cls)
        msg.points.append(point)
    return msg


def poses_to_path(poses: Any, t: Any, start_ns: int, frame_id: str, cls: Any,
                  pose_stamped_cls: Any, pose_cls: Any, time_cls: Any) -> Any:
    """Poses ``(n, 7)`` at times ``t`` (s after ``start_ns``) -> ``nav_msgs/Path``."""
    msg = cls()
    msg.header.frame_id = frame_id
    msg.header.stamp = ns_to_stamp(start_ns, time_cls)
    for pose, tk in zip(np.asarray(poses, dtype=float), np.asarray(t, dtype=float), strict=False):
        ps = pose_stamped_cls()
        ps.header.frame_id = frame_id
        ps.header.stamp = ns_to_stamp(start_ns + round(float(tk) * NS), time_cls)
        ps.pose = array_to_pose(pose, pose_cls)
        msg.poses.append(ps)
    return msg


def diagnostic_status(name: str, level: int, message: str, values: dict[str, Any],
                      cls: Any, key_value_cls: Any, hardware_id: str = 'lfd_ros') -> Any:
    """One ``diagnostic_msgs/DiagnosticStatus`` (levels in :mod:`lfd_ros.health`); the values
    become its ``KeyValue`` list, as strings."""
    return cls(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
               values=[key_value_cls(key=str(k), value=str(v)) for k, v in values.items()])


def import_message(msgtype: str) -> Any:
    """The message class of ``pkg/msg/Type`` (as the graph names types), imported by name.

    Raises:
        ConversionError: ``msgtype`` is not ``pkg/kind/Type`` (a ``ValueError`` too).
        ModuleNotFoundError, AttributeError: no such interface package or type.
    """
    import importlib
    parts = msgtype.split('/')
    if len(parts) != 3:
        msg = f'message type {msgtype!r}: expected "pkg/msg/Type"'
        raise ConversionError(msg)
    return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
