"""The recorder's requests and bag metadata: the limits of StartRecording and StopRecording, the
metadata a recording starts with and the outcome it ends with, and the repair of the bags of a
recorder that was killed.

Reads message attributes only and builds no message (:mod:`lfd_ros.nodes.conversions` does).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from lfd_ros.core import validation as val
from lfd_ros.nodes.conversions import pose_to_array

POSES = ('object_pose', 'goal_pose')


def check_start(request: Any) -> None:
    """The limits of StartRecording.srv (RequestError), before anything is subscribed."""
    from lfd_ros.sim.robots import available_robots
    val.check_name(request.task, 'task name')
    val.check_name(request.demo_id, 'demo_id', allow_empty=True)
    val.check_text(request.notes, 'notes')
    if request.robot:
        val.check_choice(request.robot, 'robot', available_robots())
    for key in POSES:
        val.check_finite(pose_to_array(getattr(request.parameters, key)), f'parameters.{key}')


def check_outcome(outcome: Any) -> None:
    """The limits of StopRecording.srv's outcome (RequestError)."""
    val.check_name(outcome.demo_id, 'outcome.demo_id', allow_empty=True)
    val.check_text(outcome.message, 'outcome.message')
    val.check_finite([outcome.max_lift, outcome.place_error], 'outcome.max_lift / place_error')
    for key in POSES:
        val.check_finite(pose_to_array(getattr(outcome.parameters, key)),
                         f'outcome.parameters.{key}')


def start_metadata(request: Any, demo_id: str, robot: str, recorded: list[str]
                   ) -> dict[str, Any]:
    """The demonstration metadata a recording of StartRecording ``request`` starts with
    (``robot``: the recorder's, unless the request names one; ``recorded``: its topics)."""
    return {'task': request.task, 'demo_id': demo_id, 'robot': request.robot or robot,
            'notes': request.notes,
            'parameters': {k: pose_to_array(getattr(request.parameters, k)).tolist()
                           for k in POSES},
            'outcome': {}, 'topics': sorted(recorded)}


def outcome_metadata(outcome: Any, known: dict[str, Any]
                     ) -> tuple[dict[str, Any], dict[str, list[float]] | None]:
    """The ``outcome`` metadata of a DemoOutcome, and the task parameters it gives when the
    start request gave none (``known``: the recording's; None: keep them)."""
    meta = {'success': bool(outcome.success), 'message': outcome.message,
            'max_lift': float(outcome.max_lift), 'place_error': float(outcome.place_error)}
    given = {k: pose_to_array(getattr(outcome.parameters, k)).tolist() for k in POSES}
    if any(v != [0.0] * 7 for v in given.values()) and all(
            v == [0.0] * 7 for v in known.values()):
        return meta, given          # the start request had none
    return meta, None


def repair_in_background(bag_root: Any, log: Any, repaired: list[str]) -> None:
    """Repair the bags of a recorder that was killed (recording.json still there) in a
    background thread, once their files stop changing (only those there now: never a bag this
    recorder writes itself); each repaired bag's path is appended to ``repaired``."""
    from lfd_ros.io.repair import interrupted_bags
    found = interrupted_bags(bag_root)
    if found:
        threading.Thread(target=_repair, args=(found, log, repaired.append), name='repair',
                         daemon=True).start()


def _repair(bags: list[Any], log: Any, done: Callable[[str], None]) -> None:
    from lfd_ros.io.repair import repair_interrupted
    for _ in range(30):
        try:
            reports, later, failed = repair_interrupted(bags)
        except OSError as err:
            log.error(f'cannot repair interrupted bags: {err}')
            return
        bags = later
        for report in reports:
            done(str(report.path))
            log.warning(f'repaired the interrupted recording {report.path}: {report.messages} '
                        f'messages kept{"; " + report.truncated if report.truncated else ""}')
        for bag, reason in failed:
            log.error(f'cannot repair the interrupted recording {bag}: {reason}')
        if not later:
            return
        time.sleep(1.0)


