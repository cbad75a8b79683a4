"""``lfd_monitor``: the health and version service of the lfd_ros graph.

Nodes report their state with the ``/lfd/report_status`` service (lfd_msgs/ReportStatus); the
monitor also watches the ROS graph for the lfd_ros nodes it expects. It answers ``/lfd/health``
(lfd_msgs/GetHealth) and publishes ``/lfd/graph_status`` (lfd_msgs/GraphStatus) once a second and
on every report, so launchers and other robot software can wait for the graph and see what failed.

A node that dies is seen within about half a second, even when killed: every node started by
the node runtime has a DDS heartbeat (:mod:`lfd_ros.nodes.heartbeat`), and the monitor publishes
the change as soon as the heartbeat's lease runs out (discovery alone would keep a killed node
in the graph for tens of seconds).

For operators' tools (rqt_robot_monitor, Foxglove) it also publishes ``/diagnostics``
(diagnostic_msgs/DiagnosticArray) every period: one status per node (``lfd_ros/nodes/<name>``:
its heartbeat in the graph and its last report), one per sensor topic of the ``rate_topics``
parameter (``lfd_ros/topics/<topic>``: the achieved rate against the expected one) and one for
the recorder (``lfd_ros/recorder``: recording or idle, messages, losses per topic, last error).
The topic rates are in ``/lfd/health`` and ``/lfd/graph_status`` too (``GraphStatus.topics``).

The rate check is duty-cycled (issue 12: the monitor is often the only reader of the 500 Hz
``/joint_states``, and sim_bridge computes no topic nobody reads): every ``rate_check_period``
seconds the monitor subscribes to each rate topic for ``rate_window`` seconds, with a shallow
subscription on a helper node that no executor spins (no per-message callback), and measures
the rate from the publisher's sequence numbers of the window's first and last samples (see
:mod:`lfd_ros.health`); then it destroys the subscription. Between windows the last
measurement is reported with its age, and a topic whose publisher left the graph is reported at
once (the graph's publisher count, read every period).
"""

from __future__ import annotations

import os
import sys
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Empty

from lfd_msgs.msg import GraphStatus, NodeStatus, RecorderStatus, TopicRate
from lfd_msgs.srv import GetHealth, ReportStatus

import lfd_ros
from lfd_ros import health, topics
from lfd_ros.client import latched_qos
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import heartbeat, params, runtime
from lfd_ros.nodes import monitor_reports as reports
from lfd_ros.nodes.specs.monitor import MonitorParams

#: how often an open rate window takes the latest sample (s)
WINDOW_POLL_S = 0.1


