"""The sim bridge's watch of its trajectory senders (issue 14, node faults).

The heartbeat (:mod:`lfd_ros.nodes.heartbeat`) of each node of ``trajectory_senders`` is
watched: when one dies (SIGKILL too: its lease runs out within about 0.5 s) while a trajectory
it sent runs, the arm holds where it is (:meth:`SenderWatch.lost`) instead of finishing a motion
nobody supervises any more (the trajectory's joints at their measured positions, a gripper
at its command: JTC's hold on a lost goal), within about 1 s (the 0.5 s lease and
``sender_grace``, 0.5 s, for a heartbeat late under load). A heartbeat that comes back within
``sender_grace`` s was late, not dead (a starved process on a loaded machine: seen back within
0.3 s), and changes nothing. The liveliness events come in the executor's thread and are queued
for the simulation loop (no polling, no per-message cost: nothing is ever published on a
heartbeat).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from lfd_ros import topics

#: the node name the ROS graph gives an endpoint whose node it has not discovered yet (rmw)
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


class SenderWatch:
    """The heartbeats of ``senders`` (node names), seen by ``node``; ``inbox`` queues work for
    the simulation loop; ``on_lost(name, held)`` reports a trajectory held for its sender's
    death (``held``: the joints held)."""

    def __init__(self, node: Any, world: Any, senders: list[str], *, grace: float,
                 inbox: Any, on_lost: Callable[[str, list[str]], None]) -> None:
        self.node, self.world, self.senders, self.grace = node, world, senders, grace
        self._inbox, self._on_lost, self._log = inbox, on_lost, node.get_logger()
        # who may have sent the running trajectory: the watched senders publishing on the
        # trajectory topic when it was accepted (DDS does not say which writer sent a sample)
        self.trajectory_from: set[str] = set()
        self._alive: dict[str, bool] = {}
        self.lost_at: dict[str, float] = {}   # a lost heartbeat, in its grace period
        self._subs = [self._watch(name) for name in senders]

    def _watch(self, name: str) -> Any:
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Empty

        from lfd_ros.nodes import heartbeat
        return self.node.create_subscription(
            Empty, topics.heartbeat(name), lambda _msg: None, heartbeat.QOS,
            event_callbacks=SubscriptionEventCallbacks(
                liveliness=lambda event: self.changed(name, event)))

    def changed(self, name: str, event: object) -> None:
        """A liveliness change of ``name``'s heartbeat (in the executor's thread)."""
        alive = getattr(event, 'alive_count', 0) > 0
        was = self._alive.get(name)
        self._alive[name] = alive
        if alive and was is None:
            self._log.info(f'trajectory sender {name}: heartbeat seen')
        if getattr(event, 'alive_count_change', 0) < 0 and not alive:
            self._log.info(f'trajectory sender {name}: heartbeat lost')
            lost = time.monotonic()
            self._inbox.append(lambda: self.lost_at.setdefault(name, lost))
        elif (was is False and getattr(event, 'alive_count_change', 0) > 0
              and getattr(event, 'not_alive_count_change', 0) >= 0):
            # a heartbeat writer that was not there (a late one comes back from
            # not-alive): the sender died and a new one started (a respawn quicker
            # than sender_grace), so its trajectory is orphaned
            def restarted() -> None:
                self.lost_at.pop(name, None)
                self.lost(name)
            self._inbox.append(restarted)

    def senders_of_trajectory(self, publishers: Callable[[], set[str]]) -> set[str]:
        """The watched senders among the ``publishers()`` of the trajectory topic (all
        watched senders when the graph lists none yet: a trajectory arrived, so one
        publishes). With several publishers a trajectory is taken as every watched one's
        (DDS does not say which writer sent a sample). A publisher whose node the graph does
        not name yet (``_NODE_NAME_UNKNOWN_``: its endpoint discovered before its node's
        info, seen 2 s after a respawn) may be any watched sender: all are taken."""
        if not self.senders:
            return set()
        try:
            names = publishers()
        except Exception:  # noqa: BLE001 - a graph query failing must not drop the command
            names = set()
        unnamed = not names or any(not n or n == UNKNOWN_NODE for n in names)
        senders = set(self.senders) if unnamed else names & set(self.senders)
        unseen = sorted(n for n in senders if not self._alive.get(n))
        if unseen:
            self._log.warning(
                f'trajectory from {", ".join(unseen)}, whose heartbeat is not seen yet: its '
                'death is noticed only once it is')
        return senders

    def check(self) -> None:
        """Each lost heartbeat whose grace period is over: back (late) or lost (dead)."""
        now = time.monotonic()
        for name, lost in list(self.lost_at.items()):
            if self._alive.get(name):
                del self.lost_at[name]
                if name in self.trajectory_from and self.world.trajectory.active:
                    self._log.info(f"{name}'s heartbeat was late ({now - lost:.2f} s), "
                                   'not lost: its trajectory goes on')
            elif now - lost >= self.grace:
                del self.lost_at[name]
                self.lost(name)

    def lost(self, name: str) -> None:
        """``name`` lost its heartbeat: hold the arm if its trajectory is running (on the
        simulation thread)."""
        if name not in self.trajectory_from or not self.world.trajectory.active:
            return
        held = self.world.hold_trajectory()
        self.trajectory_from = set()
        self._on_lost(name, held)
