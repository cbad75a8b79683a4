"""MuJoCo's interactive viewer on a running simulation (``sim_bridge`` with ``viewer:=true``).

:class:`LiveViewer` opens ``mujoco.viewer.launch_passive`` on the world's model and data; the
simulation loop calls :meth:`LiveViewer.sync` between steps (at most ``fps`` times a wall
second): the viewer then shows the current state, draws each hand's teleop target as a
translucent sphere with its frame axes, and writes the mouse perturbations (double-click a body,
Ctrl + right drag) into ``data.xfrc_applied`` at every call, so that the next physics steps
feel them. Closing the
window ends the loop. Without a display :func:`check_display` raises one clear
:class:`ViewerError`.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping

import mujoco
import numpy as np

from lfd_ros.sim.errors import SimError


class ViewerError(SimError):
    """The interactive viewer cannot be opened (no display, no GLFW)."""


def check_display() -> str:
    """The X11/Wayland display to open the viewer on; ViewerError if there is none."""
    display = os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY') or ''
    if not display:
        msg = ('viewer:=true needs a display, but DISPLAY is not set (run on a desktop, '
               'over ssh -X, or under xvfb-run)')
        raise ViewerError(msg)
    return display


TARGET_RGBA = np.array([1.0, 0.25, 0.1, 0.45], dtype=np.float32)


class LiveViewer:
    """A passive MuJoCo viewer synced with the simulation loop."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, fps: float = 60.0,
                 target_radius: float = 0.025) -> None:
        check_display()
        try:
            import mujoco.viewer as mjviewer
            self.handle = mjviewer.launch_passive(model, data, show_left_ui=False,
                                                  show_right_ui=False)
        except Exception as err:  # GLFW cannot open a window on that display
            msg = f'cannot open the MuJoCo viewer on display {check_display()!r}: {err}'
            raise ViewerError(msg) from None
        self.model, self.data = model, data
        with self.handle.lock():     # the snapshots' view: the table and the robot, from the front
            cam = self.handle.cam
            cam.lookat[:] = (0.3, -0.1, 1.1)
            cam.distance, cam.azimuth, cam.elevation = 1.8, 200.0, -25.0
        self.period = 1.0 / fps
        self.radius = target_radius
        self._last = 0.0
        self._perturbing = False
        self.syncs = 0
        #: hand -> last teleop target ``[x, y, z, qw, qx, qy, qz]`` (world), drawn as markers
        self.targets: dict[str, np.ndarray] = {}

    def running(self) -> bool:
        return bool(self.handle.is_running())

    def sync(self, targets: Mapping[str, np.ndarray] | None = None) -> bool:
        """Show the state and the targets (``hand -> [x, y, z, qw, qx, qy, qz]``; default
        :attr:`targets`) if a frame is due; False once the window was closed."""
        targets = self.targets if targets is None else targets
        if not self.handle.is_running():
            return False
        self._perturb()
        now = time.monotonic()
        if now - self._last < self.period:
            return True
        self._last = now
        with self.handle.lock():
            scn = self.handle.user_scn
            scn.ngeom = 0
            for pose in targets.values():
                if scn.ngeom + 4 > scn.maxgeom:
                    break
                pos = np.asarray(pose[:3], float)
                mat = np.eye(3)
                if len(pose) == 7 and np.linalg.norm(pose[3:]) > 1e-6:
                    q = np.asarray(pose[3:], float)
                    mujoco.mju_quat2Mat(mat.reshape(-1), q / np.linalg.norm(q))
                mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                                    np.array([self.radius, 0, 0]), pos, mat.reshape(-1),
                                    TARGET_RGBA)
                scn.ngeom += 1
                for axis in range(3):           # the target frame: x red, y green, z blue
                    rgba = np.array([0, 0, 0, 0.9], dtype=np.float32)
                    rgba[axis] = 1.0
                    g = scn.geoms[scn.ngeom]
                    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3),
                                        np.zeros(3), np.eye(3).reshape(-1), rgba)
                    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.004, pos,
                                         pos + 0.06 * mat[:, axis])
                    scn.ngeom += 1
        self.handle.sync()
        self.syncs += 1
        return True

    def _perturb(self) -> None:
        """Apply the mouse perturbation (a spring to the dragged point, as MuJoCo's simulate
        does between steps) to ``xfrc_applied``; cleared when the drag ends."""
        pert = self.handle.perturb
        with self.handle.lock():
            if pert.active and pert.select > 0:
                self.data.xfrc_applied[:] = 0.0
                mujoco.mjv_applyPerturbPose(self.model, self.data, pert, 0)  # mocap bodies
                mujoco.mjv_applyPerturbForce(self.model, self.data, pert)
                self._perturbing = True
            elif self._perturbing:
                self.data.xfrc_applied[:] = 0.0
                self._perturbing = False

    def close(self, timeout: float = 5.0) -> None:
        """Close the window and join MuJoCo's viewer thread (its render loop, then the
        ``simulate.destroy()``), up to ``timeout`` s: the process must never reach its exit
        handlers (``glfw.terminate``) while that daemon thread still renders (GLXBadDrawable,
        SIGSEGV at exit)."""
        import threading
        with contextlib.suppress(Exception):  # the window is already gone
            self.handle.close()
        for thread in threading.enumerate():
            if '_launch_internal' in thread.name and thread is not threading.current_thread():
                thread.join(timeout)


def open_viewer(world: object) -> LiveViewer:
    """A :class:`LiveViewer` on a :class:`lfd_ros.sim.world.SimWorld` (sim_bridge's hook)."""
    physics = world.physics  # type: ignore[attr-defined]
    return LiveViewer(physics.model, physics.data)
