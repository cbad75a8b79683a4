"""Videos of recorded demonstrations and executions, rendered offscreen (``MUJOCO_GL=egl``).

The scene (robot, table, stick, goal) is rebuilt from the robot config; each frame poses it
kinematically from the recorded state at that instant (the last ``/joint_states``,
``/lfd/object/pose`` and ``/lfd/goal/pose`` at or before the frame time; no physics is run) and
renders it at a free camera (look-at point, distance, azimuth, elevation) or at a camera of the
model. Frames are encoded as MP4 (H.264 through the ffmpeg binary shipped by ``imageio-ffmpeg``)
or as an animated GIF / WebP (Pillow), chosen by the output's suffix.

:func:`render_bag` is the entry point (``lfd render``; for the report); :func:`render_track`
renders states given as arrays (:class:`StateTrack`), e.g. an execution logged without a bag.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from lfd_ros.sim.errors import SimError

FORMATS = ('.mp4', '.gif', '.webp')
#: ``fast``: no multisampling, shadows or reflections (about 10x faster on a software GL);
#: ``high``: MuJoCo's defaults
QUALITIES = ('fast', 'high')


@dataclass(frozen=True)
class CameraView:
    """A free camera (``name`` empty) or a model camera ``name``."""

    lookat: tuple[float, float, float] = (0.3, -0.1, 1.1)
    distance: float = 1.6
    azimuth: float = 200.0
    elevation: float = -25.0
    name: str = ''


@dataclass
class StateTrack:
    """Recorded states in time order: joint names/positions, object and goal poses (wxyz)."""

    joint_names: list[str]
    joint_t: np.ndarray
    joint_q: np.ndarray          # (n, len(joint_names))
    object_t: np.ndarray
    object_pose: np.ndarray      # (m, 7) x y z qw qx qy qz
    goal_t: np.ndarray
    goal_pose: np.ndarray

    @property
    def start(self) -> float:
        return float(self.joint_t[0])

    @property
    def end(self) -> float:
        return float(self.joint_t[-1])


def _last_at(times: np.ndarray, t: float) -> int:
    return max(0, int(np.searchsorted(times, t, side='right')) - 1)


def track_from_bag(bag: str | Path) -> StateTrack:
    """Read the joint states and the object and goal poses of a recorded bag."""
    from lfd_ros.io.bags import read_bag
    from lfd_ros.nodes import conversions as conv  # ROS-free (message attributes only)
    names: list[str] | None = None
    jt, jq, ot, op, gt, gp = [], [], [], [], [], []
    for m in read_bag(bag, topics=['/joint_states', '/lfd/object/pose', '/lfd/goal/pose']):
        t = conv.stamp_to_sec(m.data.header.stamp) or m.timestamp / 1e9
        if m.topic == '/joint_states':
            if names is None:
                names = list(m.data.name)
            if list(m.data.name) != names or len(m.data.position) != len(names):
                continue
            jt.append(t)
            jq.append(np.asarray(m.data.position, float))
        elif m.topic == '/lfd/object/pose':
            ot.append(t)
            op.append(conv.pose_to_array(m.data.pose))
        else:
            gt.append(t)
            gp.append(conv.pose_to_array(m.data.pose))
    if names is None or len(jt) < 2:
        msg = f'bag {bag}: needs /joint_states (at least 2 messages) to render, got {len(jt)}'
        raise SimError(msg)
    order = np.argsort(jt, kind='stable')
    return StateTrack(names, np.asarray(jt)[order], np.asarray(jq)[order],
                      np.asarray(ot), np.asarray(op).reshape(-1, 7),
                      np.asarray(gt), np.asarray(gp).reshape(-1, 7))


class SceneRenderer:
    """Poses the stick-grasp scene of a robot from states and renders frames."""

    def __init__(self, robot: str = 'default', *, width: int = 640, height: int = 480,
                 camera: CameraView | None = None, jvrc1_dir: str | None = None,
                 quality: str = 'fast') -> None:
        from lfd_ros.sim import scene as scene_mod
        from lfd_ros.sim.robots import load_robot
        if width < 16 or height < 16 or width % 2 or height % 2:
            msg = f'video size must be even and >= 16 pixels, got {width} x {height}'
            raise SimError(msg)
        cfg = load_robot(robot, jvrc1_dir=jvrc1_dir)
        self.model = scene_mod.build_model(cfg, scene_mod.scene_config(cfg))
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        if quality not in QUALITIES:
            msg = f'render quality must be one of {list(QUALITIES)}, got {quality!r}'
            raise SimError(msg)
        self.fast = quality == 'fast'
        if self.fast:          # software GL: multisampling and shadows cost 10x the frame
            self.model.vis.quality.offsamples = 0
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._stick = int(m.jnt_qposadr[m.joint(scene_mod.STICK_JOINT).id])
        self._goal = int(m.body_mocapid[m.body(scene_mod.GOAL_BODY).id])
        self.width, self.height = width, height
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as err:  # no GL back end
            msg = f'cannot render offscreen (set MUJOCO_GL=egl or osmesa): {err}'
            raise SimError(msg) from None
        cam = camera or CameraView()
        if cam.name:
            cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cam.name)
            if cid < 0:
                names = [m.camera(i).name for i in range(m.ncam)]
                msg = f'camera {cam.name!r} is not in the model; it has {names}'
                raise SimError(msg)
            self.camera: Any = cid
        else:
            c = mujoco.MjvCamera()
            c.lookat[:] = cam.lookat
            c.distance, c.azimuth, c.elevation = cam.distance, cam.azimuth, cam.elevation
            self.camera = c
        self._qadr: dict[str, int] = {}
        for j in range(m.njnt):
            if int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                      int(mujoco.mjtJoint.mjJNT_SLIDE)):
                self._qadr[m.joint(j).name] = int(m.jnt_qposadr[j])

    def frame(self, joint_names: Sequence[str], q: Sequence[float],
              object_pose: Sequence[float] | None, goal_pose: Sequence[float] | None
              ) -> np.ndarray:
        d = self.data
        for name, value in zip(joint_names, q, strict=False):
            adr = self._qadr.get(name)
            if adr is not None and np.isfinite(value):
                d.qpos[adr] = value
        if object_pose is not None:
            d.qpos[self._stick:self._stick + 7] = object_pose
        if goal_pose is not None:
            d.mocap_pos[self._goal] = goal_pose[:3]
            d.mocap_quat[self._goal] = goal_pose[3:]
        mujoco.mj_kinematics(self.model, d)
        self.renderer.update_scene(d, self.camera)
        if self.fast:
            flags = self.renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        result: np.ndarray = self.renderer.render()
        return result

    def frames(self, track: StateTrack, fps: float) -> Iterator[np.ndarray]:
        n = int(np.floor((track.end - track.start) * fps)) + 1
        for k in range(n):
            t = track.start + k / fps
            i = _last_at(track.joint_t, t)
            obj = track.object_pose[_last_at(track.object_t, t)] if len(track.object_t) else None
            goal = track.goal_pose[_last_at(track.goal_t, t)] if len(track.goal_t) else None
            yield self.frame(track.joint_names, track.joint_q[i], obj, goal)

    def close(self) -> None:
        self.renderer.close()


def write_video(frames: Iterator[np.ndarray], out: str | Path, *, width: int, height: int,
                fps: float) -> int:
    """Encode RGB frames to ``out`` (.mp4, .gif or .webp); returns the frame count."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        msg = f'video format {suffix or "(none)"} of {out}: expected one of {list(FORMATS)}'
        raise SimError(msg)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f'.{out.name}.part{suffix}')
    count = 0
    try:
        if suffix == '.mp4':
            import imageio_ffmpeg
            writer = imageio_ffmpeg.write_frames(
                str(tmp), (width, height), fps=fps, codec='libx264', pix_fmt_in='rgb24',
                pix_fmt_out='yuv420p', macro_block_size=2, quality=None,
                output_params=['-preset', 'veryfast', '-crf', '23'], ffmpeg_log_level='error')
            writer.send(None)
            for f in frames:
                writer.send(np.ascontiguousarray(f))
                count += 1
            writer.close()
        else:
            from PIL import Image
            images = [Image.fromarray(f) for f in frames]
            count = len(images)
            if not images:
                msg = 'no frames to write'
                raise SimError(msg)
            kw: dict[str, Any] = {'save_all': True, 'append_images': images[1:],
                                  'duration': int(round(1000 / fps)), 'loop': 0}
            if suffix == '.webp':
                kw['quality'] = 70
            images[0].save(tmp, **kw)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    return count


