"""Is another lfd graph already running on this ``ROS_DOMAIN_ID``?

Two graphs on one DDS domain mix their topics and services silently (two ``/clock``\\ s, two
recorders answering one ``/lfd/recorder/start``). ``lfd launch`` and ``lfd demo`` (and the
benchmarks, which start graphs through ``lfd launch``) therefore refuse to start a node, with one
line naming the domain and the lfd nodes found (:class:`SharedDomainError`), unless told
``--allow-shared-domain``. Two checks, in this order:

1. **This machine: a lock per domain** (:func:`claim_domain`). Each ``lfd launch`` / ``lfd demo``
   holds an exclusive ``flock`` on ``<tmp>/lfd_ros-domain-<id>.lock`` for its whole life, with
   its pid, its command and its nodes written in the file. The kernel drops the lock when the
   process ends, SIGKILL included, so a stale file never blocks. This check cannot miss, at any
   load: the timed DDS check below missed a running graph on this machine when loaded (once in a
   fresh-clone CI run, with a window of 4 s x load).
2. **The DDS graph**, for graphs on other machines of the network and nodes started some other
   way (``ros2 launch``, a node run by hand): it looks for a short discovery window.

An lfd node is one whose DDS heartbeat (``/lfd/heartbeat/<node>``, :mod:`lfd_ros.nodes.heartbeat`:
every node run by :mod:`lfd_ros.nodes.runtime` has one) is alive: a live process. A node killed
with SIGKILL stays in the ROS graph of other participants until its DDS lease runs out (Fast
DDS: 20 s), but its heartbeat's liveliness lease (0.5 s) runs out at once, so a graph killed a
moment ago is not taken for a running one. Clients of a graph (``lfd record``, a test's client
node) have no heartbeat and are not counted; nor is a node still starting (it has no heartbeat
yet).
"""

from __future__ import annotations

import fcntl
import functools
import json
import os
import tempfile
import time
from pathlib import Path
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


#: where the per-domain locks live (shared by every user of the machine: ``/tmp``)
LOCK_DIR = Path(tempfile.gettempdir())

#: domain -> the descriptor of the lock this process holds (kept open until the process ends)
_claims: dict[int, int] = {}


class SharedDomainError(LfdError):
    """Another lfd graph runs on this process's ROS domain (the message names it)."""


def lock_path(domain: int) -> Path:
    """The lock file of ``domain`` on this machine."""
    return LOCK_DIR / f'lfd_ros-domain-{domain}.lock'


def _holder(fd: int) -> str:
    """Who holds the lock, as its file says (``nodes, started by WHAT, pid N``)."""
    try:
        info = json.loads(os.pread(fd, 65536, 0).decode() or '{}')
        nodes = ', '.join(str(n) for n in info.get('nodes', [])[:8]) or 'nodes starting'
        return f"{nodes}; {info.get('what', 'lfd')}, pid {info.get('pid', '?')}"
    except (OSError, ValueError, AttributeError):
        return 'its lock file unreadable'


def claim_domain(what: str, nodes: list[str], domain: int | None = None) -> str | None:
    """Take this machine's lock on ``domain`` (default: this process's) for the rest of the
    process's life, writing ``what`` and ``nodes`` in it; re-entrant within one process.

    Returns:
        None when this process holds the lock (or the lock directory cannot be written: then
        only the DDS check guards); else the holder, as :func:`_holder` says it.
    """
    domain = domain_id() if domain is None else domain
    if domain in _claims:
        return None
    path = lock_path(domain)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        try:
            fd = os.open(path, os.O_RDONLY)       # another user's lock: readable, lockable
        except OSError:
            return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = _holder(fd)
        os.close(fd)
        return holder
    info = json.dumps({'pid': os.getpid(), 'what': what, 'nodes': list(nodes)}).encode()
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, info, 0)
    except OSError:
        pass                                    # read-only: locked all the same
    _claims[domain] = fd
    return None


def release_domain(domain: int | None = None) -> None:
    """Give this process's lock on ``domain`` back (when its graph has stopped)."""
    fd = _claims.pop(domain_id() if domain is None else domain, None)
    if fd is not None:
        os.close(fd)                            # closing the descriptor drops the flock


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


def _refusal(shown: str, what: str) -> SharedDomainError:
    return SharedDomainError(
        f'another lfd graph runs on ROS_DOMAIN_ID={domain_id()} ({shown}); {what} would mix its '
        'topics with it: stop it, set another ROS_DOMAIN_ID, or pass --allow-shared-domain')


def check_domain(*, allow_shared: bool = False, window: float | None = None,
                 what: str = 'lfd', nodes: list[str] | None = None) -> list[str]:
    """Refuse to start a graph (of ``nodes``) on a domain where lfd nodes already run: this
    machine's lock first (:func:`claim_domain`, held from here on), then the DDS graph
    (:func:`find_lfd_nodes`). Returns the nodes found in the DDS graph (empty when none, or
    when ``allow_shared`` and some were found).

    Raises:
        SharedDomainError: another graph found and not ``allow_shared``; the message (one line)
            names the domain, the nodes (and the holder of the lock) and the ways out.
    """
    holder = claim_domain(what, nodes or [])
    if holder is not None and not allow_shared:
        raise _refusal(holder, what)
    found = find_lfd_nodes(window)
    if found and not allow_shared:
        if holder is None:
            release_domain()
        shown = ', '.join(found[:8]) + (f' and {len(found) - 8} more' if len(found) > 8 else '')
        raise _refusal(shown, what)
    return found
