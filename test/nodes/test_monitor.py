"""The monitor node in its own process, over real DDS: health service and graph status topic."""

from __future__ import annotations

import os
import signal
import threading
import time

import rclpy
from conftest import wait_for
from rclpy.qos import DurabilityPolicy, QoSProfile

from lfd_msgs.msg import GraphStatus, NodeStatus
from lfd_msgs.srv import GetHealth, ReportStatus

import lfd_ros
from lfd_ros import topics
from lfd_ros.client import call


def test_health_and_status_over_dds(start_node, ros_node) -> None:
    # the expected node that is not running has a name no other test uses: a skill_server of
    # an earlier test of the session (same DDS domain) stays in the ROS graph until its
    # participant is gone, and then made this test see "skill_server" running (flaky)
    absent = f'absent_node_{os.getpid()}'
    monitor = start_node('lfd_ros.nodes.monitor', '--ros-args', '-p',
                         f'expected_nodes:=["lfd_monitor", "{absent}"]')
    node = ros_node
    statuses: list[GraphStatus] = []
    qos = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(GraphStatus, topics.GRAPH_STATUS, statuses.append, qos)
    health = node.create_client(GetHealth, topics.HEALTH)
    report = node.create_client(ReportStatus, topics.REPORT_STATUS)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    wait_for(lambda: health.service_is_ready() and report.service_is_ready(), 20, step=spin,
             what='the monitor services')

    reply = call(node, health, GetHealth.Request())
    assert reply.status.version == lfd_ros.__version__
    assert reply.status.rmw_implementation == 'rmw_fastrtps_cpp'
    states = {n.node: n.state for n in reply.status.nodes}
    assert states['lfd_monitor'] == 'ok', reply.status.nodes
    assert states[absent] == 'error', reply.status.nodes
    assert not reply.success and absent in reply.message

    bad = call(node, report, ReportStatus.Request(status=NodeStatus(node='x', state='great')))
    assert not bad.success and "'great'" in bad.message
    empty = call(node, report, ReportStatus.Request(status=NodeStatus(state='ok')))
    assert not empty.success and 'empty' in empty.message

    # a report from a node that is running (this test's client node) shows in the status topic
    me = node.get_name()
    ok = call(node, report, ReportStatus.Request(
        status=NodeStatus(node=me, version='9.9', state='warn', message='calibrating')))
    assert ok.success
    got = wait_for(lambda: [n for s in statuses for n in s.nodes if n.node == me], 10,
                   step=spin, what='a GraphStatus carrying the report')
    assert got[-1].state == 'warn' and got[-1].message == 'calibrating'
    assert got[-1].version == '9.9'

    assert monitor.alive(), monitor.output()
    code = monitor.stop(signal.SIGTERM)
    assert code == 0, (code, monitor.output())


