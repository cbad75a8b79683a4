"""``lfd teleop keyboard``'s parts without a terminal or a graph: the keys applied to the
teleoperation, the status on a recording's start and stop, the teleoperation's messages."""

from __future__ import annotations

import argparse
import io
from types import SimpleNamespace
from typing import Any

from lfd_ros.commands import teleop
from lfd_ros.core.teleop_input import VelocityCommand

ARGS = argparse.Namespace(speed=0.1, yaw_rate=0.5)


class FakeTeleop:
    def __init__(self) -> None:
        self.calls: list[Any] = []
        self.gripper = False
        self.recording = False
        self.message = ''
        self.last_stop: Any = None

    def command(self, cmd: VelocityCommand) -> None:
        self.calls.append(cmd)

    def toggle_gripper(self) -> bool:
        self.gripper = not self.gripper
        return self.gripper

    def toggle_recording(self) -> None:
        self.calls.append('record')

    def discard_last(self) -> None:
        self.calls.append('discard')


def test_apply_keys() -> None:
    fake, status = FakeTeleop(), teleop.Status()
    assert teleop.apply_keys(['w', 'q', teleop.SPACE, teleop.ENTER, teleop.BACKSPACE, 'x'],
                             fake, status, ARGS)
    assert fake.calls == [VelocityCommand((0.1, 0.0, 0.0), 0.0, True),
                          VelocityCommand((0.0, 0.0, 0.0), 0.5, True), 'record', 'discard']
    assert status.message == 'gripper closed'
    assert teleop.apply_keys([teleop.SPACE], fake, status, ARGS)
    assert status.message == 'gripper open'
    fake.calls.clear()
    assert not teleop.apply_keys(['w', teleop.ESC], fake, status, ARGS)   # Esc: nothing more
    assert fake.calls == []


def test_recording_changed() -> None:
    fake, status, out = FakeTeleop(), teleop.Status(messages=5, dropped=2, duration=3.0), \
        io.StringIO()
    fake.recording = True
    teleop.recording_changed(fake, status, out)
    assert (status.messages, status.dropped, status.duration) == (0, 0, 0.0)
    assert status.started > 0 and status.episode == 1 and out.getvalue() == ''
    fake.recording = False
    fake.last_stop = SimpleNamespace(duration=2.0, message_counts=[100, 20], dropped=1,
                                     topics=['/a', '/b'], bag_path='/bags/x')
    teleop.recording_changed(fake, status, out)
    assert status.rates == '2.0 s, 120 msgs, dropped 1'
    assert out.getvalue() == '\rrecorded /bags/x: 2.0 s dropped 1: /a 50Hz /b 10Hz\x1b[K\n'
    assert status.episode == 2
    fake.last_stop = None                    # a stop that got no answer: the next episode
    teleop.recording_changed(fake, status, out)
    assert status.episode == 3


def test_take_message() -> None:
    fake, status = FakeTeleop(), teleop.Status(episode=3)
    fake.recording = True
    teleop.take_message(fake, status)
    assert status.message == '' and status.recording
    fake.message = 'discarded /bags/x'
    fake.recording = False
    teleop.take_message(fake, status)
    assert status.message == 'discarded /bags/x' and fake.message == ''
    assert status.episode == 2 and not status.recording
    fake.message = 'discarded /bags/y'
    status.episode = 1
    teleop.take_message(fake, status)
    assert status.episode == 1