class MonitorNode(Node):
    """Collects node reports and the graph's lfd_ros nodes; serves them as health."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('lfd_monitor', **kwargs)
        self.params = p = params.declare(self, MonitorParams)
        period = p.period
        rates = health.parse_rate_topics(list(p.rate_topics))
        expected = [n for n in p.expected_nodes if n]
        self._expected: list[str] = expected
        self._reports: dict[str, NodeStatus] = {}
        self._seen: set[str] = set()  # nodes once discovered in the graph
        # liveliness of each node's heartbeat (nodes/heartbeat.py): True alive, False lost
        self._alive: dict[str, bool] = {}
        self._heartbeats: dict[str, Any] = {}
        qos = latched_qos()
        self._status_pub = self.create_publisher(GraphStatus, topics.GRAPH_STATUS, qos)
        self.create_service(GetHealth, topics.HEALTH, self.health_callback)
        self.create_service(ReportStatus, topics.REPORT_STATUS, self.report_callback)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._recorder: RecorderStatus | None = None
        self.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self.recorder_callback,
                                 latched_qos())
        # sensor rates in windows (module docstring): shallow subscriptions on a helper node
        # that no executor spins, held only while a window is open
        self._rate_node = rclpy.create_node(
            f'_{self.get_name()}_rates', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._checks = {topic: health.RateCheck(topic, hz, window=p.rate_window,
                                                period=p.rate_check_period)
                        for topic, hz in rates.items()}
        self._rate_subs: dict[str, Any] = {}
        self._unmeasurable: set[str] = set()    # topics whose message type does not import
        self._poll_timer: Any = None            # runs while a window is open
        self.create_timer(period, self.period_callback)
        self._publish()

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _status(self) -> GraphStatus:
        now = self._now_ns()
        nodes = self._node_statuses()
        rates = [conv.topic_rate(check.report(now), TopicRate, Time)
                 for check in self._checks.values()]
        return conv.graph_status(conv.ns_to_stamp(now, Time), lfd_ros.__version__,
                                 rclpy.get_rmw_implementation_identifier(),
                                 os.environ.get('ROS_DISTRO', 'jazzy'), nodes, rates,
                                 GraphStatus)

    def _node_statuses(self) -> list[NodeStatus]:
        discovered = {name for name, _ns in self.get_node_names_and_namespaces()}
        self._seen |= discovered
        names = sorted(set(self._expected) | set(self._reports))
        for name in names:
            self._watch(name)
        running = reports.running_nodes(discovered, self._alive)
        return reports.node_statuses(names, self._reports, running, self._seen, NodeStatus)

    def _watch(self, name: str) -> None:
        """Subscribe to the heartbeat of node ``name`` (once)."""
        if name in self._heartbeats or name == self.get_name():
            return

        def changed(event: Any, name: str = name) -> None:
            alive = event.alive_count > 0
            if self._alive.get(name) != alive:
                self._alive[name] = alive
                if not alive:
                    self.get_logger().warning(f'node {name} lost its heartbeat: not running')
                self.timer_callback()       # report the change now, not at the next period

        self._heartbeats[name] = self.create_subscription(
            Empty, topics.heartbeat(name), lambda _msg: None, heartbeat.QOS,
            event_callbacks=SubscriptionEventCallbacks(liveliness=changed))

    def _publish(self) -> None:
        self._status_pub.publish(self._status())

    def health_callback(self, request: GetHealth.Request,
                        response: GetHealth.Response) -> GetHealth.Response:
        return conv.health_reply(self._status(), response)

    def report_callback(self, request: ReportStatus.Request,
                        response: ReportStatus.Response) -> ReportStatus.Response:
        status = request.status
        refused = reports.refusal(status)
        if refused is None:
            running = {name for name, _ns in self.get_node_names_and_namespaces()}
            refused = reports.make_room(self._reports, status.node, self._expected, running)
        if refused is not None:
            response.success = False
            response.message = refused
            return response
        status.header.stamp = self.get_clock().now().to_msg()
        self._reports[status.node] = status
        self._publish()
        response.success = True
        response.message = f'recorded {status.node}: {status.state}'
        return response

    def recorder_callback(self, msg: RecorderStatus) -> None:
        self._recorder = msg

    # ------------------------------------------------------------------ duty-cycled rate checks
    def _tick_rates(self) -> None:
        """Once a period: the publisher counts from the graph; open the windows that are due."""
        now = self._now_ns()
        due = []
        for topic, check in self._checks.items():
            check.set_publishers(self.count_publishers(topic), now)
            if topic not in self._unmeasurable and check.due(now):
                due.append(topic)
        if not due:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in due:
            if self._subscribe(topic, types.get(topic) or []):
                self._checks[topic].open(now)
        if self._rate_subs and self._poll_timer is None:
            self._poll_timer = self.create_timer(WINDOW_POLL_S, self.poll_callback)

    def _subscribe(self, topic: str, names: list[str]) -> bool:
        """Subscribe to ``topic`` for a window (its type from the graph); False when not."""
        if not names:
            return False        # a publisher counted, its type not yet discovered
        try:
            cls = conv.import_message(names[0])
        except (AttributeError, ModuleNotFoundError, ValueError) as err:
            self.get_logger().warning(f'cannot measure {topic}: {err}')
            self._unmeasurable.add(topic)
            return False
        self._rate_subs[topic] = self._rate_node.create_subscription(
            cls, topic, lambda *_: None, qos_profile_sensor_data, raw=True)
        return True

    def poll_callback(self) -> None:
        """While windows are open: feed each its latest sample; unsubscribe the finished."""
        now = self._now_ns()
        for topic in list(self._rate_subs):
            sub = self._rate_subs[topic]
            try:
                done = self._checks[topic].feed(reports.latest_sample(sub), now)
            except Exception as err:  # noqa: BLE001 - the health service must outlive any of it
                self.get_logger().error(f'rate window of {topic} abandoned: '
                                        f'{type(err).__name__}: {err}')
                self._checks[topic].abandon()
                done = True
            if done:
                del self._rate_subs[topic]
                self._rate_node.destroy_subscription(sub)
        if not self._rate_subs and self._poll_timer is not None:
            self.destroy_timer(self._poll_timer)
            self._poll_timer = None

    def diagnostics(self, status: GraphStatus) -> DiagnosticArray:
        """The /diagnostics array of one period: nodes, sensor topic rates, the recorder."""
        now = conv.stamp_to_ns(status.header.stamp)
        out = [conv.node_diagnostic(node, DiagnosticStatus, KeyValue) for node in status.nodes]
        out += [conv.topic_diagnostic(check.report(now), DiagnosticStatus, KeyValue)
                for check in self._checks.values()]
        if self._recorder is not None:
            out.append(conv.recorder_diagnostic(self._recorder, DiagnosticStatus, KeyValue))
        return conv.diagnostic_array(status.header.stamp, out, DiagnosticArray)

    def period_callback(self) -> None:
        """Every period: the rate windows due, then the status and /diagnostics."""
        try:
            self._tick_rates()
        except Exception as err:  # noqa: BLE001 - the health service must outlive any of it
            self.get_logger().error(f'rate check failed: {type(err).__name__}: {err}')
        self.timer_callback()

    def timer_callback(self) -> None:
        status = self._status()
        self._status_pub.publish(status)
        try:
            diagnostics = self.diagnostics(status)
        except Exception as err:  # noqa: BLE001 - the health service must outlive any of it
            self.get_logger().error(f'/diagnostics not published: {type(err).__name__}: {err}')
            return
        self._diag_pub.publish(diagnostics)


COMPONENT = runtime.Component(MonitorNode, 'lfd_monitor',
                              helper_nodes=lambda node: [node._rate_node])
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
