"""lfd_ros.client.call against a real server process that is SIGKILLed and restarted, over DDS.

The server is the monitor node (``/lfd/health``, GetHealth). A killed server's endpoints stay in
the client's graph until its DDS lease runs out, so a request sent right after the kill goes to
the dead server alone: ``call`` re-sends it once the respawned server is in the graph (a type of
:data:`lfd_ros.client.RESEND_SAFE`), and does not when re-sending is off.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from typing import Any

import pytest

pytest.importorskip('rclpy')

from conftest import NodeProcess  # noqa: E402

from lfd_ros.client import (  # noqa: E402
    RESEND_SAFE,
    ClientTimeoutError,
    call,
    server_endpoints,
    srv_type_name,
)


def load_factor() -> float:
    """The 1-minute load average per core, at least 1 (deadlines scale with it)."""
    return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))


def test_the_types_not_safe_to_send_twice_are_not_resent_by_default() -> None:
    from std_srvs.srv import SetBool, Trigger

    from lfd_msgs.srv import (
        GetHealth,
        LearnTask,
        ListSkills,
        ResetSim,
        StartRecording,
        StopRecording,
    )
    assert srv_type_name(GetHealth) == 'lfd_msgs/srv/GetHealth'
    assert srv_type_name(SetBool) == 'std_srvs/srv/SetBool'
    for safe in (GetHealth, ListSkills, SetBool):
        assert srv_type_name(safe) in RESEND_SAFE
    for unsafe in (StartRecording, StopRecording, LearnTask, ResetSim, Trigger):
        assert srv_type_name(unsafe) not in RESEND_SAFE


def _kill_and_restart(start: Callable[[], NodeProcess], server: NodeProcess,
                      node: Any, client: Any) -> tuple[NodeProcess, frozenset[bytes]]:
    """SIGKILL ``server`` (its endpoint stays in the graph) and start a new one (which takes a
    second or more to import and appear); the new process and the endpoints before it."""
    before = server_endpoints(node, client)
    assert before, 'no server endpoint in the graph'
    server.stop(signal.SIGKILL)
    return start(), before


def _monitor(start_node: Any, node: Any) -> tuple[Callable[[], NodeProcess], Any, NodeProcess]:
    """A monitor process (the GetHealth server), a client of it on ``node``, answered once;
    the monitor's start function, the client and the process."""
    from lfd_msgs.srv import GetHealth

    from lfd_ros import topics

    def start() -> NodeProcess:
        return start_node('lfd_ros.nodes.monitor')

    client = node.create_client(GetHealth, topics.HEALTH)
    server = start()
    assert call(node, client, GetHealth.Request(), 60 * load_factor()).status.version
    return start, client, server


def test_a_request_to_a_killed_server_is_resent_to_its_respawn(start_node, ros_node) -> None:
    from lfd_msgs.srv import GetHealth

    node = ros_node
    start, client, server = _monitor(start_node, node)
    for _ in range(2):          # the second time two dead servers linger in the graph
        server, before = _kill_and_restart(start, server, node, client)
        # sent at once: only the dead server is in the graph (the new one still imports)
        reply = call(node, client, GetHealth.Request(), 60 * load_factor())
        assert reply.status.version, reply
        assert server_endpoints(node, client) - before, 'answered without a new server?'
        assert server.alive(), server.output()


def test_resend_off_leaves_the_request_with_the_dead_server(start_node, ros_node) -> None:
    from lfd_msgs.srv import GetHealth

    node = ros_node
    start, client, server = _monitor(start_node, node)
    server, before = _kill_and_restart(start, server, node, client)
    with pytest.raises(ClientTimeoutError, match='1 request') as err:
        call(node, client, GetHealth.Request(), 12 * load_factor(), resend=False)
    # the new server was there before the timeout (else the test proved nothing)
    assert 'not re-sent to it (resend=False)' in str(err.value), str(err.value)
    # a new call goes to the new server
    assert call(node, client, GetHealth.Request(), 60 * load_factor()).status.version
    assert server_endpoints(node, client) - before
    assert server.alive(), server.output()
