"""The sim bridge's loop: step, publish and pace the simulation on one thread.

Everything that touches the world runs here: the services and the liveliness events of other
threads queue their work in the :class:`Inbox`, taken between steps with the commands. The loop
steps ``steps_per_publish`` physics steps, publishes the state and paces to
``real_time_factor`` (:class:`Pacer`; 0: as fast as it can). On divergence it logs the error,
resets the world (the clock kept monotonic) and goes on; it never publishes the bad state.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

import rclpy

from lfd_ros.sim.errors import PhysicsError, SimError

if TYPE_CHECKING:
    from lfd_ros.nodes.runtime import StopRequest
    from lfd_ros.nodes.sim_bridge import SimBridgeNode


class Inbox:
    """Work for the simulation thread, queued by the others."""

    def __init__(self) -> None:
        self._queue: deque[Callable[[], object]] = deque()

    def append(self, fn: Callable[[], object]) -> None:
        self._queue.append(fn)

    def run_pending(self) -> None:
        """Run the queued work (on the simulation thread)."""
        while self._queue:
            self._queue.popleft()()

    def call(self, fn: Callable[[], object], timeout: float = 10.0) -> object:
        """Run ``fn`` on the simulation thread and wait for its result (for services).

        Raises:
            SimError: the loop did not run it within ``timeout`` s; or what ``fn`` raised.
        """
        done = threading.Event()
        box: list[object] = []

        def job() -> None:
            try:
                box.append(fn())
            except Exception as err:  # handed back to the service thread
                box.append(err)
            done.set()
        self._queue.append(job)
        if not done.wait(timeout):
            msg = 'the simulation loop did not answer in time'
            raise SimError(msg)
        if isinstance(box[0], Exception):
            raise box[0]
        return box[0]


class Pacer:
    """Keeps the simulation time ``sim_time()`` at ``rtf`` times the wall time since the last
    :meth:`restart`; far behind (0.5 s), it starts again rather than catch up.

    With ``wait_commands`` (``wait_commands(timeout_s) -> bool``: True when a command is ready)
    and ``on_commands``, the time until the next step is spent waiting for commands rather than
    sleeping: a command that arrives meanwhile is applied at once (``on_commands()``, which
    returns how many it took), not at the next step, and the wait goes on until the step is
    due."""

    def __init__(self, sim_time: Callable[[], float], *,
                 wait_commands: Callable[[float], bool] | None = None,
                 on_commands: Callable[[], int] | None = None) -> None:
        self.sim_time = sim_time
        self.wait_commands = wait_commands
        self.on_commands = on_commands
        self.restart()

    def restart(self) -> None:
        self.wall0, self.sim0 = time.monotonic(), self.sim_time()

    def wait(self, rtf: float) -> None:
        """Sleep until the wall clock catches up with the simulation (``rtf`` 0: never)."""
        if rtf <= 0:
            return
        while True:
            ahead = (self.sim_time() - self.sim0) / rtf - (time.monotonic() - self.wall0)
            if ahead < -0.5:     # far behind wall clock: do not try to catch up
                self.restart()
                return
            if ahead <= 0:
                return
            if self.wait_commands is None or self.on_commands is None:
                time.sleep(ahead)
                return
            if not self.wait_commands(ahead):
                return                  # the step is due
            if not self.on_commands():  # ready but nothing to take: sleep the rest
                time.sleep(max(0.0, ahead - 1e-4))
                return


def _step(bridge: SimBridgeNode, last_good: float) -> bool:
    """Step the physics; on divergence reset the world (False)."""
    try:
        bridge.world.step(bridge.steps_per_publish)
    except PhysicsError as err:
        bridge.diverged += 1
        bridge.get_logger().error(f'{err}; resetting the simulation')
        # MuJoCo may already have reset the state (time 0): keep the clock monotonic
        bridge.offset = max(bridge.offset + bridge.world.time, last_good)
        bridge.world.physics.reset()
        bridge.reset_world(**bridge.reset_args)  # type: ignore[arg-type]
        return False
    return True


def _after_publish(bridge: SimBridgeNode) -> bool:
    """Snapshots, the head camera and the viewer; False when the loop is to end (the viewer
    closed, ``duration`` reached)."""
    now = bridge.sim_time
    if bridge.snapshots is not None and now >= bridge.next_snapshot:
        bridge.snapshots.save()
        bridge.next_snapshot = now + bridge.snapshot_period
    if bridge.head_camera is not None:
        bridge.head_camera.tick(now)
    if bridge.viewer is not None and not bridge.viewer.sync():
        return False            # the viewer window was closed
    return not (bridge.duration > 0 and now >= bridge.duration)


def run(bridge: SimBridgeNode, stop: StopRequest) -> None:
    """Step, publish and pace until ``stop`` (or ``duration``); the runtime spins the
    executor in a background thread meanwhile."""
    state = bridge.state
    state.make_messages()
    pacer = Pacer(lambda: bridge.sim_time, wait_commands=bridge.commands.wait,
                  on_commands=bridge.commands.take)
    state.publish_clock()
    state.publish_state()
    last_good = bridge.sim_time
    next_listen = time.monotonic()
    while not stop.is_set():
        if time.monotonic() >= next_listen:
            state.refresh_listeners()
            next_listen = time.monotonic() + bridge.listen_period
        bridge.drain()
        if bridge.paused:
            time.sleep(0.005)
            pacer.restart()
            continue
        if not _step(bridge, last_good):
            pacer.restart()
            continue
        try:
            state.publish_clock()
            state.publish_state()
        except Exception:
            if not rclpy.ok(context=bridge.context):
                break       # shut down (SIGINT) between the check and the publication
            raise
        last_good = bridge.sim_time
        if not _after_publish(bridge):
            break
        if bridge.repace:
            bridge.repace = False
            pacer.restart()
        pacer.wait(bridge.rtf)
