"""Rendering a recorded demonstration to video offscreen (issue 15's target: a 12 s demonstration
in <= 10 s on the 2 cores).

Renders the first shipped sample demonstration (about 12 s, ``bags/samples/stick_grasp``) to MP4
at 640 x 480 and 30 fps with ``lfd_ros.sim.render.render_bag``, ``--repeat`` times, in this
process (imports excluded; the bag reading, scene set-up, rendering and H.264 encoding included),
at the fast quality (the default); with ``--with-high`` also once at the high quality (MuJoCo's
defaults: 4x multisampling, shadows, reflections; about 10x slower on a software GL).

Run: ``. ./lfd_env.sh && python benchmarks/bench_render.py [--repeat N] [--with-high]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

os.environ.setdefault('MUJOCO_GL', 'egl')

from lfd_ros.sim.render import render_bag  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--with-high', action='store_true', help='also the high quality, once')
    ap.add_argument('--bag', default=str(sorted((ROOT / 'bags/samples/stick_grasp').iterdir())[0]))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'demo.mp4'
        for quality, repeat in (('fast', args.repeat),) + ((('high', 1),) if args.with_high
                                                            else ()):
            walls, cpus = [], []
            for _ in range(repeat):
                t, c = time.perf_counter(), time.process_time()
                r = render_bag(args.bag, out, fps=30, width=640, height=480, quality=quality)
                walls.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
            best = min(walls)
            print(f'render {quality:4s}: {r.duration:.1f} s demonstration -> {r.frames} frames '
                  f'640x480 MP4 ({out.stat().st_size / 1e6:.2f} MB): wall min {best:.2f} s, '
                  f'max {max(walls):.2f} s, process CPU {min(cpus):.2f} s; '
                  f'ratio to the {TARGET_S:.0f} s target {best / TARGET_S:.2f}')
    print('uptime:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())


if __name__ == '__main__':
    main()
