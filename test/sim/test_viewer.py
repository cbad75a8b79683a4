"""MuJoCo's interactive viewer on the simulation, under Xvfb: sim_bridge with viewer:=true opens
and draws the window and keeps publishing; the teleop target is drawn; a mouse perturbation
reaches the physics; without a display: one clear line and a non-zero exit."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import NodeProcess, wait_for

ROOT = Path(__file__).resolve().parents[2]
needs_xvfb = pytest.mark.skipif(shutil.which('Xvfb') is None,
                                reason='Xvfb not installed (Debian package xvfb)')


@pytest.fixture(scope='module')
def display() -> Iterator[str]:
    if shutil.which('Xvfb') is None:
        pytest.skip('Xvfb not installed (Debian package xvfb)')
    number = 50 + os.getpid() % 400
    while Path(f'/tmp/.X11-unix/X{number}').exists():
        number += 1
    proc = subprocess.Popen(['Xvfb', f':{number}', '-screen', '0', '800x600x24', '-nolisten',
                             'tcp'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: Path(f'/tmp/.X11-unix/X{number}').exists(), 20, what='Xvfb')
        yield f':{number}'
    finally:
        proc.terminate()
        proc.wait(10)


PERTURB = r"""
import os, sys, numpy as np, mujoco
from lfd_ros.sim.world import SimWorld
from lfd_ros.sim.viewer import open_viewer
w = SimWorld('default')
v = open_viewer(w)
m, d = w.physics.model, w.physics.data
v.targets['right'] = np.array([0.3, -0.2, 1.2, 1.0, 0.0, 0.0, 0.0])
v.period = 0.0
w.step(50); v.sync()
markers = v.handle.user_scn.ngeom
bid = m.body('stick').id
z0 = float(d.xpos[bid][2])
with v.handle.lock():       # what a Ctrl + right drag on the stick sets: lift it by 20 cm
    p = v.handle.perturb
    p.select, p.active = bid, int(mujoco.mjtPertBit.mjPERT_TRANSLATE)
    p.localpos[:] = 0.0
    p.localmass = float(m.body_subtreemass[bid])
    p.refselpos[:] = d.xpos[bid] + np.array([0.0, 0.0, 0.2])
for _ in range(100):
    v.sync(); w.step(5)
lifted = float(d.xpos[bid][2]) - z0
with v.handle.lock():
    v.handle.perturb.active = 0
v.sync()
print(f'markers={markers} lifted={lifted:.4f} cleared={np.abs(d.xfrc_applied).max():.3g} '
      f'syncs={v.syncs}', flush=True)
os._exit(0)
"""


@needs_xvfb
def test_perturbation_reaches_the_physics_and_targets_are_drawn(display: str) -> None:
    env = dict(os.environ, DISPLAY=display)
    res = subprocess.run([sys.executable, '-c', PERTURB], env=env, capture_output=True,
                         text=True, timeout=180, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-2000:]
    fields = dict(kv.split('=') for kv in res.stdout.split())
    assert int(fields['markers']) == 4             # a sphere and its 3 axes for one target
    assert float(fields['lifted']) > 0.03, res.stdout
    assert float(fields['cleared']) == 0.0         # the drag ended: no force left behind
    assert int(fields['syncs']) >= 100


def _screenshot(display: str, path: Path) -> np.ndarray:
    import imageio_ffmpeg
    from PIL import Image
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), '-loglevel', 'error', '-f', 'x11grab',
                    '-video_size', '800x600', '-i', display, '-frames:v', '1', '-y', str(path)],
                   check=True, timeout=60)
    return np.asarray(Image.open(path).convert('RGB'))


@needs_xvfb
def test_sim_bridge_viewer_opens_draws_and_runs(display: str, tmp_path: Path) -> None:
    pytest.importorskip('rclpy')
    blank = _screenshot(display, tmp_path / 'before.png')
    env = dict(os.environ, DISPLAY=display)
    bridge = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'viewer:=true', '-p', 'rate:=100.0'], tmp_path / 'bridge.log',
                         env=env)
    try:
        wait_for(lambda: 'publishing' in bridge.output() or not bridge.alive(), 120,
                 what='sim_bridge up')
        assert bridge.alive(), bridge.output()[-2000:]
        end = time.monotonic() + 60
        shot = blank
        while time.monotonic() < end:     # the window appears and gets drawn
            time.sleep(1.0)
            shot = _screenshot(display, tmp_path / 'viewer.png')
            if np.abs(shot.astype(int) - blank.astype(int)).max(axis=2).mean() > 10:
                break
        changed = np.abs(shot.astype(int) - blank.astype(int)).max(axis=2) > 10
        assert changed.mean() > 0.15, f'{changed.mean():.2%} of the screen drawn'
        assert shot.reshape(-1, 3).std(axis=0).max() > 10   # a scene, not a flat colour
        assert bridge.alive()
    finally:
        code = bridge.stop()
    assert code in (0, -2, 130), bridge.output()[-2000:]


def test_without_a_display_one_line_and_non_zero_exit(tmp_path: Path) -> None:
    pytest.importorskip('rclpy')
    env = {k: v for k, v in os.environ.items() if k not in ('DISPLAY', 'WAYLAND_DISPLAY')}
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args', '-p',
                          'viewer:=true'], env=env, capture_output=True, text=True, timeout=120,
                         cwd=ROOT)
    assert res.returncode != 0
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'needs a display' in lines[0], res.stderr
