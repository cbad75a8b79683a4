"""``lfd bag info`` and ``lfd bag repair`` as a user runs them (the console entry point)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from lfd_ros.io import bags
from lfd_ros.io.recording import RecordingWriter

JS = 'sensor_msgs/msg/JointState'


class Result:
    def __init__(self, returncode: int, stdout: str, stderr: str) -> None:
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def lfd(*args: str) -> Result:
    """``lfd ARGS`` in this process (the dispatcher of the console script)."""
    import contextlib
    import io

    from lfd_ros.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return Result(code, out.getvalue(), err.getvalue())


def test_console_entry_point(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'bag', 'info',
                          str(tmp_path / 'nope')], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and 'does not exist' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def make_bag(root: Path) -> Path:
    js = bags.message_class(JS)
    writer = RecordingWriter(flush_period=0.05)
    path = writer.start(root / 'stick' / 'stick_000_x', metadata={'task': 'stick'})
    for i in range(50):
        msg = js(header=bags.message_class('std_msgs/msg/Header')(
            stamp=bags.message_class('builtin_interfaces/msg/Time')(sec=1, nanosec=i),
            frame_id=''), name=['a'], position=np.array([float(i)]), velocity=np.zeros(1),
                 effort=np.zeros(1))
        writer.put('/joint_states', JS, 10**9 + i * 10**6, bags.serialize(msg, JS), seq=i + 1)
    writer.stop()
    return path


def test_info_and_repair(tmp_path: Path) -> None:
    bag = make_bag(tmp_path)
    out = lfd('bag', 'info', str(bag))
    assert out.returncode == 0, out.stderr
    assert '/joint_states' in out.stdout and ' 50 ' in out.stdout and '"stick"' in out.stdout
    broken = tmp_path / 'broken' / bag.name
    shutil.copytree(bag, broken)
    (broken / 'metadata.yaml').unlink()
    out = lfd('bag', 'info', str(broken))
    assert out.returncode == 2 and 'lfd bag repair' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    out = lfd('bag', 'repair', str(broken))
    assert out.returncode == 0 and 'repaired, 50 messages' in out.stdout, out.stderr
    out = lfd('bag', 'repair', str(broken))
    assert out.returncode == 0 and 'nothing to repair' in out.stdout
    out = lfd('bag', 'info', '--json', str(broken))
    assert out.returncode == 0 and '"count": 50' in out.stdout


def test_bad_paths(tmp_path: Path) -> None:
    for action in ('info', 'repair'):
        out = lfd('bag', action, str(tmp_path / 'nope'))
        assert out.returncode == 2 and 'does not exist' in out.stderr
    out = lfd('bag', 'repair', str(tmp_path))
    assert out.returncode == 2 and 'no .mcap file' in out.stderr
    out = lfd('bag')
    assert out.returncode == 2 and 'expected an action' in out.stderr


def test_info_prints_achieved_against_expected_rates(tmp_path: Path) -> None:
    """A 1 kHz stream with 5 samples lost in transport: achieved below expected, 5 lost."""
    js = bags.message_class(JS)
    writer = RecordingWriter(flush_period=0.05)
    path = writer.start(tmp_path / 'stick' / 'stick_001_x', metadata={'task': 'stick'})
    for i in range(200):
        if 100 <= i < 105:
            continue
        msg = js(header=bags.message_class('std_msgs/msg/Header')(
            stamp=bags.message_class('builtin_interfaces/msg/Time')(sec=1, nanosec=i * 10**6),
            frame_id=''), name=['a'], position=np.array([float(i)]), velocity=np.zeros(1),
                 effort=np.zeros(1))
        writer.put('/joint_states', JS, 10**9 + i * 10**6, bags.serialize(msg, JS), seq=i + 1,
                   source_ns=10**9 + i * 10**6)
    writer.stop()
    out = lfd('bag', 'info', str(path))
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.strip().startswith('/joint_states'))
    count, achieved, expected, lost = line.split()[1:5]
    assert int(count) == 195 and int(lost) == 5
    assert float(expected) == 1000.0 and float(achieved) < 1000.0
