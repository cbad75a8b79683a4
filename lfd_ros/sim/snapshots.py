"""Offscreen snapshots of the simulation (headless: ``MUJOCO_GL=egl``, or ``osmesa``).

A free camera looks at the table from the front-right; frames are written as PNG files
``<dir>/frame_<n>.png`` (a short video is a ``ffmpeg -i frame_%05d.png`` away).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from lfd_ros.sim.errors import SimError
from lfd_ros.sim.physics import Physics


class Snapshotter:
    """Renders the scene of ``physics`` and saves PNG frames into ``directory``."""

    def __init__(self, physics: Physics, directory: str | Path, *, width: int = 480,
                 height: int = 360, lookat: tuple[float, float, float] = (0.3, -0.1, 1.1),
                 distance: float = 1.6, azimuth: float = 200.0,
                 elevation: float = -25.0) -> None:
        self.physics = physics
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        try:
            self.renderer = mujoco.Renderer(physics.model, height, width)
        except Exception as err:  # no GL back end
            msg = f'cannot render offscreen (set MUJOCO_GL=egl or osmesa): {err}'
            raise SimError(msg) from None
        self.camera = mujoco.MjvCamera()
        self.camera.lookat[:] = lookat
        self.camera.distance, self.camera.azimuth = distance, azimuth
        self.camera.elevation = elevation
        self.count = 0

    def render(self) -> np.ndarray:
        self.renderer.update_scene(self.physics.data, self.camera)
        result: np.ndarray = self.renderer.render()
        return result

    def save(self) -> Path:
        """Render one frame and write it; returns its path."""
        import matplotlib.image as mpimg
        path = self.directory / f'frame_{self.count:05d}.png'
        mpimg.imsave(path, self.render())
        self.count += 1
        return path

    def close(self) -> None:
        self.renderer.close()
