r"""Cartesian skill paths to joint trajectories (Pinocchio IK) within joint limits.

Every pose of the path is solved by :meth:`lfd_ros.core.kinematics.Kinematics.ik`, warm-started
at the previous solution. A pose that IK cannot reach (within ``pos_tolerance`` on the way,
``goal_tolerance`` at the end; on the way the orientation may give way by up to
``path_rot_tolerance`` to reach the position), or a joint outside its position limits,
refuses the plan (:class:`~lfd_ros.core.skills.errors.UnreachableError`, naming the sample and
joint). Joint velocities above the limits are removed by retiming: the time axis is stretched
uniformly by the largest ratio :math:`\max_{k,j} |\dot q_{kj}| / \dot q^{max}_j` (times a
margin), so the path is unchanged and every velocity is within its limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills.errors import UnreachableError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointPlan:
    t: FloatArray
    q: FloatArray          # (n, n_joints) in ``joint_names`` order
    qd: FloatArray
    joint_names: tuple[str, ...]
    retime_factor: float   # >= 1: how much slower than planned


def cartesian_to_joint(kin: Any, hand: str, t: FloatArray, poses: FloatArray,
                       q0: FloatArray, *, joints: list[str] | None = None,
                       pos_tolerance: float = 1e-2, goal_tolerance: float = 3e-3,
                       path_rot_tolerance: float = 0.35, margin: float = 0.95,
                       max_iterations: int = 200, min_factor: float = 1.0) -> JointPlan:
    names = list(joints) if joints is not None else kin.chain(hand)
    idx = kin.joint_indices(names)
    q = np.asarray(q0, dtype=float).copy()
    out = np.empty((poses.shape[0], len(names)))
    for k, pose in enumerate(poses):
        res = kin.ik(hand, pose[:3], pose[3:], q, joints=names, max_iterations=max_iterations)
        last = k == poses.shape[0] - 1
        tol = goal_tolerance if last else pos_tolerance
        if not res.success and res.pos_error > tol and not last:
            # on the way, the position has priority: accept an orientation off by at most
            # ``path_rot_tolerance`` (rad) when that reaches the position
            alt = kin.ik(hand, pose[:3], None, res.q, joints=names,
                         max_iterations=max_iterations)
            if alt.pos_error <= tol:
                rot = float(quat.angle_between(kin.fk(alt.q, hand)[1], pose[3:]))
                if rot <= path_rot_tolerance:
                    res = alt
        if not res.success and res.pos_error > tol:
            msg = (f'pose {k} of {poses.shape[0]} ({np.round(pose[:3], 3).tolist()}) is not '
                   f'reachable by the {hand} hand: {res.pos_error * 1000:.1f} mm off')
            raise UnreachableError(msg)
        q = res.q
        out[k] = q[idx]
    lower, upper = kin.lower[idx], kin.upper[idx]
    bad = (out < lower - 1e-6) | (out > upper + 1e-6)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        msg = f'joint {names[j]} leaves its limits [{lower[j]:.3f}, {upper[j]:.3f}] at sample ' \
              f'{k}: {out[k, j]:.3f}'
        raise UnreachableError(msg)
    qd = np.gradient(out, t, axis=0) if len(t) > 2 else np.zeros_like(out)
    vmax = kin.velocity_limit[idx] * margin
    ratio = float(np.max(np.abs(qd) / vmax)) if qd.size else 0.0
    factor = max(1.0, min_factor, ratio)
    t2 = np.asarray(t, dtype=float) * factor
    return JointPlan(t=t2, q=out, qd=qd / factor, joint_names=tuple(names),
                     retime_factor=factor)
