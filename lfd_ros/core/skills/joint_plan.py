r"""Cartesian skill paths to joint trajectories (Pinocchio IK) within the robot's limits.

The limits are the kinematic model's (:class:`~lfd_ros.core.kinematics.Kinematics`): position,
velocity and effort, from the robot's URDF ``<limit>`` when it has one. A plan is refused
(:class:`~lfd_ros.core.skills.errors.UnreachableError`, naming the sample, the joint and by how
much) or retimed, in this order:

1. **workspace**, before any IK: a pose farther from the arm's first moving joint than the arm's
   reach (the sum of its rigid segments, :meth:`Kinematics.reach`) is refused, since IK would
   only clip it to the joint limits and track the closest pose;
2. **reachability**: every pose is solved by :meth:`Kinematics.ik`, warm-started at the previous
   solution; a pose IK cannot reach (within ``pos_tolerance`` on the way, ``goal_tolerance`` at
   the end; on the way the orientation may give way by up to ``path_rot_tolerance`` to reach the
   position) is refused, naming the joints left at their position limits;
3. **velocity**: speeds above the limits are removed by stretching the time axis uniformly by
   :math:`f_v = \max_{k,j} |\dot q_{kj}| / (m\,\dot q^{max}_j)` (``m`` the margin), so the path
   is unchanged and every speed is within its limit;
4. **effort**: the joint torques of the path, by inverse dynamics
   :math:`\tau = M(q)\ddot q + C(q,\dot q)\dot q + g(q)` (RNEA), scale under a time stretch
   :math:`f` as :math:`\tau(f) = g + (\tau - g)/f^2` (velocities scale by :math:`1/f`,
   accelerations by :math:`1/f^2`). A path whose gravity torque :math:`|g_j|` alone exceeds
   :math:`m\,\tau^{max}_j` is refused (no timing helps); otherwise
   :math:`f_\tau = \max_{k,j} \sqrt{|\tau_{kj} - g_{kj}| / (m\,\tau^{max}_j - |g_{kj}|)}`.

The plan is retimed by :math:`\max(1, f_{min}, f_v, f_\tau)`; :attr:`JointPlan.note` says which
limit set the factor.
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
    note: str = ''         # which limit set ``retime_factor`` (empty: none)


def check_workspace(kin: Any, hand: str, poses: FloatArray, q0: FloatArray,
                    names: list[str], *, slack: float = 1e-3) -> None:
    """Refuse poses beyond the reach of ``hand``'s moving joints (before IK clips them).

    Raises:
        UnreachableError: a pose beyond the arm's reach from its first joint (the message says how
            far).
    """
    origin, reach = kin.reach(hand, q0, joints=names)
    dist = np.linalg.norm(np.asarray(poses)[:, :3] - origin, axis=1)
    k = int(np.argmax(dist))
    if dist[k] > reach + slack:
        msg = (f'pose {k} of {len(poses)} ({np.round(poses[k, :3], 3).tolist()}) is not '
               f'reachable by the {hand} hand: outside its workspace, {dist[k]:.3f} m from its '
               f"arm's first joint {names[0]}, which reaches {reach:.3f} m "
               f'({dist[k] - reach:.3f} m too far)')
        raise UnreachableError(msg)


def _at_limits(kin: Any, q: FloatArray, idx: NDArray[np.int_], names: list[str]) -> str:
    lo, hi = kin.lower[idx], kin.upper[idx]
    out = []
    for j, n in enumerate(names):
        v = q[idx[j]]
        if v <= lo[j] + 1e-6:
            out.append(f'{n} at its lower limit {lo[j]:.3f}')
        elif v >= hi[j] - 1e-6:
            out.append(f'{n} at its upper limit {hi[j]:.3f}')
    return f' ({", ".join(out)})' if out else ''


def effort_factor(kin: Any, t: FloatArray, q_full: FloatArray, idx: NDArray[np.int_],
                  names: list[str], margin: float) -> tuple[float, str]:
    """Smallest time stretch keeping the torques of ``idx`` within ``margin`` x their limits.

    ``q_full`` holds full configurations (n, nq). Raises UnreachableError when gravity alone
    exceeds a limit.
    """
    emax = np.asarray(kin.effort_limit, dtype=float)[idx] * margin
    if not np.any(np.isfinite(emax)) or len(t) < 3:
        return 1.0, ''
    qd = np.gradient(q_full, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    zero = np.zeros(q_full.shape[1])
    tau = np.array([kin.inverse_dynamics(q_full[k], qd[k], qdd[k]) for k in range(len(t))])
    grav = np.array([kin.inverse_dynamics(q_full[k], zero, zero) for k in range(len(t))])
    tau, grav = tau[:, idx], grav[:, idx]
    over = np.abs(grav) - emax
    if np.any(over > 0):
        k, j = np.unravel_index(int(np.argmax(over)), over.shape)
        msg = (f'joint {names[j]} needs {abs(grav[k, j]):.1f} N m to hold sample {k} against '
               f'gravity, above {emax[j]:.1f} N m ({margin:g} x its effort limit '
               f'{emax[j] / margin:.1f}): no timing of this path is within it')
        raise UnreachableError(msg)
    with np.errstate(divide='ignore', invalid='ignore'):
        need = np.sqrt(np.abs(tau - grav) / (emax - np.abs(grav)))
    need[~np.isfinite(need)] = 0.0
    k, j = np.unravel_index(int(np.argmax(need)), need.shape)
    f = float(need[k, j])
    if f <= 1.0:
        return 1.0, ''
    return f, (f'joint {names[j]} would need {abs(tau[k, j]):.1f} N m at sample {k}, '
               f'its limit {emax[j] / margin:.1f} N m')


def _pose_ik(kin: Any, hand: str, pose: FloatArray, q: FloatArray, names: list[str], *,
             tol: float, on_the_way: bool, path_rot_tolerance: float,
             max_iterations: int) -> Any:
    """The IK of one pose from ``q``; ``on_the_way`` (not the goal) the position has
    priority: an orientation off by at most ``path_rot_tolerance`` (rad) is accepted when that
    reaches the position within ``tol``."""
    res = kin.ik(hand, pose[:3], pose[3:], q, joints=names, max_iterations=max_iterations)
    if not res.success and res.pos_error > tol and on_the_way:
        alt = kin.ik(hand, pose[:3], None, res.q, joints=names,
                     max_iterations=max_iterations)
        if alt.pos_error <= tol:
            rot = float(quat.angle_between(kin.fk(alt.q, hand)[1], pose[3:]))
            if rot <= path_rot_tolerance:
                res = alt
    return res


def _check_limits(out: FloatArray, lower: FloatArray, upper: FloatArray,
                  names: list[str]) -> None:
    """Refuse (UnreachableError) a joint trajectory ``out`` leaving its limits."""
    bad = (out < lower - 1e-6) | (out > upper + 1e-6)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        by = max(lower[j] - out[k, j], out[k, j] - upper[j])
        msg = f'joint {names[j]} leaves its limits [{lower[j]:.3f}, {upper[j]:.3f}] at sample ' \
              f'{k}: {out[k, j]:.3f} ({by:.3f} beyond)'
        raise UnreachableError(msg)


def _velocity_factor(qd: FloatArray, vmax: FloatArray, names: list[str],
                     margin: float) -> tuple[float, str]:
    """How much slower the joint velocities ``qd`` must go to stay within ``vmax`` (the
    limits times ``margin``), and which joint needs it most ('' when none)."""
    note = ''
    ratio_v = np.abs(qd) / vmax if qd.size else np.zeros((0, len(names)))
    f_v = float(np.max(ratio_v)) if ratio_v.size else 0.0
    if f_v > 1.0:
        k, j = (int(v) for v in np.unravel_index(int(np.argmax(ratio_v)), ratio_v.shape))
        note = (f'joint {names[j]} would move at {abs(qd[k, j]):.2f} at sample {k}, its '
                f'velocity limit {vmax[j] / margin:.2f}')
    return f_v, note


def cartesian_to_joint(kin: Any, hand: str, t: FloatArray, poses: FloatArray,
                       q0: FloatArray, *, joints: list[str] | None = None,
                       pos_tolerance: float = 1e-2, goal_tolerance: float = 3e-3,
                       path_rot_tolerance: float = 0.35, margin: float = 0.95,
                       max_iterations: int = 200, min_factor: float = 1.0) -> JointPlan:
    """The joint trajectory of the ``hand``'s arm that follows the Cartesian ``poses`` (times
    ``t``) from ``q0``, by IK pose by pose (a pose on the way may give up to ``path_rot_tolerance``
    rad of orientation for its position).

    Raises:
        KinematicsError: ``joints`` names a joint the model lacks.
        UnreachableError: a pose the hand cannot reach within the tolerances, or a joint leaving
            its limits (the message names the joint and the sample).
    """
    names = list(joints) if joints is not None else kin.chain(hand)
    idx = kin.joint_indices(names)
    q = np.asarray(q0, dtype=float).copy()
    poses = np.asarray(poses, dtype=float)
    check_workspace(kin, hand, poses, q, names)
    out = np.empty((poses.shape[0], len(names)))
    full = np.empty((poses.shape[0], q.shape[0]))
    for k, pose in enumerate(poses):
        last = k == poses.shape[0] - 1
        tol = goal_tolerance if last else pos_tolerance
        res = _pose_ik(kin, hand, pose, q, names, tol=tol, on_the_way=not last,
                       path_rot_tolerance=path_rot_tolerance, max_iterations=max_iterations)
        if not res.success and res.pos_error > tol:
            msg = (f'pose {k} of {poses.shape[0]} ({np.round(pose[:3], 3).tolist()}) is not '
                   f'reachable by the {hand} hand: {res.pos_error * 1000:.1f} mm off'
                   + _at_limits(kin, res.q, idx, names))
            raise UnreachableError(msg)
        q = res.q
        out[k] = q[idx]
        full[k] = q
    _check_limits(out, kin.lower[idx], kin.upper[idx], names)
    t = np.asarray(t, dtype=float)
    qd = np.asarray(np.gradient(out, t, axis=0)) if len(t) > 2 else np.zeros_like(out)
    f_v, note = _velocity_factor(qd, kin.velocity_limit[idx] * margin, names, margin)
    f_e, note_e = effort_factor(kin, t, full, idx, names, margin)
    factor = max(1.0, float(min_factor), f_v, f_e)
    if f_e > max(1.0, f_v, min_factor):
        note = note_e
    elif factor == 1.0 or factor == min_factor and min_factor > max(f_v, f_e):
        note = ''
    if note:
        note = f'retimed x{factor:.2f}: {note}'
    return JointPlan(t=t * factor, q=out, qd=qd / factor, joint_names=tuple(names),
                     retime_factor=factor, note=note)
