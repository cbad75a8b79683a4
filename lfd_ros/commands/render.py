"""``lfd render BAG --out demo.mp4``: a video of a recorded demonstration, rendered offscreen.

The scene is posed from the bag's ``/joint_states`` and object and goal poses at each frame
(:func:`lfd_ros.sim.render.render_bag`); ``.mp4`` (H.264, imageio-ffmpeg), ``.gif`` or ``.webp``
by the suffix of ``--out``. The camera is a free one (``--lookat``, ``--distance``,
``--azimuth``, ``--elevation``) or a camera of the model (``--camera NAME``). Needs an offscreen
GL: ``MUJOCO_GL=egl`` (set by lfd_env.sh) or ``osmesa``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from lfd_ros.commands import CommandError

NAME = 'render'
HELP = 'render a recorded demonstration to a video (MP4, GIF or WebP)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', help='a bag directory')
    parser.add_argument('--out', required=True, help='video file: .mp4, .gif or .webp')
    parser.add_argument('--fps', type=float, default=30.0)
    parser.add_argument('--size', nargs=2, type=int, default=[640, 480], metavar=('W', 'H'))
    parser.add_argument('--robot', help="robot model (default: the bag's)")
    parser.add_argument('--jvrc1-dir', help='jvrc_mj_description checkout (JVRC1 bags)')
    parser.add_argument('--camera', default='', help='a named camera of the model')
    parser.add_argument('--quality', choices=['fast', 'high'], default='fast',
                        help='fast: no antialiasing, shadows or reflections (default)')
    parser.add_argument('--lookat', nargs=3, type=float, default=[0.3, -0.1, 1.1],
                        metavar=('X', 'Y', 'Z'))
    parser.add_argument('--distance', type=float, default=1.6)
    parser.add_argument('--azimuth', type=float, default=200.0)
    parser.add_argument('--elevation', type=float, default=-25.0)


def run(args: argparse.Namespace) -> int:
    import os
    if not Path(args.bag).is_dir():
        raise CommandError(f'bag {args.bag} is not a directory')
    os.environ.setdefault('MUJOCO_GL', 'egl')      # before mujoco is imported
    from lfd_ros.sim.render import CameraView, render_bag
    cam = CameraView(tuple(args.lookat), args.distance, args.azimuth, args.elevation,
                     args.camera)
    t0 = time.perf_counter()
    res = render_bag(args.bag, args.out, robot=args.robot, fps=args.fps, width=args.size[0],
                     height=args.size[1], camera=cam,
                     jvrc1_dir=args.jvrc1_dir or os.environ.get('JVRC1_DIR'),
                     quality=args.quality)
    print(f'{res.path}: {res.frames} frames {res.width}x{res.height} at {res.fps:g} fps '
          f'({res.duration:.1f} s of demonstration) in {time.perf_counter() - t0:.1f} s')
    return 0
