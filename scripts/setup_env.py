#!/usr/bin/env python3
"""Set up the lfd_ros environment: a venv with ROS 2 Jazzy from PyPI, lfd_msgs and lfd_ros.

Steps, each skipped when its inputs have not changed since the last run (stamps in .venv/):

1. create ``.venv`` with Python 3.11 (the ``ros-jazzy-*`` wheels are built for CPython 3.11 only);
2. install ``requirements.txt`` (every package pinned; installed with ``--no-deps``);
3. rewrite ``/opt/python/cp311-cp311`` — the Python prefix of the machine that built the wheels,
   named in their CMake exports and ament index — to this venv's paths, inside the venv only;
4. build ``msg_defs/`` (the ament_cmake package ``lfd_msgs``) with plain CMake and install it into
   the venv;
5. install this package (``lfd_ros``) into the venv, editable, and link its console scripts
   (installed to ``lib/lfd_ros/`` as ament_python wants) into the venv's ``bin/``;
6. write ``lfd_env.sh``, the environment script to source.

Nothing outside the checkout is changed. Run with the Python that should host the venv:
``python3.11 scripts/setup_env.py`` (``make setup`` does that).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / '.venv'
BUILD = ROOT / 'build' / 'lfd_msgs'
WHEEL_PREFIX = '/opt/python/cp311-cp311'
REQUIRED = (3, 11)


def fail(msg: str) -> None:
    """Stop with one readable line."""
    print(f'setup: error: {msg}', file=sys.stderr)
    sys.exit(1)


def say(msg: str) -> None:
    print(f'setup: {msg}', flush=True)


def digest(*paths: Path) -> str:
    """Hash the content of files and directory trees (sorted), for the skip stamps."""
    h = hashlib.sha256()
    for path in paths:
        files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def stamp_ok(name: str, value: str) -> bool:
    stamp = VENV / f'.lfd-stamp-{name}'
    return stamp.exists() and stamp.read_text() == value


def stamp_write(name: str, value: str) -> None:
    (VENV / f'.lfd-stamp-{name}').write_text(value)


def run(cmd: list[str], *, log: Path, what: str, env: dict[str, str] | None = None,
        cwd: Path | None = None) -> None:
    """Run a step with its output in a log file; on failure print the step and the log's tail."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open('w') as fh:
        proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=cwd)
    if proc.returncode != 0:
        tail = log.read_text(errors='replace').strip().splitlines()[-15:]
        sys.stderr.write('\n'.join(tail) + '\n')
        fail(f'{what} failed (exit {proc.returncode}); full log: {log}')


def venv_python() -> Path:
    return VENV / 'bin' / 'python'


def check_python() -> None:
    if sys.version_info[:2] != REQUIRED:
        found = '.'.join(map(str, sys.version_info[:3]))
        fail(f'lfd_ros needs CPython 3.11 (the ros-jazzy-* wheels are cp311 only); '
             f'this is Python {found} at {sys.executable}: run "python3.11 scripts/setup_env.py" '
             f'or "make setup PYTHON=/path/to/python3.11"')


def create_venv() -> None:
    py = venv_python()
    if py.exists():
        out = subprocess.run([str(py), '-c', 'import sys; print(sys.version_info[:2])'],
                             capture_output=True, text=True)
        if out.returncode == 0 and out.stdout.strip() == str(REQUIRED):
            return
        say('existing .venv is broken or not Python 3.11: recreating it')
        shutil.rmtree(VENV)
    say(f'creating .venv with {sys.executable}')
    run([sys.executable, '-m', 'venv', str(VENV)], log=ROOT / 'build' / 'venv.log',
        what='creating the venv')


def install_requirements() -> None:
    req = ROOT / 'requirements.txt'
    value = digest(req)
    if stamp_ok('requirements', value):
        return
    say('installing pinned packages from requirements.txt (ROS 2 Jazzy wheels, mujoco, pin, ...)')
    log = ROOT / 'build' / 'pip-requirements.log'
    cmd = [str(venv_python()), '-m', 'pip', 'install', '--no-deps', '--disable-pip-version-check',
           '-r', str(req)]
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open('w') as fh:
        proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        text = log.read_text(errors='replace')
        missing = [ln for ln in text.splitlines()
                   if 'No matching distribution' in ln or 'Could not find a version' in ln]
        if missing:
            fail(f'a pinned wheel cannot be found on the package index: {missing[0].strip()} '
                 f'(needs PyPI access and Linux x86_64/aarch64 with CPython 3.11); log: {log}')
        sys.stderr.write('\n'.join(text.strip().splitlines()[-10:]) + '\n')
        fail(f'installing requirements.txt failed (exit {proc.returncode}); log: {log}')
    fix_wheel_prefix()
    stamp_write('requirements', value)


