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
parameter (``lfd_ros/topics/<topic>``: the achieved rate against the expected one, measured from
the publisher's sequence numbers of a depth-1 subscription that no executor spins, so a 500 Hz
topic costs no per-message callback; see :mod:`lfd_ros.health`) and one for the recorder
(``lfd_ros/recorder``: recording or idle, messages, losses per topic, last error).
"""

from __future__ import annotations

import os
import sys
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from std_msgs.msg import Empty

from lfd_msgs.msg import GraphStatus, NodeStatus, RecorderStatus
from lfd_msgs.srv import GetHealth, ReportStatus

import lfd_ros
from lfd_ros import health, topics
from lfd_ros.core import validation as val
from lfd_ros.nodes import heartbeat, params, runtime
from lfd_ros.nodes.conversions import diagnostic_status, import_message
from lfd_ros.nodes.specs.monitor import MonitorParams

STATES = ('ok', 'warn', 'error')


class MonitorNode(Node):
    """Collects node reports and the graph's lfd_ros nodes; serves them as health."""

    def __init__(self) -> None:
        super().__init__('lfd_monitor')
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
        qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._status_pub = self.create_publisher(GraphStatus, topics.GRAPH_STATUS, qos)
        self.create_service(GetHealth, topics.HEALTH, self.health_callback)
        self.create_service(ReportStatus, topics.REPORT_STATUS, self.report_callback)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._recorder: RecorderStatus | None = None
        self.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self.recorder_callback,
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # sensor rates from depth-1 subscriptions on a helper node that no executor spins: the
        # timer takes the latest sample's sequence number and stamp once per period
        self._rate_node = rclpy.create_node(
            f'_{self.get_name()}_rates', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._meters = {topic: health.RateMeter(hz) for topic, hz in rates.items()}
        self._rate_subs: dict[str, Any] = {}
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
            self._watch(name)
        # a heartbeat decides over discovery, which keeps a killed node for tens of seconds
        running = ({n for n in running if self._alive.get(n, True)}
                   | {n for n, alive in self._alive.items() if alive})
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
                response.message = (f"the monitor keeps at most {val.STATUS_NODES_MAX} nodes' "
                                    'reports and all are expected or running')
                return response
            del self._reports[stale[0]]
        status.header.stamp = self.get_clock().now().to_msg()
        self._reports[status.node] = status
        self._publish()
        response.success = True
        response.message = f'recorded {status.node}: {status.state}'
        return response

    def recorder_callback(self, msg: RecorderStatus) -> None:
        self._recorder = msg

    def _subscribe_rates(self) -> None:
        """Subscribe each rate topic once its type is known from the graph."""
        types = dict(self.get_topic_names_and_types())
        for topic in self._meters:
            if topic in self._rate_subs or topic not in types or not types[topic]:
                continue
            try:
                cls = import_message(types[topic][0])
            except (AttributeError, ModuleNotFoundError, ValueError) as err:
                self.get_logger().warning(f'cannot measure {topic}: {err}')
                self._rate_subs[topic] = None
                continue
            self._rate_subs[topic] = self._rate_node.create_subscription(
                cls, topic, lambda *_: None, qos_profile_sensor_data, raw=True)

    def _latest_sample(self, topic: str) -> tuple[int, int] | None:
        """(publication sequence number, source stamp) of the topic's latest message, if any."""
        sub = self._rate_subs.get(topic)
        if sub is None:
            return None
        latest = None
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                latest = taken[1]
        if latest is None:
            return self._meters[topic]._last
        return (int(latest.get('publication_sequence_number', 0)),
                int(latest.get('source_timestamp', 0)))

    def diagnostics(self, status: GraphStatus) -> DiagnosticArray:
        """The /diagnostics array of one period: nodes, sensor topic rates, the recorder."""
        out = DiagnosticArray()
        out.header.stamp = status.header.stamp
        for node in status.nodes:
            out.status.append(diagnostic_status(
                f'lfd_ros/nodes/{node.node}', health.LEVEL_OF_STATE.get(node.state, health.ERROR),
                node.message, {'state': node.state, 'version': node.version},
                DiagnosticStatus, KeyValue))
        self._subscribe_rates()
        for topic, meter in self._meters.items():
            meter.update(self._latest_sample(topic))
            level, message = meter.level()
            out.status.append(diagnostic_status(
                f'lfd_ros/topics{topic}', level, message,
                {'expected_hz': meter.expected,
                 'achieved_hz': '' if meter.rate is None else round(meter.rate, 2)},
                DiagnosticStatus, KeyValue))
        rec = self._recorder
        if rec is not None:
            level, message = health.recorder_level(rec.recording, int(rec.dropped), rec.error)
            values: dict[str, Any] = {'recording': rec.recording, 'bag': rec.bag_path,
                                      'messages': rec.messages, 'dropped': rec.dropped,
                                      'duration_s': round(rec.duration, 3)}
            values.update({f'lost {t}': n for t, n in zip(rec.lost_topics, rec.lost_counts,
                                                         strict=False)})
            out.status.append(diagnostic_status('lfd_ros/recorder', level, message, values,
                                                DiagnosticStatus, KeyValue))
        return out

    def timer_callback(self) -> None:
        status = self._status()
        self._status_pub.publish(status)
        try:
            diagnostics = self.diagnostics(status)
        except Exception as err:  # noqa: BLE001 - the health service must outlive any of it
            self.get_logger().error(f'/diagnostics not published: {type(err).__name__}: {err}')
            return
        self._diag_pub.publish(diagnostics)


def main(args: list[str] | None = None) -> None:
    sys.exit(runtime.run(MonitorNode, 'lfd_monitor', args,
                         helper_nodes=lambda node: [node._rate_node]))


if __name__ == '__main__':
    main(sys.argv)
