"""``lfd teleop keyboard`` driven through a pseudo-terminal against a real sim_bridge and recorder
over DDS: keys move the hand in their directions, space toggles the gripper, Enter records (the
status line shows the recorder's rates), Backspace discards, Esc quits."""

from __future__ import annotations

import fcntl
import os
import re
import struct
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from lfd_msgs.msg import GripperState  # noqa: E402

from lfd_ros import topics  # noqa: E402
from lfd_ros.commands.teleop import parse_keys, per_topic_rates  # noqa: E402
from lfd_ros.nodes import conversions as conv  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


class Pty:
    """A command on a pseudo-terminal: type into it, read what it shows."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 40, 160, 0, 0))
        self.master = master
        self.proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, cwd=cwd,
                                     env=dict(os.environ), start_new_session=True)
        os.close(slave)
        self.chunks: list[bytes] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            if not data:
                return
            self.chunks.append(data)

    @property
    def text(self) -> str:
        return b''.join(self.chunks).decode(errors='replace')

    def screen_tail(self, n: int = 2000) -> str:
        return self.text[-n:]

    def type(self, keys: str | bytes) -> None:
        os.write(self.master, keys.encode() if isinstance(keys, str) else keys)

    def close(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        os.close(self.master)
        return int(self.proc.returncode)


class Watcher:
    def __init__(self) -> None:
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(f'teleop_kb_test_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.pose: np.ndarray | None = None
        self.grip: GripperState | None = None
        self.node.create_subscription(PoseStamped, topics.hand_pose('right'),
                                      lambda m: setattr(self, 'pose',
                                                        conv.pose_to_array(m.pose)), 10)
        self.node.create_subscription(GripperState, topics.gripper_state('right'),
                                      lambda m: setattr(self, 'grip', m), 10)

    def spin(self, seconds: float = 0.02) -> None:
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=0.005)
            if time.monotonic() >= end:
                return

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Watcher, Path]]:
    d = Path(tmp_path_factory.mktemp('teleop_kb'))
    bags = d / 'bags'
    procs = [NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'robot:=default', '-p', 'real_time_factor:=1.0',
                          '-p', 'rate:=100.0'], d / 'sim_bridge.log'),
             NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.recorder', '--ros-args',
                          '-p', f'bag_root:={bags}'], d / 'recorder.log')]
    w = Watcher()
    try:
        wait_for(lambda: w.pose is not None, 90, step=w.spin, what='the hand pose')
        yield w, bags
    finally:
        w.close()
        for p in procs:
            p.stop()


def _hold(pty: Pty, w: Watcher, key: str, seconds: float) -> None:
    """Hold a key as a terminal's auto-repeat does (25 presses a second)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pty.type(key)
        w.spin(0.04)
    w.spin(0.4)                                  # the hand settles on the last target


def test_keyboard_drives_the_hand_gripper_and_recorder(graph: tuple[Watcher, Path],
                                                      tmp_path: Path) -> None:
    w, bags = graph
    pty = Pty([sys.executable, '-m', 'lfd_ros.cli', 'teleop', 'keyboard', '--task', 'kb_test'],
              ROOT)
    try:
        wait_for(lambda: 'idle' in pty.text, 60, step=w.spin, what='the status line')
        assert w.pose is not None
        for key, axis, sign in (('w', 0, 1), ('a', 1, 1), ('r', 2, 1), ('s', 0, -1),
                                ('d', 1, -1), ('f', 2, -1)):
            p0 = w.pose.copy()
            _hold(pty, w, key, 0.7)
            d = w.pose[:3] - p0[:3]
            assert sign * d[axis] > 0.02, f'{key}: hand moved {d}'
            others = [abs(d[i]) for i in range(3) if i != axis]
            assert max(others) < 0.6 * abs(d[axis]), f'{key}: hand moved {d}'
        q0 = w.pose[3:].copy()
        _hold(pty, w, 'q', 0.7)
        r = Rotation.from_quat(w.pose[[4, 5, 6, 3]]) * Rotation.from_quat(q0[[1, 2, 3, 0]]).inv()
        assert r.as_rotvec()[2] > 0.15, r.as_rotvec()
        # the gripper toggles
        assert w.grip is not None and w.grip.command < 0.5
        pty.type(' ')
        wait_for(lambda: w.grip is not None and w.grip.command > 0.5, 5, step=w.spin,
                 what='gripper closed')
        pty.type(' ')
        wait_for(lambda: w.grip is not None and w.grip.command < 0.5, 5, step=w.spin,
                 what='gripper open')
        # record: the status line shows the recorder's rate while recording
        pty.type('\r')
        wait_for(lambda: re.search(r'REC .* ([1-9]\d*) msg/s', pty.screen_tail()), 20,
                 step=w.spin, what=f'a recording status with a rate: {pty.screen_tail(300)!r}')
        w.spin(1.0)
        pty.type('\r')
        wait_for(lambda: re.search(r'/joint_states [1-9]\d*Hz', pty.screen_tail()), 20,
                 step=w.spin, what="the recorder's per-topic rates")
        saved = sorted((bags / 'kb_test').glob('kb_test_*'))
        assert len(saved) == 1 and any(saved[0].glob('*.mcap'))
        pty.type(b'\x7f')                            # Backspace: discard it
        wait_for(lambda: 'discarded' in pty.screen_tail(), 10, step=w.spin, what='discarded')
        assert not saved[0].exists()
        pty.type(b'\x1b')
        wait_for(lambda: pty.proc.poll() is not None, 15, step=w.spin, what='exit on Esc')
        assert pty.proc.returncode == 0, pty.text[-2000:]
    finally:
        pty.close()


def test_without_a_terminal_one_line_and_exit_2(tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'teleop', 'keyboard'],
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.strip().count('\n') == 0 and 'not a terminal' in res.stderr


def test_parse_keys() -> None:
    assert parse_keys(b'wa \r\x7f\x1b') == ['w', 'a', 'space', 'enter', 'backspace', 'esc']
    assert parse_keys(b'\x1b[Aw\x1bOPs') == ['w', 's']          # arrows and F1 are dropped
    assert parse_keys(b'W\n') == ['w', 'enter']


def test_per_topic_rates() -> None:
    line = per_topic_rates(['/a', '/joint_states'], [50, 500], 1.0, 3)
    assert line.index('/joint_states 500Hz') < line.index('/a 50Hz') and 'dropped 3' in line
