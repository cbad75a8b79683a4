"""The parts of the sim bridge beside its node (no graph): the loop's inbox and pacer, the
slower streams' due test and the trajectory senders' watch."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace
from typing import Any

import pytest

from lfd_ros.nodes.sim_bridge_loop import Inbox, Pacer
from lfd_ros.nodes.sim_bridge_senders import SenderWatch
from lfd_ros.nodes.sim_bridge_state import due
from lfd_ros.sim.errors import SimError


def test_inbox_runs_work_on_the_loop_thread() -> None:
    inbox = Inbox()
    ran: list[str] = []
    inbox.append(lambda: ran.append('a'))
    inbox.run_pending()
    assert ran == ['a']
    answers: list[object] = []
    caller = threading.Thread(target=lambda: answers.append(inbox.call(lambda: 42)))
    caller.start()
    deadline = time.monotonic() + 5.0
    while not answers and time.monotonic() < deadline:
        inbox.run_pending()
        time.sleep(0.001)
    caller.join(5.0)
    assert answers == [42]
    with pytest.raises(SimError, match='did not answer in time'):
        inbox.call(lambda: 1, timeout=0.01)
    inbox.run_pending()            # (the late job runs, nobody waits)

    def boom() -> None:
        raise SimError('refused')
    errors: list[BaseException] = []

    def call() -> None:
        try:
            inbox.call(boom)
        except SimError as err:
            errors.append(err)
    caller = threading.Thread(target=call)
    caller.start()
    while caller.is_alive():
        inbox.run_pending()
        caller.join(0.001)
    assert [str(e) for e in errors] == ['refused']


def test_pacer_keeps_the_real_time_factor() -> None:
    sim = [0.0]
    pacer = Pacer(lambda: sim[0])
    sim[0] = 0.05
    start = time.monotonic()
    pacer.wait(1.0)
    assert time.monotonic() - start >= 0.045          # slept until the wall clock caught up
    sim[0] = 0.06
    start = time.monotonic()
    pacer.wait(0.0)                                    # 0: as fast as it can
    assert time.monotonic() - start < 0.04
    pacer.wall0 -= 10.0                                # far behind: starts again
    pacer.wait(1.0)
    assert pacer.sim0 == 0.06


def test_pacer_applies_a_command_that_arrives_while_it_waits() -> None:
    sim = [0.0]
    ready_at = time.monotonic() + 0.01
    applied: list[float] = []

    def wait_commands(timeout: float) -> bool:      # a command arrives 10 ms into the wait
        if applied:
            time.sleep(timeout)
            return False
        time.sleep(max(0.0, min(timeout, ready_at - time.monotonic())))
        return True

    def on_commands() -> int:
        applied.append(time.monotonic())
        return 1
    pacer = Pacer(lambda: sim[0], wait_commands=wait_commands, on_commands=on_commands)
    sim[0] = 0.05
    start = time.monotonic()
    pacer.wait(1.0)
    end = time.monotonic()
    assert len(applied) == 1
    assert applied[0] - start < 0.03                   # applied when it came, not at the step
    assert end - start >= 0.045                        # and the step still waited its time


def test_pacer_sleeps_when_a_ready_command_yields_nothing() -> None:
    sim = [0.0]
    calls = [0]

    def wait_commands(_timeout: float) -> bool:        # always "ready" (a spurious wake-up)
        calls[0] += 1
        return True
    pacer = Pacer(lambda: sim[0], wait_commands=wait_commands, on_commands=lambda: 0)
    sim[0] = 0.03
    start = time.monotonic()
    pacer.wait(1.0)
    assert calls[0] == 1                               # no busy loop
    assert time.monotonic() - start >= 0.025


def test_due() -> None:
    period = 0.01
    assert due(0.0, 0.0, period)
    assert not due(0.005, 0.01, period)
    assert due(0.01, 0.01, period)
    assert due(0.001, 5.0, period)      # a reset moved the time back: due at once


class _Log:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def info(self, text: str) -> None:
        self.lines.append(text)

    warning = info


def _event(alive: int, change: int, not_alive_change: int = 0) -> Any:
    return SimpleNamespace(alive_count=alive, alive_count_change=change,
                           not_alive_count_change=not_alive_change)


def test_sender_watch_holds_the_trajectory_of_a_dead_sender() -> None:
    log = _Log()
    node = SimpleNamespace(get_logger=lambda: log, create_subscription=lambda *a, **k: None)
    world = SimpleNamespace(trajectory=SimpleNamespace(active=True),
                            hold_trajectory=lambda: ['j1', 'j2'])
    inbox = Inbox()
    held: list[tuple[str, list[str]]] = []
    watch = SenderWatch(node, world, ['skill_server'], grace=0.0, inbox=inbox,
                        on_lost=lambda name, joints: held.append((name, joints)))
    assert watch.senders_of_trajectory(lambda: set()) == {'skill_server'}   # none listed yet
    assert 'not seen yet' in log.lines[-1]
    watch.changed('skill_server', _event(1, 1))
    assert watch.senders_of_trajectory(lambda: {'skill_server', 'other'}) == {'skill_server'}
    assert watch.senders_of_trajectory(lambda: {'other'}) == set()
    # an endpoint the graph has not named yet (seen 2 s after a respawn: the trajectory was
    # then not held when skill_server died) may be the watched sender
    assert watch.senders_of_trajectory(lambda: {'_NODE_NAME_UNKNOWN_'}) == {'skill_server'}
    assert watch.senders_of_trajectory(lambda: {'other', '_NODE_NAME_UNKNOWN_'}) == \
        {'skill_server'}
    watch.trajectory_from = {'skill_server'}
    watch.changed('skill_server', _event(0, -1))     # lost ...
    inbox.run_pending()
    assert 'skill_server' in watch.lost_at
    watch.check()                                     # ... and its grace period is over
    assert held == [('skill_server', ['j1', 'j2'])]
    assert watch.trajectory_from == set()


def test_sender_watch_a_late_heartbeat_changes_nothing() -> None:
    log = _Log()
    node = SimpleNamespace(get_logger=lambda: log, create_subscription=lambda *a, **k: None)
    world = SimpleNamespace(trajectory=SimpleNamespace(active=True),
                            hold_trajectory=lambda: ['j1'])
    inbox = Inbox()
    held: list[Any] = []
    watch = SenderWatch(node, world, ['skill_server'], grace=10.0, inbox=inbox,
                        on_lost=lambda *a: held.append(a))
    watch.changed('skill_server', _event(1, 1))
    watch.trajectory_from = {'skill_server'}
    watch.changed('skill_server', _event(0, -1))
    inbox.run_pending()
    watch.check()                                     # in its grace period
    watch.changed('skill_server', _event(1, 1, -1))   # back: it was late
    inbox.run_pending()
    watch.check()
    assert held == [] and not watch.lost_at
    assert 'was late' in log.lines[-1]
    watch.changed('skill_server', _event(0, -1))
    watch.changed('skill_server', _event(1, 1, 0))   # a new writer: the sender restarted
    inbox.run_pending()
    assert held == [('skill_server', ['j1'])]
    assert watch.senders_of_trajectory(lambda: set()) == {'skill_server'}
    assert SenderWatch(node, world, [], grace=0.0, inbox=inbox,
                       on_lost=lambda *a: None).senders_of_trajectory(lambda: {'x'}) == set()


def test_freeze_heap_takes_the_built_objects_out_of_full_collections() -> None:
    import gc

    from lfd_ros.nodes.runtime import freeze_heap
    keep = [[i] for i in range(50_000)]          # objects alive when the node is built
    try:
        freeze_heap()
        frozen = gc.get_freeze_count()
        assert frozen >= len(keep)
        before = len(gc.get_objects(generation=2))
        assert before < frozen                    # a full collection no longer sees them
    finally:
        gc.unfreeze()
