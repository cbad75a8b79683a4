"""A thin MuJoCo physics wrapper in the dm_control style: built from a path, a string or a model,
read by name, divergence turned into :class:`~lfd_ros.sim.errors.PhysicsError`.

Task logic (grasp FSM, success checks) stays out of this module.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np

from lfd_ros.sim.errors import PhysicsError

_BAD_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                 mujoco.mjtWarning.mjWARN_BADQPOS)
_BAD_INDEX = np.array([int(w) for w in _BAD_WARNINGS])


class Physics:
    """MjModel + MjData with named reads and divergence checks.

    ``max_qvel`` bounds every joint speed (rad/s, m/s); beyond it, or on NaN, or when MuJoCo
    itself flags bad accelerations, :meth:`step` raises :class:`PhysicsError` (the state is then
    garbage: call :meth:`reset`).
    """

    def __init__(self, model: mujoco.MjModel, *, max_qvel: float = 200.0) -> None:
        self._ids: dict[tuple[int, str], int] = {}
        self.model = model
        self.data = mujoco.MjData(model)
        self.max_qvel = float(max_qvel)
        self._warn0 = self._warnings()
        mujoco.mj_forward(model, self.data)

    @classmethod
    def from_xml_path(cls, path: str | Path, **kwargs: float) -> Physics:
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as err:
            msg = f'cannot load MJCF {path}: {err}'
            raise PhysicsError(msg) from None
        return cls(model, **kwargs)

    @classmethod
    def from_xml_string(cls, xml: str, **kwargs: float) -> Physics:
        try:
            model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as err:
            msg = f'cannot load MJCF string: {err}'
            raise PhysicsError(msg) from None
        return cls(model, **kwargs)

    # ----------------------------------------------------------------- stepping
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def _warnings(self) -> int:
        return int(self.data.warning.number[_BAD_INDEX].sum())

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps; PhysicsError if the state diverges."""
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
        self.check()

    def check(self) -> None:
        """Raise PhysicsError when the state is NaN, too fast, or MuJoCo flagged it.

        A few microseconds: one read of MuJoCo's warning counters, and the fastest joint speed
        and the sum of the positions (NaN or infinite when any of them is).
        """
        warnings = self._warnings()
        if warnings != self._warn0:
            self._warn0 = warnings
            msg = f'simulation diverged at t={self.time:.3f} s (MuJoCo reset a bad state)'
            raise PhysicsError(msg)
        qvel = self.data.qvel
        fastest = float(np.abs(qvel).max()) if qvel.size else 0.0
        if not (math.isfinite(fastest) and math.isfinite(float(self.data.qpos.sum()))):
            msg = f'simulation diverged at t={self.time:.3f} s (NaN in the state)'
            raise PhysicsError(msg)
        if fastest > self.max_qvel:
            dof = int(np.argmax(np.abs(qvel)))
            joint = self.model.joint(int(self.model.dof_jntid[dof])).name
            msg = (f'simulation diverged at t={self.time:.3f} s: joint {joint!r} moves at '
                   f'{qvel[dof]:.1f} (limit {self.max_qvel:g})')
            raise PhysicsError(msg)

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self._warn0 = self._warnings()
        mujoco.mj_forward(self.model, self.data)

    @contextmanager
    def reset_context(self) -> Iterator[Physics]:
        """Reset, let the caller set the state, then recompute derived quantities."""
        mujoco.mj_resetData(self.model, self.data)
        self._warn0 = self._warnings()
        yield self
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------ named reads
    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        key = (int(kind), name)
        cached = self._ids.get(key)
        if cached is not None:
            return cached
        idx = mujoco.mj_name2id(self.model, kind, name)
        if idx < 0:
            label = str(kind).split('mjOBJ_')[-1].lower()
            msg = f'the model has no {label} named {name!r}'
            raise PhysicsError(msg)
        self._ids[key] = int(idx)
        return int(idx)

    def joint_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_JOINT, name)

    def site_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_SITE, name)

    def body_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_BODY, name)

    def sensor_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_SENSOR, name)

    def geom_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_GEOM, name)

    def qpos(self, joint: str) -> float:
        return float(self.data.qpos[self.model.jnt_qposadr[self.joint_id(joint)]])

    def qvel(self, joint: str) -> float:
        return float(self.data.qvel[self.model.jnt_dofadr[self.joint_id(joint)]])

    def sensor(self, name: str) -> np.ndarray:
        i = self.sensor_id(name)
        adr, dim = self.model.sensor_adr[i], self.model.sensor_dim[i]
        return np.array(self.data.sensordata[adr:adr + dim])

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and ``[w, x, y, z]`` orientation of a site."""
        i = self.site_id(name)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[i])
        return np.array(self.data.site_xpos[i]), quat

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        i = self.body_id(name)
        return np.array(self.data.xpos[i]), np.array(self.data.xquat[i])

    def site_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World-frame linear and angular velocity of a site."""
        i = self.site_id(name)
        vel = np.empty(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, i, vel, 0)
        return vel[3:].copy(), vel[:3].copy()