def test_diagnostics_report_nodes_rates_and_recorder(start_node, ros_node) -> None:
    """/diagnostics: each node, each sensor topic's achieved rate against its expected rate
    (a 50 Hz topic expected at 50 Hz is OK, expected at 200 Hz a warning, one never published
    stale) and the recorder's losses."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from std_msgs.msg import Float64

    from lfd_msgs.msg import RecorderStatus

    monitor = start_node('lfd_ros.nodes.monitor', '--ros-args', '-p', 'period:=1.0', '-p',
                         'expected_nodes:=["lfd_monitor"]', '-p',
                         'rate_topics:=["/t/fifty=50", "/t/slow=200", "/t/never=10"]')
    node = ros_node
    arrays: list[DiagnosticArray] = []
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, arrays.append, 10)
    fifty = node.create_publisher(Float64, '/t/fifty', 10)
    slow = node.create_publisher(Float64, '/t/slow', 10)
    rec = node.create_publisher(RecorderStatus, topics.RECORDER_STATUS, QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    rec.publish(RecorderStatus(recording=True, messages=900, dropped=3,
                               lost_topics=['/joint_states'], lost_counts=[3]))
    stop = threading.Event()

    def publish() -> None:
        # 50 Hz by the clock, in a thread of its own: a timer of the test's node fired only
        # between its polls (~45 Hz quiet; with a CPU-bound competitor no period came OK in
        # 30 s). After a stall it catches up at most 0.1 s, so a 1 s period holds <= ~55.
        due = time.monotonic()
        while not stop.is_set():
            due += 0.02
            ahead = due - time.monotonic()
            if ahead > 0:
                stop.wait(ahead)
            elif ahead < -0.1:
                due = time.monotonic()
            fifty.publish(Float64())
            slow.publish(Float64())
    publisher = threading.Thread(target=publish, name='fifty_hz', daemon=True)
    publisher.start()

    def latest() -> dict[str, DiagnosticStatus]:
        rclpy.spin_once(node, timeout_sec=0.02)
        return {s.name: s for s in arrays[-1].status} if arrays else {}

    def settled() -> dict[str, DiagnosticStatus] | None:
        got = latest()
        fast, slow = got.get('lfd_ros/topics/t/fifty'), got.get('lfd_ros/topics/t/slow')
        if (fast is None or fast.level != DiagnosticStatus.OK or slow is None
                or slow.level != DiagnosticStatus.WARN or 'lfd_ros/recorder' not in got):
            return None         # (a stall of this test's publisher may give a period without)
        return got

    try:
        got = wait_for(settled, 30, what='/t/fifty OK and /t/slow WARN on /diagnostics')
    finally:
        stop.set()
        publisher.join(5)
    fast = got['lfd_ros/topics/t/fifty']
    achieved = float({kv.key: kv.value for kv in fast.values}['achieved_hz'])
    assert 40 < achieved < 60, fast
    assert 'below the expected 200 Hz' in got['lfd_ros/topics/t/slow'].message
    assert got['lfd_ros/topics/t/never'].level == DiagnosticStatus.STALE
    assert got['lfd_ros/nodes/lfd_monitor'].level == DiagnosticStatus.OK
    recorder = got['lfd_ros/recorder']
    assert recorder.level == DiagnosticStatus.WARN and '3 message(s) lost' in recorder.message
    assert {kv.key: kv.value for kv in recorder.values}['lost /joint_states'] == '3'
    assert monitor.alive(), monitor.output()
    assert monitor.stop(signal.SIGTERM) == 0, monitor.output()


def test_bad_rate_topic_is_refused_with_its_name(start_node) -> None:
    monitor = start_node('lfd_ros.nodes.monitor', '--ros-args', '-p',
                         'rate_topics:=["/joint_states"]')
    code = monitor.proc.wait(20)
    assert code not in (0, None), monitor.output()
    assert "rate topic '/joint_states'" in monitor.output()


def test_a_killed_node_is_reported_within_a_second(start_node, ros_node) -> None:
    """SIGKILL of a node: its heartbeat's lease runs out and /lfd/graph_status says so within
    1 s (DDS discovery alone keeps a killed participant for tens of seconds)."""

    start_node('lfd_ros.nodes.monitor', '--ros-args', '-p', 'expected_nodes:=["victim"]')
    victim = start_node('lfd_ros.nodes.monitor', '--ros-args', '-r', '__node:=victim', '-p',
                        'rate_topics:=[""]')
    node = ros_node
    statuses: list[tuple[float, GraphStatus]] = []
    qos = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(GraphStatus, topics.GRAPH_STATUS,
                             lambda m: statuses.append((time.monotonic(), m)), qos)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.02)  # noqa: E731

    def victim_state() -> str | None:
        if not statuses:
            return None
        states = {n.node: n.state for n in statuses[-1][1].nodes}
        return states.get('victim')

    wait_for(lambda: victim_state() == 'ok', 30, step=spin, what='the victim running')
    time.sleep(1.0)
    killed = time.monotonic()
    victim.proc.kill()
    wait_for(lambda: victim_state() == 'error', 5, step=spin, what='the death reported')
    seen = next(t for t, m in statuses if t > killed
                and {n.node: n.state for n in m.nodes}.get('victim') == 'error')
    assert seen - killed < 1.0, seen - killed


def test_rate_windows_hold_no_subscription_between_them(start_node, ros_node) -> None:
    """Duty-cycled rate check (issue 12): the monitor subscribes to /joint_states only for a
    window (1 s every 4 s here), measures the rate in it (100 Hz, within 15 %), reports it on
    /diagnostics and /lfd/health with its age between windows, and reports a publisher that
    stops sending, then one that leaves the graph."""
    import threading

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    monitor = start_node('lfd_ros.nodes.monitor', '--ros-args', '-p', 'period:=0.5', '-p',
                         'rate_topics:=["/joint_states=100"]', '-p', 'rate_window:=1.0',
                         '-p', 'rate_check_period:=4.0')
    node = ros_node
    arrays: list[DiagnosticArray] = []
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, arrays.append, 10)
    health = node.create_client(GetHealth, topics.HEALTH)
    pub = node.create_publisher(JointState, topics.JOINT_STATES, 10)
    sending = threading.Event()
    sending.set()
    done = threading.Event()

    def send() -> None:                         # 100 Hz on a steady schedule
        due = time.monotonic()
        while not done.is_set():
            if sending.is_set():
                pub.publish(JointState(name=['j'], position=[0.0]))
            due += 0.01
            time.sleep(max(0.0, due - time.monotonic()))

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.02)  # noqa: E731

    def topic_status() -> DiagnosticStatus | None:
        got = {s.name: s for s in arrays[-1].status} if arrays else {}
        return got.get('lfd_ros/topics/joint_states')

    def values(status: DiagnosticStatus) -> dict[str, str]:
        return {kv.key: kv.value for kv in status.values}

    try:
        # the subscription comes and goes: a window (1), a gap without it (0), the next window
        readers: list[tuple[float, int]] = []

        def watch() -> bool:
            readers.append((time.monotonic(), node.count_subscribers(topics.JOINT_STATES)))
            counts = [c for _t, c in readers]
            if 1 not in counts:
                return False
            gap = counts[counts.index(1):]
            return 0 in gap and 1 in gap[gap.index(0):]

        wait_for(watch, 30, step=spin, what='a window, a gap and the next window')
        first = next(i for i, (_t, c) in enumerate(readers) if c)
        gap_start = next(i for i in range(first, len(readers)) if not readers[i][1])
        gap_end = next(i for i in range(gap_start, len(readers)) if readers[i][1])
        # between the windows, no subscription at all (and not for a moment)
        assert readers[gap_end][0] - readers[gap_start][0] > 2.0, readers
        assert all(c == 0 for _t, c in readers[gap_start:gap_end])

        # the window's rate, reported with the time of the check; between windows its age grows
        ok = wait_for(lambda: (s := topic_status()) is not None and s.level == DiagnosticStatus.OK
                      and s, 20, step=spin, what='/joint_states OK on /diagnostics')
        hz = float(values(ok)['achieved_hz'])
        assert 85.0 < hz < 115.0, ok
        checked = values(ok)['checked_at']
        assert checked and 'checked' in ok.message
        older = wait_for(lambda: (s := topic_status()) is not None
                         and values(s)['checked_at'] == checked
                         and float(values(s)['age_s']) >= 1.0 and s, 10, step=spin,
                         what='the same measurement, older')
        assert older.level == DiagnosticStatus.OK
        wait_for(health.service_is_ready, 20, step=spin, what='/lfd/health')
        rate = call(node, health, GetHealth.Request()).status.topics[0]
        assert rate.topic == '/joint_states' and rate.publishers == 1, rate
        assert rate.state == 'ok' and 85.0 < rate.achieved_hz < 115.0, rate

        # the publisher stops sending: the next window says so
        sending.clear()
        silent = wait_for(lambda: (s := topic_status()) is not None
                          and s.level == DiagnosticStatus.ERROR and s, 20, step=spin,
                          what='/joint_states silent reported')
        assert 'no message in the last check window' in silent.message, silent
        # it leaves the graph: no publisher, the last measurement's age beside it
        done.set()
        sender.join(5)
        node.destroy_publisher(pub)
        gone = wait_for(lambda: (s := topic_status()) is not None
                        and 'no publisher' in s.message and s, 20, step=spin,
                        what='/joint_states without a publisher reported')
        assert gone.level == DiagnosticStatus.ERROR and values(gone)['publishers'] == '0'
        reply = call(node, health, GetHealth.Request())
        assert reply.status.topics[0].state == 'error'
        assert '/joint_states: no publisher' in reply.message
    finally:
        done.set()
    assert monitor.alive(), monitor.output()
    assert monitor.stop(signal.SIGTERM) == 0, monitor.output()


def test_rate_window_must_fit_in_the_check_period() -> None:
    import pytest

    from lfd_ros.nodes.params import ParameterError
    from lfd_ros.nodes.specs.monitor import MonitorParams

    assert MonitorParams().rate_window == 1.0 and MonitorParams().rate_check_period == 10.0
    with pytest.raises(ParameterError, match="'rate_window': expected less than"):
        MonitorParams(rate_window=5.0, rate_check_period=5.0)
    with pytest.raises(ParameterError, match="'rate_window'"):
        MonitorParams(rate_window=0.0)
