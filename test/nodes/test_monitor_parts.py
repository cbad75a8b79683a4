"""The parts of the monitor beside its node (no graph): report refusals, the full report table,
node statuses from reports, heartbeats and discovery, the latest sample of a rate window."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from lfd_msgs.msg import NodeStatus

from lfd_ros.core import validation as val
from lfd_ros.nodes import monitor_reports as reports


def status(node: str = 'recorder', state: str = 'ok', message: str = 'fine',
           version: str = '1.0') -> NodeStatus:
    return NodeStatus(node=node, state=state, message=message, version=version)


def test_refusal_names_what_is_wrong() -> None:
    assert reports.refusal(status()) is None
    assert 'status.node is empty' in reports.refusal(status(node=''))
    assert 'is not a ROS node name' in reports.refusal(status(node='no spaces'))
    assert 'status.message' in reports.refusal(status(message='x' * (val.STATUS_MESSAGE_MAX + 1)))
    assert reports.refusal(status(state='fine')) == (
        "status.state is 'fine'; expected one of ('ok', 'warn', 'error')")


def test_make_room_forgets_the_oldest_stale_report() -> None:
    table: dict[str, Any] = {f'n{i}': status(f'n{i}') for i in range(val.STATUS_NODES_MAX)}
    assert reports.make_room(table, 'n0', [], []) is None          # an update: no room needed
    assert len(table) == val.STATUS_NODES_MAX
    assert reports.make_room(table, 'new', ['n0'], ['n1']) is None
    assert 'n2' not in table and 'n0' in table and 'n1' in table
    assert len(table) == val.STATUS_NODES_MAX - 1
    table['new'] = status('new')
    everyone = list(table)
    refused = reports.make_room(table, 'other', everyone, [])
    assert refused is not None and 'expected or running' in refused
    assert len(table) == val.STATUS_NODES_MAX
    assert reports.make_room({}, 'a', [], []) is None


def test_node_statuses() -> None:
    table = {'rec': status('rec', 'warn', 'slow', '2.0'), 'gone': status('gone', message='ok')}
    out = reports.node_statuses(['a', 'b', 'gone', 'rec'], table, running={'a', 'rec'},
                                seen={'a', 'gone', 'rec'}, cls=NodeStatus)
    assert [(s.node, s.state, s.message) for s in out] == [
        ('a', 'ok', 'running'), ('b', 'error', 'not running'),
        ('gone', 'error', 'not running (last report: ok)'), ('rec', 'warn', 'slow')]
    assert out[2].version == '1.0' and out[3].version == '2.0'
    # a report of a node never seen in the graph stands
    out = reports.node_statuses(['rec'], table, running=set(), seen=set(), cls=NodeStatus)
    assert out[0].state == 'warn'


def test_running_nodes_heartbeat_decides_over_discovery() -> None:
    assert reports.running_nodes({'a', 'b', 'c'}, {'b': False, 'd': True, 'e': False}) == {
        'a', 'c', 'd'}
    assert reports.running_nodes(set(), {}) == set()


class _Handle:
    def __init__(self, taken: list[Any]) -> None:
        self.taken = taken

    def __enter__(self) -> _Handle:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def take_message(self, _cls: Any, _raw: bool) -> Any:
        return self.taken.pop(0) if self.taken else None


def test_latest_sample_takes_all_and_keeps_the_last() -> None:
    handle = _Handle([(b'1', {'publication_sequence_number': 3, 'source_timestamp': 10}),
                      (b'2', {'publication_sequence_number': 4, 'source_timestamp': 20})])
    sub = SimpleNamespace(handle=handle, msg_type=object)
    assert reports.latest_sample(sub) == (4, 20)
    assert reports.latest_sample(sub) is None
    handle.taken.append((b'3', {}))
    assert reports.latest_sample(sub) == (0, 0)