@dataclass(frozen=True)
class RenderResult:
    path: Path
    frames: int
    width: int
    height: int
    fps: float
    duration: float       # seconds of demonstration


def render_track(track: StateTrack, out: str | Path, *, robot: str = 'default',
                 fps: float = 30.0, width: int = 640, height: int = 480,
                 camera: CameraView | None = None, jvrc1_dir: str | None = None,
                 quality: str = 'fast') -> RenderResult:
    """Render recorded states (from a bag, or an execution's own log) to a video file."""
    if not fps > 0:
        msg = f'fps must be > 0, got {fps}'
        raise SimError(msg)
    r = SceneRenderer(robot, width=width, height=height, camera=camera, jvrc1_dir=jvrc1_dir,
                      quality=quality)
    try:
        n = write_video(r.frames(track, fps), out, width=width, height=height, fps=fps)
    finally:
        r.close()
    return RenderResult(Path(out), n, width, height, fps, track.end - track.start)


def render_bag(bag: str | Path, out: str | Path, *, robot: str | None = None, fps: float = 30.0,
               width: int = 640, height: int = 480, camera: CameraView | None = None,
               jvrc1_dir: str | None = None, quality: str = 'fast') -> RenderResult:
    """Render a recorded demonstration (or execution) bag to a video file; the robot is the
    bag's (its metadata) unless given."""
    if not fps > 0:
        msg = f'fps must be > 0, got {fps}'
        raise SimError(msg)
    if robot is None:
        from lfd_ros.io.bags import custom_data
        robot = str(custom_data(bag).get('robot') or 'default')
    return render_track(track_from_bag(bag), out, robot=robot, fps=fps, width=width,
                        height=height, camera=camera, jvrc1_dir=jvrc1_dir, quality=quality)
