"""``recorder``: records the topics of one demonstration to one rosbag2 bag (MCAP) per request.

Subscriptions are raw (``raw=True``): the CDR bytes from DDS go to
:class:`lfd_ros.io.recording.RecordingWriter`, whose thread writes the bag; the executor only
queues. The topics are found on the graph (``get_topic_names_and_types``) every
``discovery_period`` seconds and matched against ``topics`` (a list) or ``topic_regex``; by
default every topic the sim bridge publishes plus the demonstrator's phase and outcome. The
subscriptions live as long as the node, so a recording starts without waiting for discovery.

Services: ``topics.RECORDER_START`` (lfd_msgs/StartRecording), ``topics.RECORDER_STOP``
(lfd_msgs/StopRecording); status: ``topics.RECORDER_STATUS`` (lfd_msgs/RecorderStatus), published
every ``status_period`` s and on every start/stop. SIGINT/SIGTERM close an open bag cleanly.

Throughput: the callback of any subscription also takes every message already waiting on all
subscriptions (:meth:`RecorderNode.drain_callback`), which divides the executor's per-message
cost; ~8 000 messages/s take under half a core (``benchmarks/bench_recorder.py``). Publishers of
1 kHz topics should keep a history of 100+ samples (reliable): with depth 10, a recorder briefly
starved of CPU loses samples on the publisher's side (counted as dropped, not recovered).
"""

from __future__ import annotations

import importlib
import re
import signal
import sys
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from lfd_msgs.msg import DemoOutcome, RecorderStatus
from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.io.bags import message_class
from lfd_ros.io.errors import BagError, LfdIOError
from lfd_ros.io.recording import RecordingWriter, bag_path_for, check_name
from lfd_ros.nodes.conversions import pose_to_array

_HANDS = '|'.join(topics.HANDS)
DEFAULT_REGEX = (
    '^(' + '|'.join(re.escape(t) for t in (
        topics.CLOCK, topics.JOINT_STATES, topics.IMU, topics.OBJECT_POSE, topics.GOAL_POSE,
        topics.DEMO_PHASE, topics.DEMO_OUTCOME))
    + '|' + re.escape(topics.wrench('')) + r'[^/]+'
    + rf'|/lfd/({_HANDS})_hand/(pose|twist|gripper)' + ')$')
#: topics subscribed even before they appear on the graph (their types are known)
ALWAYS = {topics.DEMO_PHASE: 'lfd_msgs/msg/DemoPhase',
          topics.DEMO_OUTCOME: 'lfd_msgs/msg/DemoOutcome'}


