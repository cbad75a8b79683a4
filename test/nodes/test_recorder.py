"""The recorder node over real DDS: start/stop, a lossless 1 kHz burst, signals, bad requests."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import wait_for

from lfd_ros import topics
from lfd_ros.client import call as client_call
from lfd_ros.io.bags import bag_info, custom_data, read_bag
from lfd_ros.io.errors import BagError
from lfd_ros.io.repair import repair_bag

rclpy = pytest.importorskip('rclpy')

N_BURST = 1000


class Client:
    """Publisher of a JointState stream plus service clients of the recorder, in the test."""

    def __init__(self, node: Any) -> None:
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState

        from lfd_msgs.msg import RecorderStatus
        from lfd_msgs.srv import StartRecording, StopRecording

        self.node = node
        self.pub = node.create_publisher(JointState, topics.JOINT_STATES, QoSProfile(depth=2000))
        self.start_cli = node.create_client(StartRecording, topics.RECORDER_START)
        self.stop_cli = node.create_client(StopRecording, topics.RECORDER_STOP)
        self.status: list[Any] = []
        node.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self.status.append, 10)
        self.StartRecording, self.StopRecording = StartRecording, StopRecording
        self.msg = JointState()
        self.msg.name = [f'J{i}' for i in range(44)]
        self.msg.position = [0.0] * 44
        self.msg.velocity = [0.0] * 44
        self.msg.effort = [0.0] * 44

    def spin(self) -> None:
        rclpy.spin_once(self.node, timeout_sec=0.02)

    def ready(self, timeout: float = 20.0) -> None:
        wait_for(lambda: self.start_cli.service_is_ready() and self.stop_cli.service_is_ready(),
                 timeout, step=self.spin, what='the recorder services')

    def call(self, client: Any, request: Any, timeout: float = 20.0) -> Any:
        return client_call(self.node, client, request, timeout)

    def start(self, task: str = 'stick', demo_id: str = '', **fields: Any) -> Any:
        req = self.StartRecording.Request(task=task, demo_id=demo_id, **fields)
        return self.call(self.start_cli, req)

    def stop(self, **fields: Any) -> Any:
        return self.call(self.stop_cli, self.StopRecording.Request(**fields))

    def burst(self, n: int = N_BURST, rate: float = 1000.0, *,
              at: tuple[int, Callable[[], object]] | None = None) -> None:
        """Publish ``n`` JointState messages at ``rate`` Hz (paced by a monotonic clock).

        ``at = (k, action)`` runs ``action`` just before message ``k`` is published.
        """
        t0 = time.monotonic()
        for k in range(n):
            if at is not None and k == at[0]:
                at[1]()
            while time.monotonic() < t0 + k / rate:
                pass
            self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(k * 1_000_000,
                                                                              10**9)
            self.msg.position[0] = float(k)
            self.pub.publish(self.msg)

    def wait_recorded(self, n: int, timeout: float = 20.0) -> Any:
        def done() -> Any:
            return next((s for s in reversed(self.status) if s.recording and s.messages >= n),
                        None)
        return wait_for(done, timeout, step=self.spin, what=f'{n} messages in the status')


def start_recorder(start_node: Callable[..., Any], root: Path, *extra: str) -> Any:
    return start_node('lfd_ros.nodes.recorder', '--ros-args', '-p', f'bag_root:={root}',
                      '-p', 'status_period:=0.1', *extra)


@pytest.fixture
def client(ros_node: Any) -> Client:
    return Client(ros_node)


def joint_positions(bag: Path) -> list[float]:
    return [m.data.position[0] for m in read_bag(bag, topics=[topics.JOINT_STATES])]


def test_start_stop_burst_is_lossless(start_node: Callable[..., Any], client: Client,
                                      tmp_path: Path) -> None:
    from geometry_msgs.msg import Pose

    from lfd_msgs.msg import DemoOutcome, TaskParameters

    rec = start_recorder(start_node, tmp_path)
    client.ready()
    params = TaskParameters(object_pose=Pose(), goal_pose=Pose())
    params.object_pose.position.x = 0.4
    params.goal_pose.orientation.w = 1.0
    res = client.start('stick', notes='burst', parameters=params, robot='jvrc1')
    assert res.success, res.message
    bag = Path(res.bag_path)
    assert bag.parent == tmp_path / 'stick' and bag.name.startswith('stick_000_')
    client.burst()
    client.wait_recorded(N_BURST)
    res = client.stop(outcome=DemoOutcome(success=True, message='placed', place_error=0.01))
    assert res.success, res.message
    counts = dict(zip(res.topics, res.message_counts, strict=False))
    assert counts[topics.JOINT_STATES] == N_BURST
    assert res.dropped == 0
    assert 0.5 < res.duration < 5.0
    assert joint_positions(bag) == [float(k) for k in range(N_BURST)]
    info = bag_info(bag)
    assert info.topics[topics.JOINT_STATES] == ('sensor_msgs/msg/JointState', N_BURST)
    meta = custom_data(bag)
    assert meta['task'] == 'stick' and meta['demo_id'] == '000' and meta['robot'] == 'jvrc1'
    assert meta['parameters']['object_pose'][0] == pytest.approx(0.4)
    assert meta['parameters']['goal_pose'][3] == pytest.approx(1.0)
    assert meta['outcome']['success'] is True and meta['outcome']['message'] == 'placed'
    assert meta['notes'] == 'burst'
    assert not (bag / 'recording.json').exists()
    # the next demonstration takes the next index
    res = client.start('stick')
    assert res.success and Path(res.bag_path).name.startswith('stick_001_')
    assert client.stop().success
    assert rec.alive()


def test_bad_requests(start_node: Callable[..., Any], client: Client, tmp_path: Path) -> None:
    rec = start_recorder(start_node, tmp_path)
    client.ready()
    res = client.stop()
    assert not res.success and 'not recording' in res.message
    for bad in ('', 'two words', '../escape', 'a/b'):
        res = client.start(bad)
        assert not res.success and 'task name' in res.message, (bad, res.message)
    res = client.start('stick', demo_id='bad id')
    assert not res.success and 'demo_id' in res.message
    res = client.start('stick', demo_id='7')
    assert res.success, res.message
    again = client.start('stick')
    assert not again.success and 'already recording' in again.message
    assert client.stop().success
    assert not list(tmp_path.glob('*/*/*.tmp'))
    assert rec.alive()


def test_unwritable_bag_root_is_reported(start_node: Callable[..., Any], client: Client,
                                         tmp_path: Path) -> None:
    blocker = tmp_path / 'not_a_dir'
    blocker.write_text('a file where the bag root should be')
    rec = start_recorder(start_node, blocker / 'bags')
    client.ready()
    res = client.start('stick')
    assert not res.success and 'not_a_dir' in res.message
    wait_for(lambda: any(s.error for s in client.status), 10.0, step=client.spin,
             what='the error in the status')
    assert rec.alive()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_the_bag(start_node: Callable[..., Any], client: Client,
                               tmp_path: Path, sig: int) -> None:
    rec = start_recorder(start_node, tmp_path)
    client.ready()
    res = client.start('stick')
    assert res.success, res.message
    client.burst(500)
    client.wait_recorded(500)
    assert rec.stop(sig) == 0, rec.output()
    bag = Path(res.bag_path)
    assert joint_positions(bag) == [float(k) for k in range(500)]
    meta = custom_data(bag)
    assert meta['task'] == 'stick'
    assert meta['outcome']['interrupted'] == signal.Signals(sig).name


def test_sigkill_loses_at_most_a_second_and_repairs(start_node: Callable[..., Any],
                                                    client: Client, tmp_path: Path) -> None:
    rec = start_recorder(start_node, tmp_path, '-p', 'flush_period:=0.5')
    client.ready()
    res = client.start('stick', demo_id='k1', notes='to be killed')
    assert res.success, res.message
    bag = Path(res.bag_path)
    client.burst(N_BURST)
    client.wait_recorded(N_BURST)
    t_received = time.monotonic()
    # the recorder promises every received message on disk within 1 s (its flush period <= 1 s)
    wait_for(lambda: time.monotonic() > t_received + 1.0, 2.0, what='one flush period')
    rec.stop(signal.SIGKILL)
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagError):
        bag_info(bag)
    report = repair_bag(bag)
    assert report.repaired
    assert report.topics[topics.JOINT_STATES] == N_BURST
    assert joint_positions(bag) == [float(k) for k in range(N_BURST)]
    meta = custom_data(bag)
    assert meta['demo_id'] == 'k1' and meta['notes'] == 'to be killed'
    assert meta['recording']['repaired'] is True
    assert not repair_bag(bag).repaired  # now readable: nothing to do


def test_sigkill_mid_stream_loses_at_most_a_second(start_node: Callable[..., Any],
                                                   client: Client, tmp_path: Path) -> None:
    """Killed while data flows: what was received over 1 s before the kill is in the bag."""
    rec = start_recorder(start_node, tmp_path)  # default flush period (0.5 s)
    client.ready()
    res = client.start('stick', demo_id='k2')
    assert res.success, res.message
    kill_at = 2500
    client.burst(3000, at=(kill_at, lambda: rec.proc.kill()))
    rec.stop(signal.SIGKILL)
    bag = Path(res.bag_path)
    report = repair_bag(bag)
    got = joint_positions(bag)
    assert got == [float(k) for k in range(len(got))]  # a prefix, in order, no holes
    # 1 s at 1 kHz may be lost, plus a little for the messages still in flight at the kill
    assert len(got) >= kill_at - 1000 - 100, (len(got), report.truncated)
    assert len(got) <= kill_at


def test_subscribes_only_while_recording_and_starts_matched(
        start_node: Callable[..., Any], client: Client, tmp_path: Path) -> None:
    """Idle: no subscription on the stream topics. Start replies once /joint_states is
    matched, so a burst published right after the reply is recorded whole; stop drops the
    subscription again, and the reply and the status count the messages and the losses."""
    rec = start_recorder(start_node, tmp_path)
    client.ready()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:       # the recorder has had time to subscribe: it must not
        client.spin()
    assert client.pub.get_subscription_count() == 0
    res = client.start('stick')
    assert res.success, res.message
    assert client.pub.get_subscription_count() == 1  # matched when the reply came
    client.burst(300)                                  # no wait: the reply means "matched"
    client.wait_recorded(300)
    status = next(s for s in reversed(client.status) if s.recording)
    assert list(status.lost_counts) == [0] * len(status.lost_topics)
    res = client.stop()
    assert res.success, res.message
    counts = dict(zip(res.topics, res.message_counts, strict=False))
    assert counts[topics.JOINT_STATES] == 300
    lost = dict(zip(res.topics, res.lost_counts, strict=False))
    published = dict(zip(res.topics, res.published_counts, strict=False))
    assert lost[topics.JOINT_STATES] == 0 and published[topics.JOINT_STATES] == 300
    assert joint_positions(Path(res.bag_path)) == [float(k) for k in range(300)]
    meta = custom_data(Path(res.bag_path))['recording']
    assert meta['lost'][topics.JOINT_STATES] == 0
    assert meta['published'][topics.JOINT_STATES] == 300
    assert meta['rates'][topics.JOINT_STATES]['expected'] == pytest.approx(1000.0, rel=0.01)
    wait_for(lambda: client.pub.get_subscription_count() == 0, 5.0, step=client.spin,
             what='the recorder dropping its subscription at stop')
    assert rec.alive()


def test_unmatched_listed_topic_fails_the_start_by_name(
        start_node: Callable[..., Any], client: Client, tmp_path: Path) -> None:
    rec = start_recorder(start_node, tmp_path, '-p',
                         f'topics:=["{topics.JOINT_STATES}", "/nobody/publishes/this"]',
                         '-p', 'match_timeout:=1.0')
    client.ready()
    t0 = time.monotonic()
    res = client.start('stick')
    assert not res.success
    assert '/nobody/publishes/this' in res.message and 'not matched' in res.message
    assert topics.JOINT_STATES not in res.message
    assert time.monotonic() - t0 < 10.0
    assert not list(tmp_path.glob('stick/*/metadata.yaml'))     # nothing recorded
    assert client.pub.get_subscription_count() == 0
    assert rec.alive()


def test_a_restarted_recorder_repairs_the_killed_recording(start_node: Callable[..., Any],
                                                            client: Client,
                                                            tmp_path: Path) -> None:
    """SIGKILL mid-recording, then a new recorder on the same folder (what respawn does): it
    repairs the bag by itself (at most a second lost) and records again."""
    rec = start_recorder(start_node, tmp_path)
    client.ready()
    res = client.start('stick', demo_id='k3')
    assert res.success, res.message
    bag = Path(res.bag_path)
    client.burst(N_BURST)
    client.wait_recorded(N_BURST)
    time.sleep(1.0)
    rec.stop(signal.SIGKILL)
    assert not (bag / 'metadata.yaml').exists()
    again = start_recorder(start_node, tmp_path)
    # the killed recorder's services stay in discovery for a while: wait for the new one's
    # status (any status after the kill is the new process's) before calling it
    n_status = len(client.status)
    wait_for(lambda: len(client.status) > n_status + 2, 30, step=client.spin,
             what="the new recorder's status")
    wait_for(lambda: (bag / 'metadata.yaml').exists(), 20, what='the killed bag repaired')
    # the killed recorder's services linger in discovery, so a request may go out before the
    # new server matched it and be lost: retried (a request that did arrive is answered)
    res2 = None
    for _ in range(4):
        try:
            res2 = client.call(client.start_cli, client.StartRecording.Request(
                task='stick', demo_id='k4'), timeout=8.0)
            break
        except TimeoutError:
            continue
    assert res2 is not None and res2.success, res2
    got = joint_positions(bag)
    assert got == [float(k) for k in range(len(got))] and len(got) >= N_BURST - 1000
    assert custom_data(bag)['recording']['repaired'] is True
    assert 'repaired the interrupted recording' in again.output()
    client.burst(200)
    client.wait_recorded(200)
    assert client.stop().success
    assert joint_positions(Path(res2.bag_path)) == [float(k) for k in range(200)]
