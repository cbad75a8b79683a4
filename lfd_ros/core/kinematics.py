r"""Forward and inverse kinematics of an MJCF robot on Pinocchio.

The model is read with ``pinocchio.buildModelFromMJCF`` from the same MJCF file the simulation
loads. A free joint (floating base) is locked at a given base pose, so that every configuration
vector ``q`` of this module holds the model's 1-DoF joints (hinges and slides) only, in the order
of :attr:`Kinematics.joint_names` (the MJCF order). Pinocchio's MJCF parser places the root body
at the origin (it drops the root body's ``pos``/``quat``); pass the base's world pose as
``base_pose`` so that poses are in the world frame, as in the simulation.

Inverse kinematics is damped least squares (Levenberg-Marquardt) on the end-effector frame's
pose error, projected onto the joint limits after each step:

.. math::

    e = \begin{bmatrix} p^* - p(q) \\ w_r \log(R^* R(q)^\top) \end{bmatrix}, \qquad
    \Delta q = J^\top (J J^\top + \lambda^2 I)^{-1} e, \qquad
    q \leftarrow \Pi_{[q_{min}, q_{max}]}(q + \Delta q)

(Eq. (11) of [1]_, with the world-aligned frame Jacobian :math:`J` of [2]_); joints at a limit
that :math:`\Delta q` pushes further out are removed from :math:`J` for that step (an active set),
so that the projected step still descends. A target the limits do not allow is tracked as closely
as they allow, and the result says it was not reached.

References
----------
.. [1] S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose, pseudoinverse and
   damped least squares methods", 2004.
.. [2] J. Carpentier et al., "The Pinocchio C++ library", IEEE/SICE SII, 2019.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from lfd_ros.core.errors import KinematicsError
from lfd_ros.core.limits import JointLimit, parse_urdf_limits, read_urdf

#: Joint speed limit used when the model gives none (rad/s or m/s).
DEFAULT_VELOCITY_LIMIT = 3.0


@dataclass(frozen=True)
class IKResult:
    """Outcome of one inverse-kinematics solve.

    ``q`` is the full configuration (``Kinematics.joint_names`` order), ``success`` whether the
    target was reached within tolerance, ``pos_error`` (m) and ``rot_error`` (rad) the remaining
    errors, ``iterations`` the iterations used.
    """

    q: np.ndarray
    success: bool
    pos_error: float
    rot_error: float
    iterations: int


def quat_wxyz_to_matrix(quat: Sequence[float] | np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` -> 3x3 rotation matrix.

    Raises:
        KinematicsError: a non-finite or zero quaternion.
    """
    w, x, y, z = (float(v) for v in quat)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    if not np.isfinite(n) or n < 1e-9:
        msg = f'quaternion {list(quat)} has no direction (norm {n})'
        raise KinematicsError(msg)
    result: np.ndarray = pin.Quaternion(w / n, x / n, y / n, z / n).toRotationMatrix()
    return result


