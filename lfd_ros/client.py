"""The client side of the lfd_ros graph, for the commands, the main job, examples and tests.

One way to wait, call a service, send an action goal and build the latched QoS, instead of a copy
in every caller. Everything spins the caller's node (or executor) while it waits, so callbacks of
that node keep running; every wait has a timeout and raises :class:`ClientTimeoutError` naming what
was waited for.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TypeVar

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lfd_ros.errors import LfdError

T = TypeVar('T')


class ClientTimeoutError(LfdError, TimeoutError):
    """A wait of a client ran out (the message names what it waited for and how long)."""


def latched_qos(depth: int = 1) -> QoSProfile:
    """Transient-local, reliable: the QoS of the graph's latched topics (feature selection,
    graph status, robot description, e-stop): a late subscriber gets the latest sample."""
    return QoSProfile(depth=depth, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      reliability=ReliabilityPolicy.RELIABLE)


def take_latest(sub: Any) -> bytes | None:
    """Take every pending sample of the raw subscription ``sub`` (``raw=True``, on a node no
    executor spins) and return the last one, serialized (None when none was pending): the
    latest-state reader of a stream that is read now and then."""
    latest = None
    while True:
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, True)
        if taken is None:
            return latest
        latest = taken[0]


def spin_once(spinner: Any, timeout_sec: float) -> None:
    """Spin a node or an executor once."""
    if hasattr(spinner, 'spin_once'):
        spinner.spin_once(timeout_sec=timeout_sec)
    else:
        import rclpy
        rclpy.spin_once(spinner, timeout_sec=timeout_sec)


def wait_for(predicate: Callable[[], T], timeout: float, *, spinner: Any = None,
             what: str = 'a condition', step: float = 0.02) -> T:
    """Poll ``predicate`` until it returns a truthy value, spinning ``spinner`` (a node or an
    executor; sleeping without one) between polls.

    Raises:
        ClientTimeoutError: ``timeout`` seconds passed.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout:.1f} s waiting for {what}'
            raise ClientTimeoutError(msg)
        if spinner is None:
            time.sleep(step)
        else:
            spin_once(spinner, step)


def call(node: Any, client: Any, request: Any, timeout: float = 60.0, *,
         spinner: Any = None, ready_timeout: float | None = None) -> Any:
    """Call a service with ``client`` (created on ``node``): wait for a server, send, wait for
    the reply; returns the response.

    Raises:
        ClientTimeoutError: no server within ``ready_timeout`` (default ``timeout``), or no reply
            within ``timeout``.
    """
    spinner = node if spinner is None else spinner
    wait_for(client.service_is_ready, timeout if ready_timeout is None else ready_timeout,
             spinner=spinner, what=f'a server of {client.srv_name}')
    future = client.call_async(request)
    wait_for(future.done, timeout, spinner=spinner, what=f'the reply of {client.srv_name}')
    return future.result()


def send_goal(node: Any, client: Any, goal: Any, *, accept_timeout: float = 30.0,
              feedback: Callable[[Any], None] | None = None, spinner: Any = None) -> Any:
    """Send an action goal and wait until the server accepts or rejects it; returns the goal
    handle (``handle.accepted``).

    Raises:
        ClientTimeoutError: no action server, or no answer, within ``accept_timeout``.
    """
    spinner = node if spinner is None else spinner
    name = getattr(client, '_action_name', 'the action')
    wait_for(client.server_is_ready, accept_timeout, spinner=spinner,
             what=f'the action server {name}')
    future = client.send_goal_async(goal, feedback_callback=feedback)
    return wait_for(lambda: future.done() and future.result(), accept_timeout, spinner=spinner,
                    what=f'the goal to be accepted by {name}')


def goal_result(node: Any, handle: Any, timeout: float, *, spinner: Any = None,
                cancel_if: Callable[[], bool] | None = None) -> Any:
    """Wait for an accepted goal's result (``.status``, ``.result``); ``cancel_if`` is polled
    and, once true, the goal is cancelled (the result then follows the cancel).

    Raises:
        ClientTimeoutError: no result within ``timeout``.
    """
    spinner = node if spinner is None else spinner
    future = handle.get_result_async()
    cancelled = False

    def done() -> bool:
        nonlocal cancelled
        if cancel_if is not None and not cancelled and cancel_if():
            handle.cancel_goal_async()
            cancelled = True
        return future.done()

    wait_for(done, timeout, spinner=spinner, what='the result of the goal')
    return future.result()
