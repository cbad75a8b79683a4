"""The parts of the recorder beside its node (no graph): request limits and bag metadata, the
stamps of serialized messages, the feed into the writer, and the StopRecording answer."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from lfd_msgs.msg import DemoOutcome
from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.core.validation import RequestError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import recorder_requests as requests
from lfd_ros.nodes.recorder_streams import (
    BagFeed,
    cdr_stamp_ns,
    recordable_class,
    stamp_kind,
)

POSE = [0.3, -0.2, 0.81, 1.0, 0.0, 0.0, 0.0]


def test_stamps_of_serialized_messages() -> None:
    assert stamp_kind(PoseStamped) and stamp_kind(Clock) and not stamp_kind(Bool)
    msg = PoseStamped()
    msg.header.stamp = Time(sec=12, nanosec=345)
    assert cdr_stamp_ns(serialize_message(msg)) == 12_000_000_345
    assert cdr_stamp_ns(serialize_message(Clock(clock=Time(sec=3, nanosec=7)))) == \
        3_000_000_007
    assert recordable_class('geometry_msgs/msg/PoseStamped') is PoseStamped
    assert recordable_class('no_such_pkg/msg/Nothing') is None


class _Writer:
    def __init__(self) -> None:
        self.recording = True
        self.put_args: list[tuple[Any, ...]] = []
        self.metadata: dict[str, Any] = {'parameters': {'object_pose': [0.0] * 7,
                                                        'goal_pose': [0.0] * 7}}

    def put(self, topic: str, msgtype: str, stamp: int, data: bytes, seq: int, *,
            source_ns: int | None) -> None:
        self.put_args.append((topic, stamp, seq, source_ns))

    def set_metadata(self, **values: Any) -> None:
        self.metadata.update(values)


def test_bag_feed_stamps() -> None:
    writer, outcomes = _Writer(), []
    feed = BagFeed(writer, use_sim=True, on_outcome=outcomes.append)
    info = {'received_timestamp': 99, 'publication_sequence_number': 5}
    clock = serialize_message(Clock(clock=Time(sec=2, nanosec=0)))
    feed('/clock', 'rosgraph_msgs/msg/Clock', clock, info, True, True)
    feed('/lfd/demo_phase', 'lfd_msgs/msg/DemoPhase', b'x', info)   # unstamped: the clock
    data = serialize_message(DemoOutcome())
    feed(topics.DEMO_OUTCOME, 'lfd_msgs/msg/DemoOutcome', data, info, True)
    assert [a[1] for a in writer.put_args] == [2 * conv.NS, 2 * conv.NS, 2 * conv.NS]
    assert outcomes == [data]
    wall = BagFeed(writer, use_sim=False, on_outcome=outcomes.append)
    wall('/clock', 'rosgraph_msgs/msg/Clock', clock, info, True, True)
    assert writer.put_args[-1] == ('/clock', 99, 5, 2 * conv.NS)
    writer.recording = False
    wall('/clock', 'rosgraph_msgs/msg/Clock', clock, info, True, True)
    assert len(writer.put_args) == 4                        # not recording: nothing


def test_request_limits() -> None:
    request = StartRecording.Request(task='stick_grasp', demo_id='demo_001')
    requests.check_start(request)
    request.parameters.object_pose.position.x = float('nan')
    with pytest.raises(RequestError, match='parameters.object_pose'):
        requests.check_start(request)
    with pytest.raises(RequestError):
        requests.check_start(StartRecording.Request(task='bad name!'))
    outcome = DemoOutcome(demo_id='demo_001', message='ok')
    requests.check_outcome(outcome)
    outcome.max_lift = float('inf')
    with pytest.raises(RequestError, match='max_lift'):
        requests.check_outcome(outcome)


def test_start_and_outcome_metadata() -> None:
    request = StartRecording.Request(task='stick_grasp', notes='n')
    request.parameters.object_pose = conv.array_to_pose(POSE, type(request.parameters.object_pose))
    meta = requests.start_metadata(request, 'demo_003', 'default', ['/b', '/a'])
    assert (meta['task'], meta['demo_id'], meta['robot'], meta['notes']) == \
        ('stick_grasp', 'demo_003', 'default', 'n')
    assert meta['parameters']['object_pose'] == POSE and meta['topics'] == ['/a', '/b']
    assert meta['outcome'] == {}
    outcome = DemoOutcome(success=True, message='placed', max_lift=0.07, place_error=0.01)
    outcome.parameters.goal_pose = conv.array_to_pose(POSE, type(outcome.parameters.goal_pose))
    zeros = {'object_pose': [0.0] * 7, 'goal_pose': [0.0] * 7}
    out, parameters = requests.outcome_metadata(outcome, zeros)
    assert out['success'] is True and out['message'] == 'placed'
    assert parameters is not None and parameters['goal_pose'] == POSE
    assert requests.outcome_metadata(outcome, meta['parameters'])[1] is None   # known: kept
    writer = _Writer()
    log = SimpleNamespace(error=lambda text: errors.append(text))
    errors: list[str] = []

    def bad_hook(_writer: Any) -> dict[str, Any]:
        raise ValueError('no poses')
    requests.close_metadata(writer, outcome, 'SIGTERM', [lambda w: {'perceived': 1}, bad_hook],
                            log)
    assert writer.metadata['outcome']['interrupted'] == 'SIGTERM'
    assert writer.metadata['parameters']['goal_pose'] == POSE
    assert writer.metadata['perceived'] == 1 and 'no poses' in errors[0]


def test_messages() -> None:
    busy = SimpleNamespace(path='/bags/d1', error='')
    assert requests.busy_message(busy) == 'already recording /bags/d1; stop it first'
    busy.error = 'disk full'
    assert 'stopped on an error (disk full)' in requests.busy_message(busy)
    assert requests.started_message(3, '/bags/d1', ['/x'], ['/y: unknown type']) == \
        'recording 3 topics to /bags/d1; no message yet on /x; left out: /y: unknown type'
    assert requests.started_message(3, '/bags/d1', [], []) == 'recording 3 topics to /bags/d1'


def test_stop_recording_response() -> None:
    summary = SimpleNamespace(error='', path='/bags/d1', counts={'/b': 10, '/a': 5},
                              lost={'/a': 2}, published={'/a': 7}, duration=1.5, dropped=0)
    response = conv.stop_recording_response(summary, StopRecording.Response)
    assert response.success
    assert response.message == 'stopped; 15 messages, 2 lost (/a: 2)'
    assert (list(response.topics), list(response.message_counts)) == (['/a', '/b'], [5, 10])
    assert (list(response.lost_counts), list(response.published_counts)) == ([2, 0], [7, 10])
    assert (response.bag_path, response.duration, response.dropped) == ('/bags/d1', 1.5, 0)
    summary.error, summary.lost = 'disk full', {}
    failed = conv.stop_recording_response(summary, StopRecording.Response)
    assert (failed.success, failed.message) == (False, 'disk full')


def test_perception_children_are_reaped_when_they_end() -> None:
    import sys
    import time

    from lfd_ros.nodes.recorder_requests import Children
    children = Children()
    children.start([sys.executable, '-c', 'pass'])
    children.start([sys.executable, '-c', 'import time; time.sleep(30)'])
    quick, slow = children.running
    deadline = time.monotonic() + 30
    while quick.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    children.reap()
    assert children.running == [slow]          # the ended one is reaped (no zombie), not the other
    slow.kill()
    slow.wait()
    children.reap()
    assert children.running == []


def _state(pid: int) -> str:
    from pathlib import Path
    return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]


def _wait_state(pid: int, want: set[str], timeout: float = 10.0) -> str:
    import time
    end = time.monotonic() + timeout
    while (s := _state(pid)) not in want and time.monotonic() < end:
        time.sleep(0.02)
    return s


def test_children_wait_while_recording_and_continue_after() -> None:
    """Children.pause stops the perception children (a recording started), resume continues
    them, and a child started while paused waits too; they are reaped when they end."""
    import sys
    kids = requests.Children()
    sleeper = [sys.executable, '-c', 'import time; time.sleep(1.5)']
    kids.start(sleeper)
    first = kids.running[0]
    kids.pause()
    assert _wait_state(first.pid, {'T'}) == 'T'
    kids.start(sleeper)                  # started during a recording: stopped at once
    second = kids.running[1]
    assert _wait_state(second.pid, {'T'}) == 'T'
    kids.resume()
    assert _wait_state(first.pid, {'S', 'R'}) in {'S', 'R'}
    assert first.wait(timeout=20) == 0 and second.wait(timeout=20) == 0
    kids.reap()
    assert kids.running == []


def test_paused_children_continue_when_the_recorder_dies(tmp_path: Any) -> None:
    """A recorder killed while its children are stopped: they get SIGCONT and finish."""
    import subprocess
    import sys
    done, pid_file = tmp_path / 'done', tmp_path / 'pid'
    subprocess.run(
        [sys.executable, '-c',
         'import os, sys\n'
         'from lfd_ros.nodes import recorder_requests as r\n'
         'k = r.Children()\n'
         f'k.start([sys.executable, "-c", "import time, pathlib; time.sleep(0.5); '
         f'pathlib.Path({str(done)!r}).touch()"])\n'
         'k.pause()\n'
         f'open({str(pid_file)!r}, "w").write(str(k.running[0].pid))\n'
         'os._exit(0)\n'], stdout=subprocess.DEVNULL, timeout=60, check=True)
    pid = int(pid_file.read_text())
    import time
    end = time.monotonic() + 20
    while not done.exists() and time.monotonic() < end:
        time.sleep(0.05)
    assert done.exists(), f'child {pid} never finished'
