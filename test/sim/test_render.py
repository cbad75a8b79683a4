"""Offscreen videos of recorded demonstrations: decoded frame count, size, motion; bad input."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault('MUJOCO_GL', 'egl')

from lfd_ros.io.bags import bag_info  # noqa: E402
from lfd_ros.sim.errors import SimError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BAG = sorted((ROOT / 'bags' / 'samples' / 'stick_grasp').iterdir())[0]


def _gl_available() -> bool:
    res = subprocess.run([sys.executable, '-c', 'import mujoco; mujoco.Renderer('
                          'mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16)'],
                         capture_output=True, timeout=60)
    return res.returncode == 0


needs_gl = pytest.mark.skipif(not _gl_available(),
                              reason=f'no offscreen GL for MUJOCO_GL={os.environ["MUJOCO_GL"]}')


@needs_gl
def test_mp4_decodes_with_the_expected_frames_and_size(tmp_path: Path) -> None:
    imageio_ffmpeg = pytest.importorskip('imageio_ffmpeg')
    out = tmp_path / 'demo.mp4'
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'render', str(BAG), '--out',
                          str(out), '--fps', '10', '--size', '160', '120'],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    duration = bag_info(BAG).duration_ns / 1e9
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in reader]
    assert tuple(meta['size']) == (160, 120)
    assert abs(len(frames) - duration * 10) <= 1.5, (len(frames), duration)
    # the robot and the stick move: the middle of the demonstration differs from its start
    diff = np.abs(frames[len(frames) // 2].astype(int) - frames[0].astype(int))
    assert (diff.max(axis=2) > 40).mean() > 0.005
    assert not list(tmp_path.glob('.*part*'))


@needs_gl
def test_gif_and_camera_options(tmp_path: Path) -> None:
    from PIL import Image

    from lfd_ros.sim.render import CameraView, render_bag
    out = tmp_path / 'demo.gif'
    r = render_bag(BAG, out, fps=5, width=96, height=64,
                   camera=CameraView((0.4, -0.2, 1.0), 1.0, 180.0, -40.0))
    im = Image.open(out)
    assert im.size == (96, 64)
    total = 0
    for k in range(im.n_frames):           # Pillow merges identical frames: count their time
        im.seek(k)
        total += im.info['duration']
    assert total == pytest.approx(r.frames * 200, abs=200)
    assert r.duration == pytest.approx(bag_info(BAG).duration_ns / 1e9, abs=0.05)


@needs_gl
def test_bad_input(tmp_path: Path) -> None:
    from lfd_ros.sim.render import CameraView, render_bag
    with pytest.raises(SimError, match='expected one of'):
        render_bag(BAG, tmp_path / 'x.avi', width=32, height=32)
    with pytest.raises(SimError, match='even'):
        render_bag(BAG, tmp_path / 'x.mp4', width=33, height=32)
    with pytest.raises(SimError, match='not in the model'):
        render_bag(BAG, tmp_path / 'x.mp4', width=32, height=32,
                   camera=CameraView(name='nope'))
    assert not list(tmp_path.iterdir())
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'render', str(tmp_path / 'no'),
                          '--out', str(tmp_path / 'x.mp4')], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2 and 'not a directory' in res.stderr


@needs_gl
def test_render_track_from_arrays(tmp_path: Path) -> None:
    from lfd_ros.sim.render import StateTrack, render_track
    t = np.array([0.0, 1.0])
    q = np.array([[0.0, 0.0], [0.5, -1.0]])
    track = StateTrack(['R_SHOULDER_P', 'R_ELBOW_P'], t, q, np.array([]), np.zeros((0, 7)),
                       np.array([]), np.zeros((0, 7)))
    r = render_track(track, tmp_path / 'x.webp', fps=10, width=64, height=48)
    assert r.frames == 11 and (tmp_path / 'x.webp').stat().st_size > 0
