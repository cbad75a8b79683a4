"""Message <-> numpy conversions for the nodes (the one module that does them).

Written against message attributes only, so the same functions work on rclpy messages and on the
rosbags message objects read from bags. Constructors take the message class to build, so this
module imports no ROS package either.
"""

from __future__ import annotations

from typing import Any

import numpy as np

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
