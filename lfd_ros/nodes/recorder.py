"""``recorder``: records the topics of one demonstration to one rosbag2 bag (MCAP) per request.

Subscriptions exist only while recording. ``topics.RECORDER_START`` (lfd_msgs/StartRecording) finds
the topics on the graph (``get_topic_names_and_types``) that match ``topics`` (a list) or
``topic_regex`` (by default every topic the sim bridge publishes plus the demonstrator's phase
and outcome), subscribes to each (raw: CDR bytes), and replies once every one of them is matched
to all of its publishers and has delivered a message (or stayed silent ``first_message_wait``
seconds after matching): the bag is complete from the reply on. A topic still unmatched after
``match_timeout`` seconds fails the request with a message naming it, and nothing is recorded.
``topics.RECORDER_STOP`` (lfd_msgs/StopRecording) takes what is queued, and what is still on its
way until every stamped stream has reached the latest stamp any of them has (at most
``stop_timeout`` s: a reliable transport may still be repairing a backlog after a starved
moment; topics still behind are named in the log and in the metadata, ``incomplete_end``),
closes the bag and drops the subscriptions. The event topics (``/lfd/demo_phase``,
``/lfd/demo_outcome``) stay subscribed (they carry a message per phase, and must not miss the first
one).

Taking: the stream subscriptions belong to a helper node that no executor spins; a timer every
``take_period`` s takes every queued message of every subscription
(:class:`lfd_ros.nodes.recorder_streams.StreamSet`) and hands it to
:class:`lfd_ros.io.recording.RecordingWriter`, whose thread writes the bag. Stamps
(:class:`~lfd_ros.nodes.recorder_streams.BagFeed`): with ``use_sim_time`` simulation time (each
message's header stamp, else the latest ``/clock`` recorded), without it the DDS receive time.
Losses are counted per topic (:class:`lfd_ros.io.recording.SequenceTracker`), shown on the
status (``lost_topics``/``lost_counts``), returned by StopRecording and stored in the bag's
metadata (``recording``). Status: ``topics.RECORDER_STATUS`` (lfd_msgs/RecorderStatus), every
``status_period`` s and on every start/stop. SIGINT/SIGTERM close an open bag cleanly.

Hook: ``RecorderNode.on_stop`` (a list of callables ``f(writer) -> dict``) is called when a
recording stops, before the bag is closed; each returned mapping is merged into the bag's
demonstration metadata (e.g. task parameters perceived from the recorded poses).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from lfd_msgs.msg import DemoOutcome, RecorderStatus
from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.io.errors import LfdIOError
from lfd_ros.io.recording import RecordingWriter, bag_path_for, check_name
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes import recorder_requests as requests
from lfd_ros.nodes.recorder_streams import ALWAYS, DEFAULT_REGEX, BagFeed, StreamSet
from lfd_ros.nodes.specs.recorder import RecorderParams

__all__ = ['ALWAYS', 'DEFAULT_REGEX', 'RecorderNode', 'main']


class RecorderNode(Node):
    """Records demonstrations; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.params = p = params.declare(self, RecorderParams)
        listed = [t for t in p.topics if t]
        regex = p.topic_regex or ('' if listed else DEFAULT_REGEX)
        self.topic_list = set(listed)
        self.topic_regex = re.compile(regex) if regex else None
        self._regex_text = regex
        self.bag_root, self.robot = p.bag_root, p.robot
        # after each stop, a separate process stores the task parameters perceived from the
        # object_topics (PoseStamped) in the bag's metadata, beside the request's annotations,
        # with a warning where they differ by more than 1 cm (lfd_ros.io.task_parameters)
        self.perceive = p.perceive_parameters
        self.object_topics = [t for t in p.object_topics if t]
        self.match_timeout, self.first_message_wait = p.match_timeout, p.first_message_wait
        self.stop_timeout = p.stop_timeout
        self.writer = RecordingWriter(compress=p.compress, flush_period=p.flush_period,
                                      min_free_bytes=p.min_free_mb * 2**20)
        # sim time for the bag's stamps, from the recorded messages; the rclpy clock stays on
        # wall time (its /clock subscription would cost an executor callback per sim step)
        self.use_sim = bool(self.get_parameter('use_sim_time').value)
        if self.use_sim:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.feed = BagFeed(self.writer, use_sim=self.use_sim, on_outcome=self._outcome)
        self.subscribed: dict[str, str] = {}
        self.task, self.demo_id, self.last_error = '', '', ''
        self.last_outcome: DemoOutcome | None = None
        #: called at stop, before the bag closes: ``f(writer) -> dict`` merged into the metadata
        self.on_stop: list[Callable[[RecordingWriter], dict[str, Any]]] = []
        # the stream subscriptions live on a node that no executor spins (see the module doc)
        self.stream_node = rclpy.create_node(
            f'_{self.get_name()}_streams', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self.recording = StreamSet(self, self.stream_node, depth=p.depth, wanted=self.wanted,
                                   handler=self.feed)
        # transient local: the monitor (and any late subscriber) gets the latest status; it
        # subscribes transient local, which a volatile publisher never matched
        self.status_pub = self.create_publisher(
            RecorderStatus, topics.RECORDER_STATUS,
            latched_qos(10))
        self.start_srv = self.create_service(StartRecording, topics.RECORDER_START,
                                             self.start_callback)
        self.stop_srv = self.create_service(StopRecording, topics.RECORDER_STOP,
                                            self.stop_callback)
        self.status_timer = self.create_timer(p.status_period, self.status_callback)
        self.children = requests.Children()     # reaped by the status timer
        self.take_timer = self.create_timer(p.take_period, self.recording.take_all)
        self.take_timer.cancel()
        for topic, msgtype in ALWAYS.items():
            if self.wanted(topic) and not self.recording.subscribe_event(topic, msgtype):
                self.get_logger().warning(f'cannot record {topic}: unknown type {msgtype}')
        # bags of a recorder that was killed: repaired in the background once their files stop
        # changing, so a restarted recorder is ready at once
        self.repaired: list[str] = []
        requests.repair_in_background(self.bag_root, self.get_logger(), self.repaired)

    # -- topics --------------------------------------------------------------------------
    def wanted(self, topic: str) -> bool:
        if topic in self.topic_list:
            return True
        return bool(self.topic_regex and self.topic_regex.match(topic))

    def _outcome(self, data: bytes) -> None:
        self.last_outcome = deserialize_message(data, DemoOutcome)

    # -- services ------------------------------------------------------------------------
    @val.answer_errors(lambda node: node.get_logger().error)
    def start_callback(self, request: StartRecording.Request,
                       response: StartRecording.Response) -> StartRecording.Response:
        response.success = False
        if self.writer.active:
            response.message = requests.busy_message(self.writer)
            return response
        try:
            requests.check_start(request)
            check_name(request.task, 'task name')
            path, demo_id = bag_path_for(self.bag_root, request.task, request.demo_id)
        except (LfdIOError, val.RequestError) as err:
            return self._start_failed(response, str(err))
        problems = self.recording.subscribe()
        unmatched, silent = self.recording.wait_matched(
            self.topic_list, match_timeout=self.match_timeout,
            first_message_wait=self.first_message_wait, regex_text=self._regex_text)
        if unmatched:
            self.recording.unsubscribe()
            return self._start_failed(
                response, f'not recording: {len(unmatched)} topic(s) not matched within '
                f'{self.match_timeout:g} s: {", ".join(unmatched)}')
        self.subscribed = self.recording.topics()
        try:
            self.writer.start(path, metadata=requests.start_metadata(
                request, demo_id, self.robot, list(self.subscribed)))
        except LfdIOError as err:
            self.recording.unsubscribe()
            return self._start_failed(response, str(err))
        return self._started(request, response, demo_id, path, silent, problems)

    def _started(self, request: StartRecording.Request, response: StartRecording.Response,
                 demo_id: str, path: Any, silent: list[str], problems: list[str]
                 ) -> StartRecording.Response:
        self.feed.sim_ns = 0
        self.take_timer.reset()
        self.children.pause()           # the last bags' perception waits for the stop
        self.task, self.demo_id = request.task, demo_id
        self.last_outcome = None
        self.last_error = ''
        response.success = True
        response.bag_path = str(path)
        response.message = requests.started_message(len(self.subscribed), path, silent,
                                                    problems)
        self.get_logger().info(response.message)
        self.status_callback()
        return response

    def _start_failed(self, response: StartRecording.Response,
                      message: str) -> StartRecording.Response:
        response.message = message
        self.last_error = message
        self.get_logger().error(message)
        self.status_callback()
        return response

    @val.answer_errors(lambda node: node.get_logger().error)
    def stop_callback(self, request: StopRecording.Request,
                      response: StopRecording.Response) -> StopRecording.Response:
        response.success = False
        if not self.writer.active:
            response.message = 'not recording (no recording was started)'
            return response
        outcome = request.outcome
        try:
            requests.check_outcome(outcome)
        except val.RequestError as err:
            response.message = f'{err} (still recording: stop again with a valid outcome)'
            return response
        given = bool(outcome.demo_id or outcome.message or outcome.success)
        summary = self.finish(outcome if given else self.last_outcome)
        return conv.stop_recording_response(summary, type(response))

    def finish(self, outcome: DemoOutcome | None, *, note: str = '') -> Any:
        """Close the current bag with its outcome; return its summary."""
        late = self.recording.catch_up(self.stop_timeout)
        self.take_timer.cancel()
        if late:
            self.get_logger().warning(
                f'stopping: {len(late)} topic(s) still behind the others after '
                f'{self.stop_timeout:g} s: {", ".join(late)}')
            self.writer.set_metadata(incomplete_end=late)
        requests.close_metadata(self.writer, outcome, note, self.on_stop, self.get_logger())
        summary = self.writer.stop()
        self.recording.unsubscribe()
        self.last_error = summary.error
        lost = sum(summary.lost.values())
        self.get_logger().info(
            f'closed {summary.path}: {sum(summary.counts.values())} messages, '
            f'{lost} lost{", error: " + summary.error if summary.error else ""}')
        self.status_callback()
        self.children.resume()
        if self.perceive and not summary.error and summary.path is not None:
            requests.perceive_later(summary.path, self.object_topics, self.get_logger(),
                                    self.children)
        return summary

    def status_callback(self) -> None:
        self.children.reap()
        self.status_pub.publish(conv.recorder_status(
            self.writer, self.get_clock().now().to_msg(), task=self.task, demo_id=self.demo_id,
            error=self.last_error, cls=RecorderStatus))

    def shutdown(self, reason: str) -> None:
        """Close an open recording (on SIGINT/SIGTERM or exit)."""
        if self.writer.active:
            self.finish(self.last_outcome, note=reason)


COMPONENT = runtime.Component(
    RecorderNode, 'recorder', on_stop=lambda node, reason: node.shutdown(reason or 'shutdown'),
    helper_nodes=lambda node: [node.stream_node])

# main(): Run the recorder; a stop (SIGINT/SIGTERM) closes an open recording first.
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
