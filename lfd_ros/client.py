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


#: services whose request can be sent twice without a second effect: reads, and writes that set
#: a state (a second one sets the same state). :func:`call` re-sends these on its own; every
#: other type only with ``resend=True``: StartRecording (a second start is refused, or begins
#: another bag), StopRecording (a second stop is refused), LearnTask (learns again; with an
#: empty task name the second is refused), ResetSim (resets the simulation again) and
#: std_srvs/Trigger (an action of any kind)
RESEND_SAFE = frozenset({
    'lfd_msgs/srv/GetHealth', 'lfd_msgs/srv/ListSkills', 'lfd_msgs/srv/PlanSkill',
    'lfd_msgs/srv/RecognizeTask', 'lfd_msgs/srv/ScoreFeatures', 'lfd_msgs/srv/SegmentBag',
    'lfd_msgs/srv/ReportStatus', 'std_srvs/srv/SetBool',
    'rcl_interfaces/srv/GetParameters', 'rcl_interfaces/srv/GetParameterTypes',
    'rcl_interfaces/srv/DescribeParameters', 'rcl_interfaces/srv/ListParameters',
    'rcl_interfaces/srv/SetParameters'})
#: seconds without a reply after which :func:`call` looks for a server it has not sent to
RESEND_AFTER_S = 1.0
#: requests :func:`call` sends at most for one call (the first and its re-sends)
MAX_ATTEMPTS = 4


def srv_type_name(srv_type: Any) -> str:
    """``'lfd_msgs/srv/GetHealth'`` for the service class ``GetHealth``."""
    return f"{srv_type.__module__.split('.')[0]}/srv/{srv_type.__name__}"


def server_endpoints(node: Any, client: Any) -> frozenset[bytes]:
    """The request readers of ``client``'s service in ``node``'s view of the graph: one per
    server (a killed server's stays until its DDS lease runs out), by endpoint GID; empty
    without a node."""
    if node is None:
        return frozenset()
    name = node.resolve_service_name(client.srv_name)
    infos = node.get_subscriptions_info_by_topic(f'rq{name}Request', no_mangle=True)
    return frozenset(bytes(info.endpoint_gid) for info in infos)


def _withheld(client: Any) -> str:
    """Why a request was not re-sent to a new server (for the timeout's message)."""
    name = srv_type_name(client.srv_type)
    why = ('resend=False' if name in RESEND_SAFE
           else f'{name} is not safe to send twice: pass resend=True to allow it')
    return f'; a new server appeared but the request was not re-sent to it ({why})'


def call(node: Any, client: Any, request: Any, timeout: float = 60.0, *,
         spinner: Any = None, ready_timeout: float | None = None, resend: bool | None = None,
         resend_after: float = RESEND_AFTER_S, max_attempts: int = MAX_ATTEMPTS) -> Any:
    """Call a service with ``client`` (created on ``node``; None: a node of the executor
    ``spinner``): wait for a server, send, wait for the reply; returns the response.

    A killed and respawned server leaves its endpoints in the graph until its DDS lease runs
    out (Fast DDS: 20 s): a request sent before the new server is discovered goes to the dead
    one alone. So, when no reply came within ``resend_after`` s and a server is in the graph
    that was not when the request went out, it is sent again (``max_attempts`` requests at
    most, within the one ``timeout``); the first reply wins, the earliest request's when
    several are there (a server answers in order: a re-sent guarded write's refusal never
    hides the first one's success). A merely slow server is never sent a second request.

    ``resend``: None re-sends the types of :data:`RESEND_SAFE` only; True any type (the
    caller accepts a request arriving twice); False none.

    Raises:
        ClientTimeoutError: no server within ``ready_timeout`` (default ``timeout``), or no reply
            within ``timeout`` (the message says how many requests went out, and when a new
            server appeared that a request was not re-sent to, why).
    """
    spinner = node if spinner is None else spinner
    wait_for(client.service_is_ready, timeout if ready_timeout is None else ready_timeout,
             spinner=spinner, what=f'a server of {client.srv_name}')
    if node is None and hasattr(spinner, 'get_nodes'):     # an executor: its first node's view
        node = next(iter(spinner.get_nodes()), None)
    if resend is None:
        resend = srv_type_name(client.srv_type) in RESEND_SAFE
    sent_to = server_endpoints(node, client)
    futures = [client.call_async(request)]
    sent_at = time.monotonic()
    deadline = sent_at + timeout
    withheld = ''               # why a new server did not get the request (when one appeared)
    next_look = sent_at + resend_after
    try:
        while True:
            done = next((f for f in futures if f.done()), None)
            if done is not None:
                return done.result()
            now = time.monotonic()
            if now > deadline:
                msg = (f'timed out after {timeout:.1f} s waiting for the reply of '
                       f'{client.srv_name} ({len(futures)} request(s) sent){withheld}')
                raise ClientTimeoutError(msg)
            if now >= next_look and len(futures) < max_attempts:
                next_look = now + 0.2
                servers = server_endpoints(node, client)
                if servers - sent_to and client.service_is_ready():
                    if resend:
                        futures.append(client.call_async(request))
                        next_look = time.monotonic() + resend_after
                    else:
                        withheld = _withheld(client)
                    sent_to |= servers
            spin_once(spinner, 0.02)
    finally:
        for future in futures:
            if not future.done():
                client.remove_pending_request(future)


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