def import_message(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class RecorderNode(Node):
    """Records demonstrations; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.declare_parameter('bag_root', 'bags')
        self.declare_parameter('topics', [''])
        self.declare_parameter('topic_regex', '')
        self.declare_parameter('compress', False)
        self.declare_parameter('depth', 2000)  # 2 s of a 1 kHz topic
        self.declare_parameter('flush_period', 0.5)
        self.declare_parameter('status_period', 0.5)
        self.declare_parameter('discovery_period', 1.0)
        self.declare_parameter('min_free_mb', 50)
        self.declare_parameter('robot', '')
        self.declare_parameter('drain', 200)  # messages taken per callback (0: executor only)
        p = self.get_parameter
        self.drain = int(p('drain').value)
        listed = [t for t in p('topics').value if t]
        regex = p('topic_regex').value or ('' if listed else DEFAULT_REGEX)
        self.topic_list = set(listed)
        self.topic_regex = re.compile(regex) if regex else None
        self.depth = int(p('depth').value)
        self.bag_root = str(p('bag_root').value)
        self.robot = str(p('robot').value)
        self.writer = RecordingWriter(
            compress=bool(p('compress').value), flush_period=float(p('flush_period').value),
            min_free_bytes=int(p('min_free_mb').value) * 2**20)
        self.subscribed: dict[str, str] = {}
        self.raw_subs: list[tuple[Any, str, str]] = []
        self.task = ''
        self.demo_id = ''
        self.last_outcome: DemoOutcome | None = None
        self.last_error = ''
        self.use_sim = bool(p('use_sim_time').value)
        self.status_pub = self.create_publisher(RecorderStatus, topics.RECORDER_STATUS, 10)
        self.start_srv = self.create_service(StartRecording, topics.RECORDER_START,
                                             self.start_callback)
        self.stop_srv = self.create_service(StopRecording, topics.RECORDER_STOP,
                                            self.stop_callback)
        self.discovery_timer = self.create_timer(float(p('discovery_period').value),
                                                 self.discovery_callback)
        self.status_timer = self.create_timer(float(p('status_period').value),
                                              self.status_callback)
        for topic, msgtype in ALWAYS.items():
            if self.wanted(topic):
                self.subscribe(topic, msgtype)
        self.discovery_callback()

    # -- topics --------------------------------------------------------------------------
    def wanted(self, topic: str) -> bool:
        if topic in self.topic_list:
            return True
        return bool(self.topic_regex and self.topic_regex.match(topic))

    def qos_for(self, topic: str) -> QoSProfile:
        """Depth sized for the rate; reliability/durability compatible with every publisher."""
        qos = QoSProfile(depth=self.depth)
        infos = self.get_publishers_info_by_topic(topic)
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         for i in infos):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        return qos

    def subscribe(self, topic: str, msgtype: str) -> None:
        try:
            cls = import_message(msgtype)
            message_class(msgtype)  # the bag needs its definition too
        except (ImportError, AttributeError, ValueError, BagError):
            self.get_logger().warning(f'cannot record {topic}: unknown type {msgtype}')
            self.subscribed[topic] = msgtype  # do not retry
            return

        def callback(data: bytes, info: dict[str, int]) -> None:
            self.message_callback(topic, msgtype, data, info)
            if self.drain:
                self.drain_callback()

        sub = self.create_subscription(cls, topic, callback, self.qos_for(topic), raw=True)
        self.raw_subs.append((sub, topic, msgtype))
        self.subscribed[topic] = msgtype
        self.get_logger().info(f'recording {topic} [{msgtype}]')

    def discovery_callback(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed or not types or not self.wanted(topic):
                continue
            self.subscribe(topic, types[0])

    # -- data ----------------------------------------------------------------------------
    def message_callback(self, topic: str, msgtype: str, data: bytes,
                         info: dict[str, int]) -> None:
        if not self.writer.recording:
            return
        stamp = (self.get_clock().now().nanoseconds if self.use_sim
                 else info['received_timestamp'])
        self.writer.put(topic, msgtype, stamp, data, info['publication_sequence_number'])
        if topic == topics.DEMO_OUTCOME:
            self.last_outcome = deserialize_message(data, DemoOutcome)

    def drain_callback(self) -> None:
        """Take the messages already waiting on every subscription, bypassing the executor.

        The executor costs ~80 us per message (wait set, task); at 8 000 messages/s that is more
        than this process gets on a shared machine. Sweeping every subscription's queue when one
        message arrives divides that cost by the batch size. At most ``drain`` messages per
        topic per sweep, so services and timers still run. Uses
        ``Subscription.handle.take_message``, which is what the executor itself calls.
        """
        for sub, topic, msgtype in self.raw_subs:
            for _ in range(self.drain):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    break
                self.message_callback(topic, msgtype, taken[0], taken[1])

    # -- services ------------------------------------------------------------------------
    def start_callback(self, request: StartRecording.Request,
                       response: StartRecording.Response) -> StartRecording.Response:
        response.success = False
        if self.writer.active:
            if self.writer.error:
                response.message = (f'the recording to {self.writer.path} stopped on an error '
                                    f'({self.writer.error}); call stop first')
            else:
                response.message = f'already recording {self.writer.path}; stop it first'
            return response
        try:
            check_name(request.task, 'task name')
            path, demo_id = bag_path_for(self.bag_root, request.task, request.demo_id)
            metadata = {
                'task': request.task, 'demo_id': demo_id,
                'robot': request.robot or self.robot, 'notes': request.notes,
                'parameters': {
                    'object_pose': pose_to_array(request.parameters.object_pose).tolist(),
                    'goal_pose': pose_to_array(request.parameters.goal_pose).tolist()},
                'outcome': {}, 'topics': sorted(self.subscribed)}
            self.writer.start(path, metadata=metadata)
        except LfdIOError as err:
            response.message = str(err)
            self.last_error = str(err)
            self.status_callback()
            return response
        self.task, self.demo_id = request.task, demo_id
        self.last_outcome = None
        self.last_error = ''
        response.success = True
        response.bag_path = str(path)
        response.message = f'recording {len(self.subscribed)} topics to {path}'
        self.get_logger().info(response.message)
        self.status_callback()
        return response

    def stop_callback(self, request: StopRecording.Request,
                      response: StopRecording.Response) -> StopRecording.Response:
        response.success = False
        if not self.writer.active:
            response.message = 'not recording (no recording was started)'
            return response
        outcome = request.outcome
        given = bool(outcome.demo_id or outcome.message or outcome.success)
        summary = self.finish(outcome if given else self.last_outcome)
        response.success = not summary.error
        response.message = summary.error or f'stopped; {sum(summary.counts.values())} messages'
        response.bag_path = str(summary.path)
        response.topics = sorted(summary.counts)
        response.message_counts = [summary.counts[t] for t in response.topics]
        response.duration = summary.duration
        response.dropped = summary.dropped
        return response

    def finish(self, outcome: DemoOutcome | None, *, note: str = '') -> Any:
        """Close the current bag with its outcome; return its summary."""
        meta: dict[str, Any] = {}
        if outcome is not None:
            meta = {'success': bool(outcome.success), 'message': outcome.message,
                    'max_lift': float(outcome.max_lift),
                    'place_error': float(outcome.place_error)}
            given = {k: pose_to_array(getattr(outcome.parameters, k)).tolist()
                     for k in ('object_pose', 'goal_pose')}
            known = self.writer.metadata.get('parameters', {})
            if any(v != [0.0] * 7 for v in given.values()) and all(
                    v == [0.0] * 7 for v in known.values()):
                self.writer.set_metadata(parameters=given)  # the start request had none
        if note:
            meta['interrupted'] = note
        self.writer.set_metadata(outcome=meta)
        summary = self.writer.stop()
        self.last_error = summary.error
        self.get_logger().info(
            f'closed {summary.path}: {sum(summary.counts.values())} messages, '
            f'{summary.dropped} dropped{", error: " + summary.error if summary.error else ""}')
        self.status_callback()
        return summary

    def status_callback(self) -> None:
        msg = RecorderStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.recording = self.writer.recording
        msg.bag_path = str(self.writer.path or '')
        msg.task = self.task if self.writer.recording else ''
        msg.demo_id = self.demo_id if self.writer.recording else ''
        msg.messages = self.writer.message_count
        msg.dropped = self.writer.dropped
        msg.duration = self.writer.duration
        msg.error = self.writer.error or self.last_error
        self.status_pub.publish(msg)

    def shutdown(self, reason: str) -> None:
        """Close an open recording (on SIGINT/SIGTERM or exit)."""
        if self.writer.active:
            self.finish(self.last_outcome, note=reason)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = RecorderNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        stop.append(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        node.shutdown(stop[0] if stop else 'shutdown')
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv)
