"""The monitor's bookkeeping beside its node (no graph): which node reports it accepts, which one
it forgets when full, each node's status from its report, its heartbeat and discovery, and the
latest sample of a rate window's subscription."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any

from lfd_ros.core import validation as val
from lfd_ros.nodes import conversions as conv

STATES = ('ok', 'warn', 'error')


def refusal(status: Any) -> str | None:
    """Why the report ``status`` (lfd_msgs/NodeStatus) is refused, None when it is accepted: the
    limits of ReportStatus.srv (nothing unbounded is kept) and a known state."""
    if not status.node:
        return 'status.node is empty: name the reporting node'
    try:
        val.check_text(status.node, 'status.node', val.NODE_NAME_MAX)
        if not val.NODE_NAME_PATTERN.fullmatch(status.node):
            raise val.RequestError(f'status.node {status.node[:60]!r} is not a ROS node name')
        val.check_text(status.version, 'status.version', val.VERSION_MAX)
        val.check_text(status.message, 'status.message', val.STATUS_MESSAGE_MAX)
        val.check_text(status.header.frame_id, 'status.header.frame_id', val.NODE_NAME_MAX)
    except val.RequestError as err:
        return str(err)
    if status.state not in STATES:
        return f'status.state is {status.state[:20]!r}; expected one of {STATES}'
    return None


def make_room(reports: dict[str, Any], node: str, expected: Collection[str],
              running: Collection[str]) -> str | None:
    """Make room in ``reports`` for the report of ``node``: when full (``STATUS_NODES_MAX``)
    forget the oldest report of a node that is neither expected nor running. The refusal when
    all are, None when there is room."""
    if node in reports or len(reports) < val.STATUS_NODES_MAX:
        return None
    stale = [n for n in reports if n not in expected and n not in running]
    if not stale:
        return (f"the monitor keeps at most {val.STATUS_NODES_MAX} nodes' "
                'reports and all are expected or running')
    del reports[stale[0]]
    return None


def node_statuses(names: list[str], reports: Mapping[str, Any], running: Collection[str],
                  seen: Collection[str], cls: Any) -> list[Any]:
    """The status (``cls``, lfd_msgs/NodeStatus) of each node of ``names``: its last report, or
    'running' / 'not running'; a node seen in the graph, then gone, is an error whatever it
    reported last."""
    out: list[Any] = []
    for name in names:
        status = reports.get(name)
        if status is None:
            status = conv.node_status(name, 'ok' if name in running else 'error',
                                      'running' if name in running else 'not running', cls)
        elif name not in running and name in seen:  # seen, then gone
            status = conv.node_status(name, 'error',
                                      f'not running (last report: {status.message})',
                                      cls, version=status.version)
        out.append(status)
    return out


def running_nodes(discovered: Collection[str], alive: Mapping[str, bool]) -> set[str]:
    """The nodes running: a heartbeat decides over discovery (``discovered``), which keeps a
    killed node for tens of seconds; ``alive`` maps a node to its heartbeat's liveliness."""
    return ({n for n in discovered if alive.get(n, True)}
            | {n for n, is_alive in alive.items() if is_alive})


def latest_sample(sub: Any) -> tuple[int, int] | None:
    """(publication sequence number, source stamp) of the latest message taken from the raw
    subscription ``sub`` (None: none since the last take)."""
    latest = None
    with sub.handle:
        while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
            latest = taken[1]
    if latest is None:
        return None
    return (int(latest.get('publication_sequence_number', 0)),
            int(latest.get('source_timestamp', 0)))