def busy_message(writer: Any) -> str:
    """Why StartRecording is refused while ``writer`` has a recording open."""
    if writer.error:
        return (f'the recording to {writer.path} stopped on an error ({writer.error}); call '
                'stop first')
    return f'already recording {writer.path}; stop it first'


def started_message(n_topics: int, path: Any, silent: list[str], problems: list[str]) -> str:
    """StartRecording's message on success: what is recorded, the silent and left-out topics."""
    message = f'recording {n_topics} topics to {path}'
    if silent:
        message += f'; no message yet on {", ".join(silent)}'
    if problems:
        message += f'; left out: {"; ".join(problems)}'
    return message


def close_metadata(writer: Any, outcome: Any, note: str,
                   hooks: list[Callable[[Any], dict[str, Any]]], log: Any) -> None:
    """The metadata a recording ends with: its outcome (and its task parameters when the start
    request had none), the interruption ``note``, and what each stop hook returns (a failing
    hook is logged: it must not lose the bag)."""
    meta: dict[str, Any] = {}
    if outcome is not None:
        meta, parameters = outcome_metadata(outcome, writer.metadata.get('parameters', {}))
        if parameters is not None:
            writer.set_metadata(parameters=parameters)
    if note:
        meta['interrupted'] = note
    writer.set_metadata(outcome=meta)
    for hook in hooks:           # e.g. task parameters perceived from the poses
        try:
            writer.set_metadata(**(hook(writer) or {}))
        except Exception as err:  # noqa: BLE001 - a hook must not lose the bag
            log.error(f'stop hook {hook!r} failed: {err}')


class Children:
    """The recorder's child processes (the perception of each stopped bag), reaped as soon as
    they end (:meth:`reap`, from the status timer): no zombie is left, and the child's CPU is
    counted in the recorder's own (``cutime``) when it ends, not whenever Python next reaps.

    While a recording runs they are stopped (:meth:`pause`, SIGSTOP) and continue when it
    stops (:meth:`resume`): post-stop work takes nothing from a demonstration (a scripted one
    starts a second after the last; a perception takes ~1-2 s of CPU). A child whose recorder
    dies gets SIGCONT (``PR_SET_PDEATHSIG``) and finishes."""

    def __init__(self) -> None:
        self.running: list[subprocess.Popen[bytes]] = []
        self.paused = False

    def start(self, args: list[str]) -> None:
        """Start ``args`` nice'd (no GIL or CPU taken from the next recording).

        Raises:
            OSError: it cannot be started.
        """
        self.running.append(
            subprocess.Popen(args, preexec_fn=_child_setup))  # noqa: S603
        if self.paused:
            self._signal(signal.SIGSTOP)

    def pause(self) -> None:
        """A recording starts: stop the running children until :meth:`resume`."""
        self.paused = True
        self._signal(signal.SIGSTOP)

    def resume(self) -> None:
        """The recording stopped: the children continue."""
        self.paused = False
        self._signal(signal.SIGCONT)

    def _signal(self, sig: signal.Signals) -> None:
        for p in self.running:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    p.send_signal(sig)

    def reap(self) -> None:
        self.running = [p for p in self.running if p.poll() is None]


def _child_setup() -> None:
    """In the child, before exec: nice 10, and SIGCONT when the recorder dies (Linux)."""
    os.nice(10)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGCONT), 0, 0, 0)     # PR_SET_PDEATHSIG = 1


def perceive_later(bag: Any, object_topics: list[str], log: Any, children: Children) -> None:
    """Perceive the bag's task parameters in a child process of ``children`` (nice'd: no GIL
    or CPU taken from the next recording); its warnings go to this node's log output."""
    args = [sys.executable, '-m', 'lfd_ros.io.task_parameters', str(bag)]
    for t in object_topics:
        args += ['--object-topic', t]
    try:
        children.start(args)
    except OSError as err:
        log.warning(f'cannot perceive the task parameters of {bag}: {err}')
