"""Is another lfd graph already running on this ``ROS_DOMAIN_ID``?

Two graphs on one DDS domain mix their topics and services silently (two ``/clock``\\ s, two
recorders answering one ``/lfd/recorder/start``). ``lfd launch`` and ``lfd demo`` (and the
benchmarks, which start graphs through ``lfd launch``) therefore look at the ROS graph for a
short discovery window before they start a node, and refuse with one line naming the domain and
the lfd nodes found (:class:`SharedDomainError`), unless told ``--allow-shared-domain``.

An lfd node is one whose DDS heartbeat (``/lfd/heartbeat/<node>``, :mod:`lfd_ros.nodes.heartbeat`:
every node run by :mod:`lfd_ros.nodes.runtime` has one) is alive: a live process. A node killed
with SIGKILL stays in the ROS graph of other participants until its DDS lease runs out (Fast
DDS: 20 s), but its heartbeat's liveliness lease (0.5 s) runs out at once, so a graph killed a
moment ago is not taken for a running one. Clients of a graph (``lfd record``, a test's client
node) have no heartbeat and are not counted; nor is a node still starting (it has no heartbeat
yet).
"""

from __future__ import annotations

import functools
import os
import time
from typing import Any

from lfd_ros.errors import LfdError

#: the heartbeat topics' prefix (:func:`lfd_ros.topics.heartbeat`)
HEARTBEAT_PREFIX = '/lfd/heartbeat/'

#: seconds the check listens on a quiet machine (Fast DDS on one machine showed the existing
#: participants' topics 1.0-1.4 s after the start, at a load of 3-4 on 2 cores; a heartbeat is
#: alive as soon as its writer is matched); longer in proportion to the load per core, up to
#: :data:`MAX_LOAD_SCALE` times
DISCOVERY_WINDOW_S = 2.5
MAX_LOAD_SCALE = 3.0
#: seconds a live heartbeat may take from its topic's discovery to its writer's match and first
#: liveliness, on a quiet machine (~0.3 s measured), times :func:`load_scale`: the writer's
#: process must take this reader's discovery first. 1.0 s missed a running graph twice in loaded
#: full suites, and 2.0 s in 2 of 6 runs with a CPU-bound competitor: the second ``lfd launch``
#: started beside it.
#: Only a topic whose writer never comes alive (a node killed moments ago) waits it out.
MATCH_S = 4.0
#: a heartbeat counts once alive this many of its leases (a dead writer matched late is never
#: taken for a live one)
CONFIRM_LEASES = 1.5


class SharedDomainError(LfdError):
    """Another lfd graph runs on this process's ROS domain (the message names it)."""


def domain_id() -> int:
    """This process's ROS domain (``ROS_DOMAIN_ID``, 0 when unset or empty)."""
    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    return int(text) if text.isdigit() else 0


def _ignore(_msg: Any) -> None:
    """Nothing is published on a heartbeat."""


def load_scale() -> float:
    """How much longer discovery takes now: the 1-minute load average per core, within
    [1, :data:`MAX_LOAD_SCALE`]."""
    return min(MAX_LOAD_SCALE, max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1)))


def _watch(node: Any, topic: str, changed: Any) -> None:
    """Subscribe ``node`` to the heartbeat ``topic``, ``changed`` taking its liveliness events."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from std_msgs.msg import Empty

    from lfd_ros.nodes.heartbeat import QOS
    node.create_subscription(Empty, topic, _ignore, QOS,
                             event_callbacks=SubscriptionEventCallbacks(liveliness=changed))


def find_lfd_nodes(window: float | None = None) -> list[str]:
    """The lfd nodes with a live heartbeat on this process's domain, seen within ``window``
    seconds (default :data:`DISCOVERY_WINDOW_S` times :func:`load_scale`; returns once one
    has been alive for :data:`CONFIRM_LEASES` leases; an empty list after the whole window).

    Uses a context of its own (initialised and shut down here), so it runs before or beside
    the caller's own rclpy use.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from lfd_ros.nodes.heartbeat import LEASE_S
    confirm_s = CONFIRM_LEASES * LEASE_S
    context = rclpy.Context()
    rclpy.init(context=context)
    alive_since: dict[str, float] = {}      # node -> monotonic time its heartbeat went alive
    try:
        node: Any = Node(f'lfd_domain_check_{os.getpid()}', context=context,
                         enable_rosout=False, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        watched: dict[str, float] = {}     # heartbeat topic -> when it was subscribed

        def changed(event: Any, *, name: str) -> None:
            if event.alive_count > 0:
                alive_since.setdefault(name, time.monotonic())
            else:
                alive_since.pop(name, None)

        def confirmed(now: float) -> list[str]:
            return sorted(n for n, t in alive_since.items() if now - t >= confirm_s)

        try:
            scale = load_scale()
            if window is None:
                window = DISCOVERY_WINDOW_S * scale
            match_s = MATCH_S * scale
            deadline = time.monotonic() + window
            while True:
                for topic, _types in node.get_topic_names_and_types():
                    if topic.startswith(HEARTBEAT_PREFIX) and topic not in watched:
                        watched[topic] = time.monotonic()
                        _watch(node, topic, functools.partial(changed,
                                                              name=topic[len(HEARTBEAT_PREFIX):]))
                now = time.monotonic()
                found = confirmed(now)
                # past the window: done unless a heartbeat is alive and not yet confirmed, or
                # one found late has not had the time to show it is alive
                unsettled = alive_since or any(now - t < match_s for t in watched.values())
                if found or (now > deadline and not unsettled):
                    return found
                if now > deadline + confirm_s + match_s:
                    return confirmed(now)
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown(timeout_sec=0)
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def check_domain(*, allow_shared: bool = False, window: float | None = None,
                 what: str = 'lfd') -> list[str]:
    """Refuse to start a graph on a domain where lfd nodes already run; returns the nodes
    found (empty when none, or when ``allow_shared`` and some were found).

    Raises:
        SharedDomainError: lfd nodes found and not ``allow_shared``; the message (one line)
            names the domain, the nodes and the ways out.
    """
    found = find_lfd_nodes(window)
    if found and not allow_shared:
        shown = ', '.join(found[:8]) + (f' and {len(found) - 8} more' if len(found) > 8 else '')
        msg = (f'another lfd graph runs on ROS_DOMAIN_ID={domain_id()} ({shown}); {what} would '
               'mix its topics with it: stop it, set another ROS_DOMAIN_ID, or pass '
               '--allow-shared-domain')
        raise SharedDomainError(msg)
    return found