def fix_wheel_prefix() -> None:
    """Point the wheels' CMake exports and ament index entries at this venv (idempotent)."""
    out = subprocess.run(
        [str(venv_python()), '-c',
         'import sysconfig, json; print(json.dumps([sysconfig.get_paths()["include"],'
         ' sysconfig.get_paths()["purelib"]]))'],
        capture_output=True, text=True, check=True)
    import json
    include, purelib = json.loads(out.stdout)
    replacements = [
        (f'{WHEEL_PREFIX}/include/python3.11', include),
        (f'{WHEEL_PREFIX}/lib/python3.11/site-packages', purelib),
        (WHEEL_PREFIX, str(VENV)),
    ]
    share = VENV / 'share'
    if not share.is_dir():
        fail(f'{share} is missing: the ROS 2 wheels did not install their share/ tree')
    changed = 0
    for path in share.rglob('*'):
        if not path.is_file() or path.suffix in {'.pyc', '.so', '.a', '.png'}:
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        if WHEEL_PREFIX not in text:
            continue
        for old, new in replacements:
            text = text.replace(old, new)
        path.write_text(text)
        changed += 1
    if changed:
        say(f'pointed {changed} CMake/ament files from {WHEEL_PREFIX} to .venv')


def ros_env() -> dict[str, str]:
    env = dict(os.environ)
    env['VIRTUAL_ENV'] = str(VENV)
    env['PATH'] = f'{VENV / "bin"}{os.pathsep}{env.get("PATH", "")}'
    env['AMENT_PREFIX_PATH'] = str(VENV)
    env['CMAKE_PREFIX_PATH'] = str(VENV)
    return env


def build_msgs() -> None:
    src = ROOT / 'msg_defs'
    value = digest(src, ROOT / 'requirements.txt')
    if stamp_ok('lfd_msgs', value):
        return
    say('building lfd_msgs (msg_defs/) with CMake; about a minute on 2 cores')
    BUILD.mkdir(parents=True, exist_ok=True)
    env = ros_env()
    cmake = str(VENV / 'bin' / 'cmake')
    run([cmake, str(src), f'-DCMAKE_INSTALL_PREFIX={VENV}',
         f'-DPython3_EXECUTABLE={venv_python()}',
         '-DCMAKE_BUILD_TYPE=Release', '-DBUILD_TESTING=OFF', '-Wno-dev'],
        log=BUILD / 'configure.log', what='configuring lfd_msgs', env=env, cwd=BUILD)
    jobs = str(os.cpu_count() or 2)
    run([cmake, '--build', '.', '--parallel', jobs], log=BUILD / 'build.log',
        what='building lfd_msgs', env=env, cwd=BUILD)
    run([cmake, '--install', '.'], log=BUILD / 'install.log', what='installing lfd_msgs',
        env=env, cwd=BUILD)
    stamp_write('lfd_msgs', value)


def install_package() -> None:
    value = digest(ROOT / 'setup.py', ROOT / 'setup.cfg', ROOT / 'package.xml')
    if stamp_ok('lfd_ros', value):
        return
    say('installing lfd_ros into .venv (editable)')
    run([str(venv_python()), '-m', 'pip', 'install', '--no-deps', '--no-build-isolation',
         '--disable-pip-version-check', '-e', str(ROOT)],
        log=ROOT / 'build' / 'pip-lfd_ros.log', what='installing lfd_ros')
    stamp_write('lfd_ros', value)


def link_scripts() -> None:
    """Put the console scripts on the venv's PATH.

    ``setup.cfg`` installs them to ``lib/lfd_ros/`` (where ``ros2 run lfd_ros <node>`` looks on a
    native install); the venv gets symlinks in ``bin/`` so ``lfd`` and the nodes run by name.
    """
    lib = VENV / 'lib' / 'lfd_ros'
    if not lib.is_dir():
        fail(f'{lib} is missing: installing lfd_ros put no console scripts there')
    for script in sorted(lib.iterdir()):
        link = VENV / 'bin' / script.name
        if link.is_symlink() and link.resolve() == script.resolve():
            continue
        if link.exists() or link.is_symlink():
            link.unlink()
        link.symlink_to(script)


def write_env_script() -> None:
    script = ROOT / 'lfd_env.sh'
    text = f"""# lfd_ros environment (written by scripts/setup_env.py). Source it: . lfd_env.sh
. "{VENV}/bin/activate"
export AMENT_PREFIX_PATH="{VENV}"
export CMAKE_PREFIX_PATH="{VENV}"
export RMW_IMPLEMENTATION="${{RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}}"
export MUJOCO_GL="${{MUJOCO_GL:-egl}}"
"""
    if not script.exists() or script.read_text() != text:
        script.write_text(text)


def check_imports() -> None:
    env = ros_env()
    proc = subprocess.run([str(venv_python()), '-c', 'import rclpy, lfd_msgs.msg, lfd_ros'],
                          capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ['no output'])[-1]
        fail(f'the environment does not import (rclpy, lfd_msgs, lfd_ros): {last}')


def main() -> None:
    check_python()
    (ROOT / 'build').mkdir(exist_ok=True)
    with (ROOT / 'build' / '.setup.lock').open('w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # concurrent `make setup` runs wait for each other
        setup_all()


def setup_all() -> None:
    create_venv()
    install_requirements()
    build_msgs()
    install_package()
    link_scripts()
    write_env_script()
    check_imports()
    say(f'ready: source {ROOT / "lfd_env.sh"}')


if __name__ == '__main__':
    main()
