"""Set-up time from a clean clone: cold (new venv, empty pip cache) and warm (nothing changed).

The reference is the warm target of the issue: "run again with nothing changed, it finishes in
seconds". Cold set-up downloads every pinned wheel from the package index and builds lfd_msgs.

Run: ``python3.11 benchmarks/bench_setup.py`` (takes a few minutes; uses a temporary directory).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd: list[str], cwd: Path, env: dict[str, str]) -> float:
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-3000:] + proc.stderr[-3000:])
        msg = f'{" ".join(cmd)} failed with exit {proc.returncode}'
        raise SystemExit(msg)
    return elapsed


def main() -> None:
    with tempfile.TemporaryDirectory(prefix='lfd-setup-') as tmp:
        clone = Path(tmp) / 'lfd_ros'
        subprocess.run(['git', 'clone', '-q', str(ROOT), str(clone)], check=True)
        env = dict(os.environ)
        env['PIP_CACHE_DIR'] = str(Path(tmp) / 'pip-cache')  # empty: nothing cached
        env.pop('VIRTUAL_ENV', None)
        cold = timed(['make', 'setup'], clone, env)
        warm = timed(['make', 'setup'], clone, env)
        test = timed([str(clone / '.venv' / 'bin' / 'python'), '-c',
                      'import rclpy, lfd_msgs.msg, lfd_ros'], clone, env)
    print('set-up from a clean clone (make setup):')
    print(f'  cold (new venv, empty pip cache, lfd_msgs built): {cold:7.1f} s')
    print(f'  warm (run again, nothing changed):                {warm:7.1f} s')
    print(f'  import rclpy, lfd_msgs, lfd_ros afterwards:       {test:7.2f} s')
    print(f'  ratio cold/warm: {cold / warm:.0f}x')


if __name__ == '__main__':
    main()
