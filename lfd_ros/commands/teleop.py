"""``lfd teleop keyboard``: drive a hand of the simulated (or real) robot from the terminal.

Keys: w/s = +/-x, a/d = +/-y, r/f = +/-z (world frame, metres), q/e = +/-yaw, space = open/close
the gripper, Enter = start/stop recording (``/lfd/recorder/start`` / ``stop``), Backspace =
discard the last recording, Esc = quit. A key press moves the hand at ``--speed`` for
``--key-hold`` seconds; the terminal's key repeat keeps a held key moving, and the hand stops
``--key-hold`` s after the last press (no run-away). The targets go through
:class:`lfd_ros.nodes.teleop_hand.HandTeleop` (integration at ``--rate`` Hz, workspace
clamping). The status line shows the episode, the time recorded, and the recorder's rates and
drops (its total while recording, its per-topic counts after each stop).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import select
import sys
import time
from dataclasses import dataclass
from typing import Any, TextIO

from lfd_ros.commands import CommandError
from lfd_ros.core.teleop_input import VelocityCommand

NAME = 'teleop'
HELP = 'teleoperate a hand of the robot from the keyboard (needs a running sim_bridge)'

MOVES: dict[str, tuple[int, float]] = {
    'w': (0, 1.0), 's': (0, -1.0), 'a': (1, 1.0), 'd': (1, -1.0), 'r': (2, 1.0), 'f': (2, -1.0)}
YAWS: dict[str, float] = {'q': 1.0, 'e': -1.0}
ENTER, BACKSPACE, ESC, SPACE = 'enter', 'backspace', 'esc', 'space'


def parse_keys(data: bytes) -> list[str]:
    """Terminal bytes -> key names: letters as themselves, ``enter``, ``backspace``, ``esc``,
    ``space``; escape sequences (arrows, function keys) are dropped."""
    keys: list[str] = []
    i = 0
    while i < len(data):
        c = data[i:i + 1]
        if c == b'\x1b':
            if data[i + 1:i + 2] in (b'[', b'O'):        # CSI/SS3 sequence: skip it
                j = i + 2
                while j < len(data) and not (0x40 <= data[j] <= 0x7e):
                    j += 1
                i = j + 1
                continue
            keys.append(ESC)
        elif c in (b'\r', b'\n'):
            keys.append(ENTER)
        elif c in (b'\x7f', b'\x08'):
            keys.append(BACKSPACE)
        elif c == b' ':
            keys.append(SPACE)
        else:
            with contextlib.suppress(UnicodeDecodeError):
                keys.append(c.decode().lower())
        i += 1
    return keys


def key_command(key: str, speed: float, yaw_rate: float) -> VelocityCommand | None:
    """The velocity command of a motion key, None for other keys."""
    if key in MOVES:
        axis, sign = MOVES[key]
        v = [0.0, 0.0, 0.0]
        v[axis] = sign * speed
        return VelocityCommand((v[0], v[1], v[2]), 0.0, True)
    if key in YAWS:
        return VelocityCommand((0.0, 0.0, 0.0), YAWS[key] * yaw_rate, True)
    return None


@dataclass
class Status:
    """What the status line shows."""

    episode: int = 1
    recording: bool = False
    started: float = 0.0
    messages: int = 0
    dropped: int = 0
    duration: float = 0.0
    rates: str = ''
    message: str = ''

    def line(self, now: float, width: int = 200) -> str:
        if self.recording:
            rate = self.messages / self.duration if self.duration > 0 else 0.0
            head = (f'episode {self.episode} REC {now - self.started:5.1f} s | recorder '
                    f'{self.messages} msgs {rate:.0f} msg/s dropped {self.dropped}')
        else:
            head = f'episode {self.episode} idle'
            if self.rates:
                head += f' | last: {self.rates}'
        if self.message:
            head += f' | {self.message}'
        return head[:width]


def per_topic_rates(topics: list[str], counts: list[int], duration: float, dropped: int) -> str:
    """The recorder's per-topic rates of a stopped recording, highest first."""
    if duration <= 0:
        return f'{sum(counts)} msgs, dropped {dropped}'
    pairs = sorted(zip(topics, counts, strict=False), key=lambda p: -p[1])
    body = ' '.join(f'{t} {c / duration:.0f}Hz' for t, c in pairs)
    return f'{duration:.1f} s dropped {dropped}: {body}'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='device', metavar='DEVICE', required=True)
    kb = sub.add_parser('keyboard', help='keys in this terminal (w/s a/d r/f q/e, space, '
                        'Enter, Backspace, Esc)')
    kb.add_argument('--hand', default='right', choices=['right', 'left'])
    kb.add_argument('--task', default='teleop', help='task name of the recordings')
    kb.add_argument('--speed', type=float, default=0.08, help='m/s while a key is held')
    kb.add_argument('--yaw-rate', type=float, default=0.6, help='rad/s while q/e is held')
    kb.add_argument('--key-hold', type=float, default=0.15,
                    help='seconds one key press moves the hand (default 0.15)')
    kb.add_argument('--rate', type=float, default=100.0, help='command rate in Hz')
    kb.add_argument('--robot', default='default', help='robot of the simulation (workspace)')
    kb.add_argument('--wait', type=float, default=10.0,
                    help='seconds to wait for the hand pose from the simulation')