def matrix_to_quat_wxyz(rot: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix -> unit quaternion ``[w, x, y, z]`` with ``w >= 0``."""
    q = pin.Quaternion(np.asarray(rot, dtype=float))
    out = np.array([q.w, q.x, q.y, q.z])
    return -out if out[0] < 0 else out


class Kinematics:
    """Kinematic model of a robot read from MJCF, with named end-effector frames.

    Use :meth:`from_mjcf`. ``ee_frames`` maps a hand name (``'right'``) to an MJCF site or body
    name. Attributes: ``joint_names``, ``lower``, ``upper``, ``velocity_limit``,
    ``effort_limit`` (arrays in ``joint_names`` order), ``hands``, ``limits_source``. Limits are
    the model's until :meth:`with_limits` takes a description's (a URDF's ``<limit>``); a
    velocity the model does not give is :data:`DEFAULT_VELOCITY_LIMIT`, a missing effort inf.

    Raises:
        KinematicsError: a model with joints of more than one degree of freedom (nq != nv), or an
            end-effector frame the model lacks.
    """

    def __init__(self, model: pin.Model, ee_frames: dict[str, str], *,
                 velocity_limit: float | None = None, world: pin.SE3 | None = None) -> None:
        if model.nq != model.nv:
            msg = (f'the model has nq={model.nq} != nv={model.nv}: only 1-DoF joints are '
                   'supported once the base is locked')
            raise KinematicsError(msg)
        self.model = model
        self.data = model.createData()
        #: world pose of the model's root frame (identity unless a fixed base was placed)
        self.world = pin.SE3.Identity() if world is None else world
        self._world_inv = self.world.inverse()
        self.joint_names: list[str] = [model.names[i] for i in range(1, model.njoints)]
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        # unlimited joints come as +-huge or 0/0; keep them unlimited
        bad = ~(self.lower < self.upper)
        self.lower[bad], self.upper[bad] = -np.inf, np.inf
        vel = np.array(model.velocityLimit, dtype=float)
        default = DEFAULT_VELOCITY_LIMIT if velocity_limit is None else float(velocity_limit)
        vel[~np.isfinite(vel) | (vel <= 0) | (vel > 1e6)] = default
        self.velocity_limit = vel
        eff = np.array(model.effortLimit, dtype=float)
        eff[~np.isfinite(eff) | (eff <= 0) | (eff > 1e9)] = np.inf
        #: joint effort bounds (N m or N); inf where the model gives none
        self.effort_limit = eff
        #: where each joint's limits come from ('model' or a description's name)
        self.limits_source = 'model'
        self._frames: dict[str, int] = {}
        self._chains: dict[str, np.ndarray] = {}
        for hand, frame in ee_frames.items():
            if not model.existFrame(frame):
                valid = sorted({f.name for f in model.frames})
                msg = f'end-effector frame {frame!r} of hand {hand!r} is not in the model ' \
                      f'(frames: {", ".join(valid[:60])})'
                raise KinematicsError(msg)
            fid = model.getFrameId(frame)
            self._frames[hand] = fid
            joint = model.frames[fid].parentJoint
            support = [j for j in model.supports[joint] if j > 0]
            self._chains[hand] = np.array([model.idx_vs[j] for j in support], dtype=int)
        self.hands = tuple(ee_frames)

    @classmethod
    def from_mjcf(cls, path_or_xml: str, *, ee_frames: dict[str, str],
                  base_pose: Sequence[float] | None = None,
                  velocity_limit: float | None = None) -> Kinematics:
        """Build from an MJCF file path or an MJCF XML string.

        ``base_pose`` ``[x, y, z, qw, qx, qy, qz]`` is the base body's world pose (default: the
        origin): a free joint is locked there; a fixed base is moved there. ``velocity_limit``
        replaces missing joint speed limits (default :data:`DEFAULT_VELOCITY_LIMIT`).

        Raises:
            KinematicsError: the MJCF file does not exist, or the model is unsupported
                (:class:`Kinematics`).
        """
        text = str(path_or_xml)
        if text.lstrip().startswith('<'):
            fd, tmp = tempfile.mkstemp(suffix='.xml', prefix='lfd_kin_')
            try:
                with os.fdopen(fd, 'w') as f:
                    f.write(text)
                model = _load(tmp)
            finally:
                os.unlink(tmp)
        else:
            if not os.path.isfile(text):
                msg = f'MJCF file {text!r} does not exist'
                raise KinematicsError(msg)
            model = _load(text)
        has_free = any(model.joints[j].nq == 7 for j in range(1, model.njoints))
        model = _lock_free_joints(model, base_pose)
        world = None
        if base_pose is not None and not has_free:
            world = _se3(base_pose)
        return cls(model, ee_frames, velocity_limit=velocity_limit, world=world)

    def with_limits(self, limits: Mapping[str, JointLimit], *, source: str = 'URDF',
                    kinds: Sequence[str] = ('position', 'velocity', 'effort')) -> Kinematics:
        """Take position, velocity and effort limits from a description (in place; returns self).

        ``limits`` maps joint names to :class:`~lfd_ros.core.limits.JointLimit` (e.g. from
        :func:`~lfd_ros.core.limits.parse_urdf_limits`); joints it does not name keep theirs, and
        an infinite velocity keeps the current (default) bound. Joint names the model lacks are
        ignored (a URDF may describe joints the model leaves out). ``kinds`` chooses which of
        ``'position'``, ``'velocity'``, ``'effort'`` are taken.

        Raises:
            KinematicsError: a joint's lower limit above its upper limit.
        """
        for i, name in enumerate(self.joint_names):
            lim = limits.get(name)
            if lim is None:
                continue
            lo, hi = float(lim.lower), float(lim.upper)
            if lo > hi:
                msg = f'joint {name!r}: lower limit {lo} is above upper limit {hi}'
                raise KinematicsError(msg)
            if 'position' in kinds:
                self.lower[i], self.upper[i] = lo, hi
            if 'velocity' in kinds and np.isfinite(lim.velocity) and lim.velocity > 0:
                self.velocity_limit[i] = float(lim.velocity)
            if 'effort' in kinds and np.isfinite(lim.effort) and lim.effort > 0:
                self.effort_limit[i] = float(lim.effort)
        pin_lo = np.where(np.isfinite(self.lower), self.lower, -1e10)
        pin_hi = np.where(np.isfinite(self.upper), self.upper, 1e10)
        self.model.lowerPositionLimit = pin_lo
        self.model.upperPositionLimit = pin_hi
        self.limits_source = source
        return self

    def gravity_torque(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Joint torques holding ``q`` against gravity
        (``pinocchio.computeGeneralizedGravity``)."""
        arr = self._check_q(q)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, arr))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        r"""Joint torques :math:`\tau = M(q)\ddot q + C(q, \dot q)\dot q + g(q)` (RNEA, [2]_)."""
        return np.array(pin.rnea(self.model, self.data, self._check_q(q),
                                 np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)))

    def reach(self, hand: str, q: Sequence[float] | np.ndarray, *,
              joints: Sequence[str] | None = None) -> tuple[np.ndarray, float]:
        """World origin of the first moving joint of ``hand``'s chain and the chain's reach (m).

        Only ``joints`` move (default: the whole chain); the others stay at ``q``. The reach
        bounds :math:`\\|p_{ee}(q) - p_0\\|` over every configuration of the moving joints: the
        sum of the distances between successive moving-joint origins and to the end-effector
        frame (the triangle inequality; each segment is rigid whatever the joint angles).

        Raises:
            KinematicsError: none of ``joints`` moves the hand.
        """
        fid = self._frames[self._frame_hand(hand)]
        arr = self._check_q(q)
        chain = [j for j in self.model.supports[self.model.frames[fid].parentJoint] if j > 0]
        moving = None if joints is None else set(self.joint_indices(list(joints)).tolist())
        chain = [j for j in chain if moving is None or int(self.model.idx_vs[j]) in moving]
        if not chain:
            msg = f'none of the joints {list(joints or [])} moves the {hand} hand'
            raise KinematicsError(msg)
        pin.forwardKinematics(self.model, self.data, arr)
        pin.updateFramePlacements(self.model, self.data)
        pts = [np.array(self.data.oMi[j].translation) for j in chain]
        pts.append(np.array(self.data.oMf[fid].translation))
        reach = float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)))
        origin = self.world.rotation @ pts[0] + self.world.translation
        return origin, reach

    @classmethod
    def from_urdf(cls, path_or_xml: str, *, ee_frames: dict[str, str],
                  base_pose: Sequence[float] | None = None,
                  extra_frames: Sequence[tuple[str, str, Sequence[float]]] = (),
                  velocity_limit: float | None = None) -> Kinematics:
        """Build from a URDF file path or URDF text (e.g. a ``/robot_description``).

        The root link is placed at ``base_pose`` (fixed base). ``extra_frames`` adds frames
        ``(name, link, [x, y, z])`` fixed to a link (the grasp sites a URDF does not have).
        Position, velocity and effort limits are the URDF's ``<limit>`` (``<mimic>`` joints are
        kept as joints of their own).

        Raises:
            KinematicsError: Pinocchio cannot build a model from the URDF, or an extra frame names
                a link the URDF lacks.
        """
        urdf = read_urdf(path_or_xml)
        try:
            model = pin.buildModelFromXML(urdf)
        except Exception as err:  # pinocchio raises RuntimeError / ValueError
            msg = f'cannot build a Pinocchio model from the URDF: {err}'
            raise KinematicsError(msg) from None
        for name, link, pos in extra_frames:
            if not model.existFrame(link):
                msg = f'extra frame {name!r}: the URDF has no link {link!r}'
                raise KinematicsError(msg)
            parent = model.getFrameId(link)
            frame = model.frames[parent]
            placement = frame.placement * pin.SE3(np.eye(3), np.asarray(pos, dtype=float))
            model.addFrame(pin.Frame(name, frame.parentJoint, parent, placement,
                                     pin.FrameType.OP_FRAME))
        world = _se3(base_pose) if base_pose is not None else None
        kin = cls(model, ee_frames, velocity_limit=velocity_limit, world=world)
        return kin.with_limits(parse_urdf_limits(urdf), source='URDF')

    # ------------------------------------------------------------------ queries
    @property
    def nq(self) -> int:
        return len(self.joint_names)

    def joint_indices(self, names: Sequence[str]) -> np.ndarray:
        """Indices of ``names`` in :attr:`joint_names`; unknown names raise KinematicsError.

        Raises:
            KinematicsError: a joint the model lacks (the message lists the model's).
        """
        index = {n: i for i, n in enumerate(self.joint_names)}
        missing = [n for n in names if n not in index]
        if missing:
            msg = f'unknown joints {missing}; the model has {self.joint_names}'
            raise KinematicsError(msg)
        return np.array([index[n] for n in names], dtype=int)

    def chain(self, hand: str) -> list[str]:
        """Joints from the root to ``hand``'s frame."""
        return [self.joint_names[i] for i in self._chains[self._frame_hand(hand)]]

    def _frame_hand(self, hand: str) -> str:
        if hand not in self._frames:
            msg = f'unknown hand {hand!r}; valid hands: {sorted(self._frames)}'
            raise KinematicsError(msg)
        return hand

    def _check_q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            msg = f'q has shape {arr.shape}, the model has {self.nq} joints'
            raise KinematicsError(msg)
        if not np.all(np.isfinite(arr)):
            msg = 'q holds NaN or infinite values'
            raise KinematicsError(msg)
        return arr

    def fk(self, q: Sequence[float] | np.ndarray, hand: str) -> tuple[np.ndarray, np.ndarray]:
        """World position ``[3]`` and orientation ``[w, x, y, z]`` of ``hand``'s frame at ``q``."""
        fid = self._frames[self._frame_hand(hand)]
        arr = self._check_q(q)
        pin.forwardKinematics(self.model, self.data, arr)
        placement = self.world * pin.updateFramePlacement(self.model, self.data, fid)
        return np.array(placement.translation), matrix_to_quat_wxyz(placement.rotation)

    def jacobian(self, q: Sequence[float] | np.ndarray, hand: str) -> np.ndarray:
        """6 x nq world-aligned Jacobian (linear rows first) of ``hand``'s frame at ``q``."""
        fid = self._frames[self._frame_hand(hand)]
        arr = self._check_q(q)
        jac = np.array(pin.computeFrameJacobian(self.model, self.data, arr, fid,
                                                pin.LOCAL_WORLD_ALIGNED))
        rot = self.world.rotation
        return np.vstack([rot @ jac[:3], rot @ jac[3:]])

    def ik(self, hand: str, pos: Sequence[float] | np.ndarray,
           quat_wxyz: Sequence[float] | np.ndarray | None,
           q0: Sequence[float] | np.ndarray, *, joints: Sequence[str] | None = None,
           max_iterations: int = 100, pos_tolerance: float = 1e-4,
           rot_tolerance: float = 1e-3, rot_weight: float = 0.5, damping: float = 1e-2,
           max_step: float = 0.2) -> IKResult:
        """Joint configuration placing ``hand``'s frame at ``pos`` (and ``quat_wxyz``).

        Damped least squares from ``q0``, only on ``joints`` (default: the chain from the root
        to the hand), clipped to the joint limits. ``quat_wxyz=None`` solves for position only.
        The result's ``success`` is False when the tolerances are not met (an unreachable or
        limit-blocked target); ``q`` is then the closest configuration found.

        Raises:
            KinematicsError: the target position is not 3 finite values.
        """
        fid = self._frames[self._frame_hand(hand)]
        q = np.clip(self._check_q(q0).copy(), self.lower, self.upper)
        idx = self._chains[hand] if joints is None else self.joint_indices(list(joints))
        target, rot_target = self._root_target(pos, quat_wxyz)
        lo, hi = self.lower[idx], self.upper[idx]
        rows = 3 if rot_target is None else 6
        eye = np.eye(rows) * damping ** 2
        best_q, best_cost, best_errs = q.copy(), np.inf, (np.inf, np.inf)
        stall = 0
        iterations = 0
        model, data = self.model, self.data
        for iterations in range(1, max_iterations + 1):
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            placement = pin.updateFramePlacement(model, data, fid)
            err, jac_a, pos_err, rot_err = _ik_error(jac, placement, target, rot_target, idx,
                                                     rot_weight)
            cost = pos_err + rot_weight * rot_err
            if cost < best_cost - 1e-9:
                best_q, best_cost, best_errs = q.copy(), cost, (pos_err, rot_err)
                stall = 0
            else:
                stall += 1
            if pos_err < pos_tolerance and rot_err < rot_tolerance:
                return IKResult(q, True, pos_err, rot_err, iterations)
            if stall >= 8:
                break
            dq = _ik_step(jac_a, err, eye, q[idx], lo, hi, max_step)
            q[idx] = np.clip(q[idx] + dq, lo, hi)
        pos_err, rot_err = best_errs
        ok = pos_err < pos_tolerance and rot_err < rot_tolerance
        return IKResult(best_q, bool(ok), float(pos_err), float(rot_err), iterations)

    def _root_target(self, pos: Sequence[float] | np.ndarray,
                     quat_wxyz: Sequence[float] | np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray | None]:
        """The IK target (position, and rotation matrix unless ``quat_wxyz`` is None) in the
        model's root frame.

        Raises:
            KinematicsError: the target position is not 3 finite values.
        """
        target = np.asarray(pos, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            msg = f'target position must be 3 finite values, got {list(np.ravel(pos))}'
            raise KinematicsError(msg)
        # the target in the model's root frame
        winv = self._world_inv
        target = winv.rotation @ target + winv.translation
        rot_target = None if quat_wxyz is None else winv.rotation @ quat_wxyz_to_matrix(quat_wxyz)
        return target, rot_target


def _ik_error(jac: np.ndarray, placement: Any, target: np.ndarray,
              rot_target: np.ndarray | None, idx: Any,
              rot_weight: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The IK error (position, and the weighted rotation error unless ``rot_target`` is None)
    of the hand's ``placement``, the Jacobian of the joints ``idx`` weighted alike, and the
    position and rotation error norms."""
    e_pos = target - placement.translation
    pos_err = float(np.linalg.norm(e_pos))
    if rot_target is None:
        err = e_pos
        rot_err = 0.0
        jac_a = jac[:3, idx]
    else:
        e_rot = pin.log3(rot_target @ placement.rotation.T)
        rot_err = float(np.linalg.norm(e_rot))
        err = np.concatenate([e_pos, rot_weight * e_rot])
        jac_a = jac[:, idx].copy()
        jac_a[3:] *= rot_weight
    return err, jac_a, pos_err, rot_err


def _ik_step(jac_a: np.ndarray, err: np.ndarray, eye: np.ndarray, q: np.ndarray,
             lo: np.ndarray, hi: np.ndarray, max_step: float) -> np.ndarray:
    """One damped least-squares step of the joints at ``q`` (limits ``lo``, ``hi``), at most
    ``max_step`` rad on any joint."""
    dq = jac_a.T @ np.linalg.solve(jac_a @ jac_a.T + eye, err)
    # joints at a limit that the step pushes further out are frozen and the step
    # recomputed without them (else clipping leaves a step that is no descent)
    blocked = ((q <= lo + 1e-9) & (dq < 0)) | ((q >= hi - 1e-9) & (dq > 0))
    if np.any(blocked):
        free = ~blocked
        jac_f = jac_a[:, free]
        dq = np.zeros_like(dq)
        dq[free] = jac_f.T @ np.linalg.solve(jac_f @ jac_f.T + eye, err)
    step = float(np.max(np.abs(dq)))
    if step > max_step:
        dq *= max_step / step
    return dq


def _load(path: str) -> pin.Model:
    try:
        return pin.buildModelFromMJCF(path)
    except Exception as err:  # pinocchio raises plain RuntimeError / ValueError
        msg = f'cannot build a Pinocchio model from {path!r}: {err}'
        raise KinematicsError(msg) from None


def _se3(pose: Sequence[float]) -> pin.SE3:
    bp = np.asarray(pose, dtype=float)
    if bp.shape != (7,):
        msg = f'base_pose must be [x, y, z, qw, qx, qy, qz], got {bp.tolist()}'
        raise KinematicsError(msg)
    return pin.SE3(quat_wxyz_to_matrix(bp[3:]), bp[:3])


def _lock_free_joints(model: pin.Model, base_pose: Sequence[float] | None) -> pin.Model:
    """Lock every free joint; the first one at ``base_pose`` (world pose of its body)."""
    free = [j for j in range(1, model.njoints) if model.joints[j].nq == 7]
    if not free:
        return model
    q_ref = pin.neutral(model)
    if base_pose is not None:
        world = _se3(base_pose)
        joint = free[0]
        rel = model.jointPlacements[joint].inverse() * world
        quat = pin.Quaternion(rel.rotation)
        i = model.idx_qs[joint]
        q_ref[i:i + 7] = np.concatenate([rel.translation, [quat.x, quat.y, quat.z, quat.w]])
    return pin.buildReducedModel(model, free, q_ref)
