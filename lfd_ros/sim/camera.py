r"""The humanoid's head camera, rendered offscreen (the teleoperator's view, as in the paper).

A pinhole camera fixed to a head body (``NECK_P_S`` on the default humanoid): at ``offset`` in
the body frame, looking along the body's +x axis pitched down by ``pitch`` (deg), with vertical
field of view ``fovy``. It is rendered as a MuJoCo free camera placed at that pose every frame,
so the model needs no camera of its own. Intrinsics (square pixels, principal point at the
centre): :math:`f_y = (h / 2) / \tan(\mathrm{fovy} / 2)`, :math:`f_x = f_y`,
:math:`c_x = w / 2`, :math:`c_y = h / 2`; the ROS ``CameraInfo`` of :meth:`HeadCamera.intrinsics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lfd_ros.sim.errors import SimError
from lfd_ros.sim.physics import Physics

HEAD_BODIES = ('NECK_P_S', 'NECK_P_LINK', 'HEAD_LINK', 'head')


@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def k(self) -> list[float]:
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]

    @property
    def p(self) -> list[float]:
        return [self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0]


class HeadCamera:
    """Renders ``width`` x ``height`` RGB frames from the head of the robot in ``physics``."""

    def __init__(self, physics: Physics, *, width: int = 320, height: int = 240,
                 fovy: float = 70.0, body: str = '', offset: tuple[float, float, float] =
                 (0.12, 0.0, 0.06), pitch: float = 35.0) -> None:
        m = physics.model
        names = [body] if body else list(HEAD_BODIES)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        found = [i for i in ids if i >= 0]
        if not found:
            msg = f'no head body for the camera: none of {names} is in the model'
            raise SimError(msg)
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            msg = f'camera size must be 16..4096 pixels, got {width} x {height}'
            raise SimError(msg)
        if not 1.0 <= fovy <= 170.0:
            msg = f'camera fovy must be in [1, 170] deg, got {fovy}'
            raise SimError(msg)
        self.physics = physics
        self.body = found[0]
        self.width, self.height = int(width), int(height)
        self.fovy = float(fovy)
        self.offset = np.asarray(offset, float)
        self.pitch = np.radians(pitch)
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, self.width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, self.height)
        samples, m.vis.quality.offsamples = m.vis.quality.offsamples, 0  # no MSAA: 5x cheaper
        try:
            self.renderer = mujoco.Renderer(m, self.height, self.width)
        except Exception as err:  # no GL back end
            msg = f'cannot render the head camera offscreen (set MUJOCO_GL=egl or osmesa): {err}'
            raise SimError(msg) from None
        finally:
            m.vis.quality.offsamples = samples
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._option = mujoco.MjvOption()

    def intrinsics(self) -> Intrinsics:
        fy = (self.height / 2.0) / np.tan(np.radians(self.fovy) / 2.0)
        return Intrinsics(self.width, self.height, float(fy), float(fy), self.width / 2.0,
                          self.height / 2.0)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera position and unit viewing direction in the world."""
        d = self.physics.data
        rot = d.xmat[self.body].reshape(3, 3)
        pos = d.xpos[self.body] + rot @ self.offset
        forward = rot @ np.array([np.cos(self.pitch), 0.0, -np.sin(self.pitch)])
        return pos, forward / np.linalg.norm(forward)

    def render(self) -> np.ndarray:
        """One RGB frame (``height x width x 3`` uint8) of the current state."""
        pos, fwd = self.pose()
        distance = 1.0
        cam = self.camera
        cam.lookat[:] = pos + distance * fwd
        cam.distance = distance
        cam.azimuth = float(np.degrees(np.arctan2(fwd[1], fwd[0])))
        cam.elevation = float(np.degrees(np.arcsin(np.clip(fwd[2], -1.0, 1.0))))
        m = self.physics.model
        fovy, m.vis.global_.fovy = m.vis.global_.fovy, self.fovy
        try:
            self.renderer.update_scene(self.physics.data, cam, self._option)
            flags = self.renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0      # cheap on a software GL
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            result: np.ndarray = self.renderer.render()
            return result
        finally:
            m.vis.global_.fovy = fovy

    def close(self) -> None:
        self.renderer.close()