def apply_keys(keys: list[str], teleop: Any, status: Status, args: argparse.Namespace) -> bool:
    """Apply the keys typed to ``teleop`` (a HandTeleop); False on Esc (quit)."""
    if ESC in keys:
        return False
    for key in keys:
        cmd = key_command(key, args.speed, args.yaw_rate)
        if cmd is not None:
            teleop.command(cmd)
        elif key == SPACE:
            value = teleop.toggle_gripper()
            status.message = 'gripper closed' if value else 'gripper open'
        elif key == ENTER:
            teleop.toggle_recording()
        elif key == BACKSPACE:
            teleop.discard_last()
    return True


def recording_changed(teleop: Any, status: Status, out: TextIO) -> None:
    """The recording started (its figures start at 0) or stopped (its per-topic figures on a
    line of their own; the next episode)."""
    if teleop.recording:
        status.started = time.monotonic()
        status.messages = status.dropped = 0
        status.duration = 0.0
        return
    res = teleop.last_stop
    if res is not None:      # the full per-topic figures on a line of their own
        status.rates = (f'{float(res.duration):.1f} s, '
                        f'{sum(int(c) for c in res.message_counts)} msgs, '
                        f'dropped {int(res.dropped)}')
        rates = per_topic_rates(list(res.topics), [int(c) for c in res.message_counts],
                                float(res.duration), int(res.dropped))
        out.write(f'\rrecorded {res.bag_path}: {rates}\x1b[K\n')
    status.episode += 1


def take_message(teleop: Any, status: Status) -> None:
    """Move the teleoperation's message to the status line (a discard goes an episode back)."""
    if teleop.message:
        status.message, teleop.message = teleop.message, ''
        if status.message.startswith('discarded'):
            status.episode = max(1, status.episode - 1)
    status.recording = teleop.recording


def _check_args(args: argparse.Namespace) -> None:
    if args.speed <= 0 or args.key_hold <= 0 or args.rate <= 0 or args.yaw_rate <= 0:
        raise CommandError('--speed, --yaw-rate, --key-hold and --rate must be > 0')
    if not os.isatty(sys.stdin.fileno()):
        raise CommandError('standard input is not a terminal (run it in a terminal)')


def _wait_for_pose(executor: Any, teleop: Any, args: argparse.Namespace) -> None:
    from lfd_ros import topics
    deadline = time.monotonic() + args.wait
    while teleop.pose is None:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise CommandError(f'no hand pose on {topics.hand_pose(args.hand)} after '
                               f'{args.wait:.0f} s (is sim_bridge running?)')


def _key_loop(fd: int, out: TextIO, executor: Any, teleop: Any, status: Status,
              args: argparse.Namespace) -> None:
    """Read keys, spin, redraw the status line every 0.2 s, until Esc or the end of input."""
    last_draw = 0.0
    was_recording = False
    while True:
        ready, _, _ = select.select([fd], [], [], 0.0)
        if ready:
            data = os.read(fd, 64)
            if not data or not apply_keys(parse_keys(data), teleop, status, args):
                break
        executor.spin_once(timeout_sec=0.005)
        if teleop.recording != was_recording:
            recording_changed(teleop, status, out)
            was_recording = teleop.recording
        take_message(teleop, status)
        now = time.monotonic()
        if now - last_draw >= 0.2:
            width = os.get_terminal_size(out.fileno()).columns if out.isatty() else 0
            out.write('\r' + status.line(now, width - 1 if width > 20 else 200) + '\x1b[K')
            out.flush()
            last_draw = now


def _stop_recording(executor: Any, teleop: Any) -> None:
    """Never leave a bag open behind us."""
    if teleop.recording:
        teleop.toggle_recording()
        end = time.monotonic() + 5.0
        while teleop.recording and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)


def run(args: argparse.Namespace) -> int:
    _check_args(args)
    import termios
    import tty

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from lfd_msgs.msg import RecorderStatus

    from lfd_ros import topics
    from lfd_ros.nodes.runtime import freeze_heap
    from lfd_ros.nodes.teleop_hand import HandTeleop, scene_workspace

    workspace = scene_workspace(args.robot, hand=args.hand)
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)   # Ctrl-C: our cleanup
    node = Node('lfd_teleop_keyboard')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    teleop = HandTeleop(node, args.hand, workspace, rate=args.rate, timeout=args.key_hold)
    teleop.task = args.task
    status = Status()

    def on_status(msg: RecorderStatus) -> None:
        status.messages, status.dropped = int(msg.messages), int(msg.dropped)
        status.duration = float(msg.duration)
    node.create_subscription(RecorderStatus, topics.RECORDER_STATUS, on_status, 10)
    freeze_heap()           # no full collection over the model and modules mid-command
    out = sys.stdout
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    code = 0
    try:
        tty.setcbreak(fd)
        out.write(f'lfd teleop keyboard: {args.hand} hand. w/s x, a/d y, r/f z, q/e yaw, '
                  'space gripper, Enter record, Backspace discard, Esc quit\n')
        _wait_for_pose(executor, teleop, args)
        _key_loop(fd, out, executor, teleop, status, args)
    except KeyboardInterrupt:
        code = 130
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        _stop_recording(executor, teleop)
        out.write('\n')
        out.flush()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return code
