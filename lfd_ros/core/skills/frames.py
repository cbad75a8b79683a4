"""Poses ``[x, y, z, qw, qx, qy, qz]`` and task frames.

A task frame is ``world`` or one named by the task parameters: parameter ``<f>_pose`` defines
frame ``f`` (the perceived ones, :mod:`lfd_ros.core.skills.task_parameters`: ``object`` and
``goal`` for the primary object, ``<p>`` and ``<p>_goal`` for any other), or the
position-only variant ``<f>:xy`` of one (:data:`POSITION_ONLY`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills.errors import SkillError

FloatArray = NDArray[np.float64]
IDENTITY = np.array([0.0, 0, 0, 1, 0, 0, 0])
#: suffix of a position-only task frame: ``object:xy`` is at the object's ``x, y`` with the
#: world's orientation (a skill that follows where the object is, not how it is turned)
POSITION_ONLY = ':xy'


def frame_parameter(frame: str) -> str | None:
    """The task parameter that defines ``frame`` (``object`` and ``object:xy``: ``object_pose``;
    None for ``world``)."""
    base = frame[:-len(POSITION_ONLY)] if frame.endswith(POSITION_ONLY) else frame
    return None if base == 'world' else f'{base}_pose'


def rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    v = np.asarray(v, dtype=float)
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return quat.multiply(quat.multiply(q, qv), quat.conjugate(q))[..., 1:]


def compose(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Pose ``a * b`` (b expressed in a's frame -> world)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.concatenate([a[..., :3] + rotate(a[..., 3:], b[..., :3]),
                           quat.normalize(quat.multiply(a[..., 3:], b[..., 3:]))], axis=-1)


def inverse(a: ArrayLike) -> FloatArray:
    a = np.asarray(a, dtype=float)
    qi = quat.conjugate(a[..., 3:])
    return np.concatenate([-rotate(qi, a[..., :3]), qi], axis=-1)


def relative(frame: ArrayLike, pose: ArrayLike) -> FloatArray:
    """``pose`` expressed in ``frame``."""
    return compose(inverse(frame), pose)


def yaw(q: ArrayLike) -> float:
    w, x, y, z = np.asarray(q, dtype=float)
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def yaw_quat(angle: float) -> FloatArray:
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def check_pose(name: str, pose: Any) -> FloatArray:
    """``pose`` as 7 values ``x y z qw qx qy qz`` with a unit quaternion.

    Raises:
        SkillError: not 7 finite values with a non-zero quaternion.
    """
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.shape[0] != 7 or not np.all(np.isfinite(p)) or np.linalg.norm(p[3:]) < 1e-9:
        msg = f'{name} must be 7 finite values x y z qw qx qy qz with a non-zero quaternion, ' \
              f'got {np.asarray(pose).tolist()}'
        raise SkillError(msg)
    return np.concatenate([p[:3], p[3:] / np.linalg.norm(p[3:])])


def frame_pose(frame: str, parameters: Mapping[str, Sequence[float]]) -> FloatArray:
    """World pose of task frame ``frame`` for task ``parameters`` (object_pose, goal_pose).

    Task frames are planar (the table task): the frame of a pose is at its ``x, y`` on the
    ``z = 0`` plane, rotated by its yaw; heights stay in the skill's relative goal, so a
    parameter given as ``x, y, yaw`` (``z = 0``) and a full pose give the same frame.

    Raises:
        SkillError: the task parameters lack the frame's pose.
    """
    if frame == 'world':
        return IDENTITY.copy()
    if frame.endswith(POSITION_ONLY):
        base = frame_pose(frame[:-len(POSITION_ONLY)], parameters)
        return np.concatenate([base[:3], IDENTITY[3:]])
    key = f'{frame}_pose'
    if key not in parameters:
        msg = f'task parameters lack {key!r} (needed by a skill in the {frame!r} frame)'
        raise SkillError(msg)
    pose = check_pose(key, parameters[key])
    return np.concatenate([[pose[0], pose[1], 0.0], yaw_quat(yaw(pose[3:]))])


def parameter_vector(parameters: Mapping[str, Sequence[float]],
                     frames: Sequence[str]) -> FloatArray:
    """Task parameters as a vector for regression: x, y, yaw of each of ``frames``."""
    out = []
    for f in frames:
        p = frame_pose(f, parameters)
        out += [p[0], p[1], yaw(p[3:])]
    return np.array(out, dtype=float)


def frame_from_vector(frame: str, theta: ArrayLike, frames: Sequence[str]) -> FloatArray:
    """Planar frame pose of ``frame`` from a :func:`parameter_vector` over ``frames``.

    Raises:
        SkillError: ``frame`` is not among the parameter frames.
    """
    v = np.asarray(theta, dtype=float)
    if frame == 'world':
        return IDENTITY.copy()
    if frame.endswith(POSITION_ONLY):
        base = frame_from_vector(frame[:-len(POSITION_ONLY)], v, frames)
        return np.concatenate([base[:3], IDENTITY[3:]])
    if frame not in frames:
        msg = f'frame {frame!r} is not among the parameter frames {list(frames)}'
        raise SkillError(msg)
    k = 3 * list(frames).index(frame)
    return np.concatenate([[v[k], v[k + 1], 0.0], yaw_quat(float(v[k + 2]))])
