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
(``Subscription.handle.take_message``, what an executor calls) and hands it to
:class:`lfd_ros.io.recording.RecordingWriter`, whose thread writes the bag. The executor's cost
per message (wait set, task: ~80 us) is paid once per sweep instead. The subscription queues are
``depth`` deep (2 s of a 1 kHz topic), so a sweep delayed by a busy machine loses nothing.

Stamps: with ``use_sim_time`` the bag's log times are simulation time: each message's own header
stamp (the simulation's time of the sample), else the latest ``/clock`` the recording received.
The node's rclpy clock itself stays on wall time, so an idle recorder does not take ``/clock``
at the simulation's rate. Without ``use_sim_time``: the DDS receive time.

Losses are counted per topic (:class:`lfd_ros.io.recording.SequenceTracker`: gaps in the
publishers' DDS sequence numbers, i.e. samples overwritten in a publisher's history or lost in
transport; messages the writer's queue could not hold; and, at stop, samples a publisher itself
skipped, from gaps in the stamps), shown on the status (``lost_topics``/``lost_counts``),
returned by StopRecording and stored in the bag's metadata (``recording``).

Status: ``topics.RECORDER_STATUS`` (lfd_msgs/RecorderStatus), published every ``status_period``
s and on every start/stop. SIGINT/SIGTERM close an open bag cleanly.

Hook: ``RecorderNode.on_stop`` (a list of callables ``f(writer) -> dict``) is called when a
recording stops, before the bag is closed; each returned mapping is merged into the bag's
demonstration metadata (e.g. task parameters perceived from the recorded poses).
"""

from __future__ import annotations

import importlib
import os
import re
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from lfd_msgs.msg import DemoOutcome, RecorderStatus
from lfd_msgs.srv import StartRecording, StopRecording

from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.io.bags import message_class
from lfd_ros.io.errors import BagError, LfdIOError
from lfd_ros.io.recording import RecordingWriter, bag_path_for, check_name
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.conversions import pose_to_array
from lfd_ros.nodes.specs.recorder import RecorderParams

_HANDS = '|'.join(topics.HANDS)
DEFAULT_REGEX = (
    '^(' + '|'.join(re.escape(t) for t in (
        topics.CLOCK, topics.JOINT_STATES, topics.IMU, topics.OBJECT_POSE, topics.GOAL_POSE,
        topics.DEMO_PHASE, topics.DEMO_OUTCOME))
    + '|' + re.escape(topics.wrench('')) + r'[^/]+'
    + rf'|/lfd/({_HANDS})_hand/(pose|twist|gripper)' + ')$')
#: event topics, subscribed for the node's life (their types are known)
ALWAYS = {topics.DEMO_PHASE: 'lfd_msgs/msg/DemoPhase',
          topics.DEMO_OUTCOME: 'lfd_msgs/msg/DemoOutcome'}


def import_message(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def stamp_kind(cls: Any) -> bool:
    """Whether a message type starts with a stamp (``std_msgs/Header`` or a bare
    ``builtin_interfaces/Time``, as rosgraph_msgs/Clock): its CDR bytes 4..12 are then
    ``sec, nanosec`` of that stamp."""
    fields = list(cls.get_fields_and_field_types().values())
    return bool(fields) and fields[0] in ('std_msgs/Header', 'builtin_interfaces/Time')


def cdr_stamp_ns(data: bytes) -> int:
    """The leading stamp of a serialized message (see :func:`stamp_kind`), in ns."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


class _Stream:
    """One subscription of a recording: what the take sweep needs about it."""

    __slots__ = ('sub', 'topic', 'msgtype', 'stamped', 'is_clock', 'taken', 'last', 'prev')

    def __init__(self, sub: Any, topic: str, msgtype: str, stamped: bool) -> None:
        self.sub, self.topic, self.msgtype = sub, topic, msgtype
        self.stamped = stamped
        self.is_clock = topic == topics.CLOCK
        self.taken = 0
        self.last = self.prev = 0     # the two latest stamps (ns) taken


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
        self.depth = p.depth
        self.bag_root = p.bag_root
        self.robot = p.robot
        # after each stop, a separate process stores the task parameters perceived from the
        # object_topics (PoseStamped) in the bag's metadata, beside the request's annotations,
        # with a warning where they differ by more than 1 cm (lfd_ros.io.task_parameters)
        self.perceive = p.perceive_parameters
        self.object_topics = [t for t in p.object_topics if t]
        self.match_timeout = p.match_timeout
        self.first_message_wait = p.first_message_wait
        self.stop_timeout = p.stop_timeout
        take_period = p.take_period
        self.writer = RecordingWriter(compress=p.compress, flush_period=p.flush_period,
                                      min_free_bytes=p.min_free_mb * 2**20)
        # sim time for the bag's stamps, from the recorded messages; the rclpy clock stays on
        # wall time (its /clock subscription would cost an executor callback per sim step)
        self.use_sim = bool(self.get_parameter('use_sim_time').value)
        if self.use_sim:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self._sim_ns = 0
        self.streams: list[_Stream] = []
        self.events: dict[str, tuple[Any, str, bool]] = {}
        self.subscribed: dict[str, str] = {}
        self.task = ''
        self.demo_id = ''
        self.last_outcome: DemoOutcome | None = None
        self.last_error = ''
        #: called at stop, before the bag closes: ``f(writer) -> dict`` merged into the metadata
        self.on_stop: list[Callable[[RecordingWriter], dict[str, Any]]] = []
        # the stream subscriptions live on a node that no executor spins (see the module doc)
        self.stream_node = rclpy.create_node(
            f'_{self.get_name()}_streams', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        # transient local: the monitor (and any late subscriber) gets the latest status; it
        # subscribes transient local, which a volatile publisher never matched
        self.status_pub = self.create_publisher(
            RecorderStatus, topics.RECORDER_STATUS,
            QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.start_srv = self.create_service(StartRecording, topics.RECORDER_START,
                                             self.start_callback)
        self.stop_srv = self.create_service(StopRecording, topics.RECORDER_STOP,
                                            self.stop_callback)
        self.status_timer = self.create_timer(p.status_period, self.status_callback)
        self.take_timer = self.create_timer(take_period, self.take_callback)
        self.take_timer.cancel()
        for topic, msgtype in ALWAYS.items():
            if self.wanted(topic):
                self.subscribe_event(topic, msgtype)
        # bags of a recorder that was killed (recording.json still there): repaired in the
        # background once their files stop changing, so a restarted recorder is ready at once
        # (only those there before this recorder started: never a bag it is writing itself)
        from lfd_ros.io.repair import interrupted_bags
        self.repaired: list[str] = []
        found = interrupted_bags(self.bag_root)
        if found:
            threading.Thread(target=self._repair_interrupted, args=(found,), name='repair',
                             daemon=True).start()

    def _repair_interrupted(self, bags: list[Any]) -> None:
        from lfd_ros.io.repair import repair_interrupted
        for _ in range(30):
            try:
                reports, later, failed = repair_interrupted(bags)
            except OSError as err:
                self.get_logger().error(f'cannot repair interrupted bags: {err}')
                return
            bags = later
            for report in reports:
                self.repaired.append(str(report.path))
                self.get_logger().warning(
                    f'repaired the interrupted recording {report.path}: {report.messages} '
                    f'messages kept{"; " + report.truncated if report.truncated else ""}')
            for bag, reason in failed:
                self.get_logger().error(f'cannot repair the interrupted recording {bag}: '
                                        f'{reason}')
            if not later:
                return
            time.sleep(1.0)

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

    def _message_class(self, topic: str, msgtype: str) -> Any:
        try:
            cls = import_message(msgtype)
            message_class(msgtype)  # the bag needs its definition too
        except (ImportError, AttributeError, ValueError, BagError):
            return None
        return cls

    def subscribe_event(self, topic: str, msgtype: str) -> None:
        """A low-rate event topic, subscribed for the node's life (executor callbacks)."""
        cls = self._message_class(topic, msgtype)
        if cls is None:
            self.get_logger().warning(f'cannot record {topic}: unknown type {msgtype}')
            return
        stamped = stamp_kind(cls)

        def callback(data: bytes, info: dict[str, int]) -> None:
            self.message_callback(topic, msgtype, data, info, stamped)
        # rclpy calls a two-argument callback with the message info too (not in its types)
        sub = self.create_subscription(cls, topic, callback, 100, raw=True)  # type: ignore[arg-type]
        self.events[topic] = (sub, msgtype, stamped)

    def discover(self) -> dict[str, str]:
        """The wanted stream topics on the graph now, with their types."""
        return {t: types[0] for t, types in self.get_topic_names_and_types()
                if types and t not in self.events and self.wanted(t)}

    def subscribe_streams(self) -> list[str]:
        """Subscribe to every wanted topic now on the graph; returns the problems (an
        unknown type) as text."""
        problems = []
        for topic, msgtype in sorted(self.discover().items()):
            if any(s.topic == topic for s in self.streams):
                continue
            cls = self._message_class(topic, msgtype)
            if cls is None:
                problems.append(f'{topic}: unknown type {msgtype}')
                continue
            sub = self.stream_node.create_subscription(cls, topic, lambda *_: None,
                                                       self.qos_for(topic), raw=True)
            self.streams.append(_Stream(sub, topic, msgtype, stamp_kind(cls)))
        return problems

    def unsubscribe_streams(self) -> None:
        for s in self.streams:
            self.stream_node.destroy_subscription(s.sub)
        self.streams = []

    def wait_matched(self) -> tuple[list[str], list[str]]:
        """Take (and discard) until every stream is matched to all of its publishers and has
        delivered a message or been silent ``first_message_wait`` s since it matched; then
        ``([], silent)``. After ``match_timeout``: ``(unmatched, silent)``."""
        t0 = time.monotonic()
        matched_at: dict[str, float] = {}
        while True:
            now = time.monotonic()
            self.subscribe_streams()
            self.take_all(record=False)
            pending = []
            for s in self.streams:
                publishers = self.count_publishers(s.topic)
                if publishers and s.sub.get_publisher_count() >= publishers:
                    matched_at.setdefault(s.topic, now)
                else:
                    matched_at.pop(s.topic, None)
                    pending.append(s.topic)
            missing = sorted(self.topic_list - {s.topic for s in self.streams}
                             - set(self.events))
            silent = [s.topic for s in self.streams if s.topic in matched_at and not s.taken]
            waiting = [t for t in silent if now - matched_at[t] < self.first_message_wait]
            if not pending and not missing and not waiting and self.streams:
                return [], silent
            if now - t0 > self.match_timeout:
                unmatched = pending + [f'{t} (no publisher)' for t in missing]
                if not self.streams:
                    unmatched.append('no topic on the graph matches '
                                     f'{sorted(self.topic_list) or self._regex_text}')
                return unmatched, silent
            time.sleep(0.005)

    # -- data ----------------------------------------------------------------------------
    def take_all(self, record: bool = True) -> int:
        """Take every queued message of every stream (to the bag when ``record``)."""
        n = 0
        for s in self.streams:
            handle, cls = s.sub.handle, s.sub.msg_type
            while True:
                with handle:
                    taken = handle.take_message(cls, True)
                if taken is None:
                    break
                n += 1
                s.taken += 1
                if s.stamped:
                    s.prev, s.last = s.last, cdr_stamp_ns(taken[0])
                if record:
                    self.message_callback(s.topic, s.msgtype, taken[0], taken[1], s.stamped,
                                          s.is_clock)
        return n

    def take_callback(self) -> None:
        self.take_all()

    def catch_up(self) -> list[str]:
        """Take until every stamped stream has delivered up to the latest stamp any stream has
        (DDS may still be repairing a backlog: reliable resends after a starved moment), within
        ``stop_timeout`` s; returns the streams that did not."""
        self.take_all()
        streams = [s for s in self.streams if s.stamped and s.last]
        if not streams:
            return []
        target = max(s.last for s in streams)
        deadline = time.monotonic() + self.stop_timeout

        def behind() -> list[str]:
            # a stream is done when its next sample would pass the target
            return [s.topic for s in streams
                    if s.last + max(s.last - s.prev, 0) + 1_000_000 < target]
        late = behind()
        while late and time.monotonic() < deadline:
            time.sleep(0.005)
            self.take_all()
            late = behind()
        return late

    def message_callback(self, topic: str, msgtype: str, data: bytes, info: dict[str, int],
                         stamped: bool = False, is_clock: bool = False) -> None:
        if not self.writer.recording:
            return
        source = cdr_stamp_ns(data) if stamped else None
        if self.use_sim:
            if is_clock and source is not None:
                self._sim_ns = max(self._sim_ns, source)
            stamp = source or self._sim_ns
        else:
            stamp = info['received_timestamp']
        self.writer.put(topic, msgtype, stamp, data, info['publication_sequence_number'],
                        source_ns=source)
        if topic == topics.DEMO_OUTCOME:
            self.last_outcome = deserialize_message(data, DemoOutcome)

    # -- services ------------------------------------------------------------------------
    def check_start(self, request: StartRecording.Request) -> None:
        """The limits of StartRecording.srv (RequestError), before anything is subscribed."""
        from lfd_ros.sim.robots import available_robots
        val.check_name(request.task, 'task name')
        val.check_name(request.demo_id, 'demo_id', allow_empty=True)
        val.check_text(request.notes, 'notes')
        if request.robot:
            val.check_choice(request.robot, 'robot', available_robots())
        for key in ('object_pose', 'goal_pose'):
            val.check_finite(pose_to_array(getattr(request.parameters, key)),
                             f'parameters.{key}')

    @staticmethod
    def check_outcome(outcome: DemoOutcome) -> None:
        """The limits of StopRecording.srv's outcome (RequestError)."""
        val.check_name(outcome.demo_id, 'outcome.demo_id', allow_empty=True)
        val.check_text(outcome.message, 'outcome.message')
        val.check_finite([outcome.max_lift, outcome.place_error],
                         'outcome.max_lift / place_error')
        for key in ('object_pose', 'goal_pose'):
            val.check_finite(pose_to_array(getattr(outcome.parameters, key)),
                             f'outcome.parameters.{key}')

    @val.answer_errors(lambda node: node.get_logger().error)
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
            self.check_start(request)
            check_name(request.task, 'task name')
            path, demo_id = bag_path_for(self.bag_root, request.task, request.demo_id)
        except (LfdIOError, val.RequestError) as err:
            return self._start_failed(response, str(err))
        problems = self.subscribe_streams()
        unmatched, silent = self.wait_matched()
        if unmatched:
            self.unsubscribe_streams()
            return self._start_failed(
                response, f'not recording: {len(unmatched)} topic(s) not matched within '
                f'{self.match_timeout:g} s: {", ".join(unmatched)}')
        self.subscribed = {s.topic: s.msgtype for s in self.streams}
        self.subscribed.update({t: mt for t, (_, mt, _) in self.events.items()})
        try:
            metadata = {
                'task': request.task, 'demo_id': demo_id,
                'robot': request.robot or self.robot, 'notes': request.notes,
                'parameters': {
                    'object_pose': pose_to_array(request.parameters.object_pose).tolist(),
                    'goal_pose': pose_to_array(request.parameters.goal_pose).tolist()},
                'outcome': {}, 'topics': sorted(self.subscribed)}
            self.writer.start(path, metadata=metadata)
        except LfdIOError as err:
            self.unsubscribe_streams()
            return self._start_failed(response, str(err))
        self._sim_ns = 0
        self.take_timer.reset()
        self.task, self.demo_id = request.task, demo_id
        self.last_outcome = None
        self.last_error = ''
        response.success = True
        response.bag_path = str(path)
        response.message = f'recording {len(self.subscribed)} topics to {path}'
        if silent:
            response.message += f'; no message yet on {", ".join(silent)}'
        if problems:
            response.message += f'; left out: {"; ".join(problems)}'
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
            self.check_outcome(outcome)
        except val.RequestError as err:
            response.message = f'{err} (still recording: stop again with a valid outcome)'
            return response
        given = bool(outcome.demo_id or outcome.message or outcome.success)
        summary = self.finish(outcome if given else self.last_outcome)
        response.success = not summary.error
        lost = sum(summary.lost.values())
        response.message = summary.error or (
            f'stopped; {sum(summary.counts.values())} messages, {lost} lost'
            + (f' ({", ".join(f"{t}: {n}" for t, n in sorted(summary.lost.items()) if n)})'
               if lost else ''))
        response.bag_path = str(summary.path)
        response.topics = sorted(summary.counts)
        response.message_counts = [summary.counts[t] for t in response.topics]
        response.duration = summary.duration
        response.dropped = summary.dropped
        response.lost_counts = [summary.lost.get(t, 0) for t in response.topics]
        response.published_counts = [summary.published.get(t, summary.counts[t])
                                     for t in response.topics]
        return response

    def finish(self, outcome: DemoOutcome | None, *, note: str = '') -> Any:
        """Close the current bag with its outcome; return its summary."""
        late = self.catch_up()
        self.take_timer.cancel()
        if late:
            self.get_logger().warning(
                f'stopping: {len(late)} topic(s) still behind the others after '
                f'{self.stop_timeout:g} s: {", ".join(late)}')
            self.writer.set_metadata(incomplete_end=late)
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
        for hook in self.on_stop:           # e.g. task parameters perceived from the poses
            try:
                self.writer.set_metadata(**(hook(self.writer) or {}))
            except Exception as err:  # noqa: BLE001 - a hook must not lose the bag
                self.get_logger().error(f'stop hook {hook!r} failed: {err}')
        summary = self.writer.stop()
        self.unsubscribe_streams()
        self.last_error = summary.error
        lost = sum(summary.lost.values())
        self.get_logger().info(
            f'closed {summary.path}: {sum(summary.counts.values())} messages, '
            f'{lost} lost{", error: " + summary.error if summary.error else ""}')
        self.status_callback()
        if self.perceive and not summary.error and summary.path is not None:
            self.perceive_later(summary.path)
        return summary

    def perceive_later(self, bag: Any) -> None:
        """Perceive the bag's task parameters in a child process (nice'd: no GIL or CPU taken
        from the next recording); its warnings go to this node's log output."""
        args = [sys.executable, '-m', 'lfd_ros.io.task_parameters', str(bag)]
        for t in self.object_topics:
            args += ['--object-topic', t]
        try:
            subprocess.Popen(args, preexec_fn=lambda: os.nice(10))  # noqa: S603
        except OSError as err:
            self.get_logger().warning(f'cannot perceive the task parameters of {bag}: {err}')

    def status_callback(self) -> None:
        self.status_pub.publish(conv.recorder_status(
            self.writer, self.get_clock().now().to_msg(), task=self.task, demo_id=self.demo_id,
            error=self.last_error, cls=RecorderStatus))

    def shutdown(self, reason: str) -> None:
        """Close an open recording (on SIGINT/SIGTERM or exit)."""
        if self.writer.active:
            self.finish(self.last_outcome, note=reason)


def main(args: list[str] | None = None) -> None:
    """Run the recorder; a stop (SIGINT/SIGTERM) closes an open recording first."""
    sys.exit(runtime.run(RecorderNode, 'recorder', args,
                         on_stop=lambda node, reason: node.shutdown(reason or 'shutdown'),
                         helper_nodes=lambda node: [node.stream_node]))


if __name__ == '__main__':
    main(sys.argv)
