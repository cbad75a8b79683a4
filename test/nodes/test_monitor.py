"""The monitor node in its own process, over real DDS: health service and graph status topic."""

from __future__ import annotations

import os
import signal

import rclpy
from lfd_msgs.msg import GraphStatus, NodeStatus
from lfd_msgs.srv import GetHealth, ReportStatus
from rclpy.qos import DurabilityPolicy, QoSProfile

import lfd_ros
from lfd_ros import topics

from conftest import wait_for


def call(node, client, request, timeout: float = 10.0):
    future = client.call_async(request)
    wait_for(future.done, timeout, step=lambda: rclpy.spin_once(node, timeout_sec=0.05),
             what=f'a reply from {client.srv_name}')
    return future.result()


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
