"""``lfd_monitor``: the health and version service of the lfd_ros graph.

Nodes report their state with the ``/lfd/report_status`` service (lfd_msgs/ReportStatus); the
monitor also watches the ROS graph for the lfd_ros nodes it expects. It answers ``/lfd/health``
(lfd_msgs/GetHealth) and publishes ``/lfd/graph_status`` (lfd_msgs/GraphStatus) once a second and on
every report, so launchers and other robot software can wait for the graph and see what failed.
"""

from __future__ import annotations

import os
import sys

import rclpy
from lfd_msgs.msg import GraphStatus, NodeStatus
from lfd_msgs.srv import GetHealth, ReportStatus
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile

import lfd_ros
from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.nodes.spin import run_node

STATES = ('ok', 'warn', 'error')


class MonitorNode(Node):
    """Collects node reports and the graph's lfd_ros nodes; serves them as health."""

    def __init__(self) -> None:
        super().__init__('lfd_monitor')
        self.declare_parameter('expected_nodes', [''])
        self.declare_parameter('period', 1.0)
        period = float(self.get_parameter('period').value)
        if not period > 0:
            msg = f'period must be > 0 s, got {period}'
            raise ValueError(msg)
        expected = [n for n in self.get_parameter('expected_nodes').value if n]
        self._expected: list[str] = expected
        self._reports: dict[str, NodeStatus] = {}
        self._seen: set[str] = set()  # nodes once discovered in the graph
        qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._status_pub = self.create_publisher(GraphStatus, topics.GRAPH_STATUS, qos)
        self.create_service(GetHealth, topics.HEALTH, self.health_callback)
        self.create_service(ReportStatus, topics.REPORT_STATUS, self.report_callback)
        self.create_timer(period, self.timer_callback)
        self._publish()

    def _status(self) -> GraphStatus:
        msg = GraphStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.version = lfd_ros.__version__
        msg.rmw_implementation = rclpy.get_rmw_implementation_identifier()
        msg.distro = os.environ.get('ROS_DISTRO', 'jazzy')
        running = {name for name, _ns in self.get_node_names_and_namespaces()}
        self._seen |= running
        names = sorted(set(self._expected) | set(self._reports))
        for name in names:
            status = self._reports.get(name)
            if status is None:
                status = NodeStatus(node=name, state='ok' if name in running else 'error',
                                    message='running' if name in running else 'not running')
            elif name not in running and name in self._seen:  # seen, then gone
                status = NodeStatus(node=name, version=status.version, state='error',
                                    message=f'not running (last report: {status.message})')
            msg.nodes.append(status)
        return msg

    def _publish(self) -> None:
        self._status_pub.publish(self._status())

    def health_callback(self, request: GetHealth.Request,
                        response: GetHealth.Response) -> GetHealth.Response:
        response.status = self._status()
        bad = [n.node for n in response.status.nodes if n.state == 'error']
        response.success = not bad
        response.message = 'all nodes ok' if not bad else f'nodes in error: {", ".join(bad)}'
        return response

    def report_callback(self, request: ReportStatus.Request,
                        response: ReportStatus.Response) -> ReportStatus.Response:
        status = request.status
        if not status.node:
            response.success = False
            response.message = 'status.node is empty: name the reporting node'
            return response
        try:   # the limits of ReportStatus.srv: nothing unbounded is kept
            val.check_text(status.node, 'status.node', val.NODE_NAME_MAX)
            if not val.NODE_NAME_PATTERN.fullmatch(status.node):
                raise val.RequestError(f'status.node {status.node[:60]!r} is not a ROS node name')
            val.check_text(status.version, 'status.version', val.VERSION_MAX)
            val.check_text(status.message, 'status.message', val.STATUS_MESSAGE_MAX)
            val.check_text(status.header.frame_id, 'status.header.frame_id', val.NODE_NAME_MAX)
        except val.RequestError as err:
            response.success = False
            response.message = str(err)
            return response
        if status.state not in STATES:
            response.success = False
            response.message = f'status.state is {status.state[:20]!r}; expected one of {STATES}'
            return response
        if status.node not in self._reports and len(self._reports) >= val.STATUS_NODES_MAX:
            # full: forget the oldest report of a node that is neither expected nor running
            running = {name for name, _ns in self.get_node_names_and_namespaces()}
            stale = [n for n in self._reports if n not in self._expected and n not in running]
            if not stale:
                response.success = False
                response.message = (f'the monitor keeps at most {val.STATUS_NODES_MAX} nodes\' '
                                    'reports and all are expected or running')
                return response
            del self._reports[stale[0]]
        status.header.stamp = self.get_clock().now().to_msg()
        self._reports[status.node] = status
        self._publish()
        response.success = True
        response.message = f'recorded {status.node}: {status.state}'
        return response

    def timer_callback(self) -> None:
        self._publish()


def main(args: list[str] | None = None) -> None:
    run_node(MonitorNode, 'lfd_monitor', args)


if __name__ == '__main__':
    main(sys.argv)
