"""The recorder's stream subscriptions: found on the graph, subscribed raw (CDR bytes) on a
helper node that no executor spins, matched before a recording starts, and taken in sweeps.

A sweep (:meth:`StreamSet.take_all`) takes every queued message of every subscription
(``Subscription.handle.take_message``, what an executor calls) and hands it on: the executor's
cost per message (wait set, task: ~80 us) is paid once per sweep instead. The subscription
queues are ``depth`` deep (2 s of a 1 kHz topic), so a sweep delayed by a busy machine loses
nothing. At a stop, :meth:`StreamSet.catch_up` takes until every stamped stream has reached the
latest stamp any of them has (a reliable transport may still be repairing a backlog).
"""

from __future__ import annotations

import importlib
import re
import struct
import time
from collections.abc import Callable
from typing import Any

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lfd_ros import topics
from lfd_ros.io.bags import message_class
from lfd_ros.io.errors import BagError

_HANDS = '|'.join(topics.HANDS)
#: the state topics (each wrench sensor's, not the throttled copies: the same messages again)
DEFAULT_REGEX = (
    '^(' + '|'.join(re.escape(t) for t in (
        topics.CLOCK, topics.JOINT_STATES, topics.IMU, topics.OBJECT_POSE, topics.GOAL_POSE,
        topics.DEMO_PHASE, topics.DEMO_OUTCOME))
    + '|' + re.escape(topics.wrench('')) + rf'(?:(?!{topics.THROTTLE_SUFFIX}$)[^/])+'
    + rf'|/lfd/({_HANDS})_hand/(pose|twist|gripper)' + ')$')
#: event topics, subscribed for the node's life (their types are known)
ALWAYS = {topics.DEMO_PHASE: 'lfd_msgs/msg/DemoPhase',
          topics.DEMO_OUTCOME: 'lfd_msgs/msg/DemoOutcome'}

#: ``handler(topic, msgtype, data, info, stamped, is_clock)``: a message taken to record
Handler = Callable[[str, str, bytes, dict[str, int], bool, bool], None]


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
    return int(sec) * 1_000_000_000 + int(nanosec)


def recordable_class(msgtype: str) -> Any:
    """The message class of ``msgtype`` if it can be recorded (its rclpy class and its
    definition for the bag are known), else None."""
    try:
        cls = import_message(msgtype)
        message_class(msgtype)  # the bag needs its definition too
    except (ImportError, AttributeError, ValueError, BagError):
        return None
    return cls


class Stream:
    """One subscription of a recording: what the take sweep needs about it."""

    __slots__ = ('sub', 'topic', 'msgtype', 'stamped', 'is_clock', 'taken', 'last', 'prev')

    def __init__(self, sub: Any, topic: str, msgtype: str, stamped: bool) -> None:
        self.sub, self.topic, self.msgtype = sub, topic, msgtype
        self.stamped = stamped
        self.is_clock = topic == topics.CLOCK
        self.taken = 0
        self.last = self.prev = 0     # the two latest stamps (ns) taken


class BagFeed:
    """Where a taken message goes: into ``writer`` while it records, stamped with the
    message's own header stamp when ``use_sim`` (else the latest ``/clock`` recorded), without
    it the DDS receive time; ``on_outcome(data)`` sees each DemoOutcome. The node's rclpy clock
    itself stays on wall time, so an idle recorder does not take ``/clock`` at the simulation's
    rate."""

    def __init__(self, writer: Any, *, use_sim: bool, on_outcome: Callable[[bytes], None]
                 ) -> None:
        self.writer, self.use_sim, self.on_outcome = writer, use_sim, on_outcome
        self.sim_ns = 0

    def __call__(self, topic: str, msgtype: str, data: bytes, info: dict[str, int],
                 stamped: bool = False, is_clock: bool = False) -> None:
        if not self.writer.recording:
            return
        source = cdr_stamp_ns(data) if stamped else None
        if self.use_sim:
            if is_clock and source is not None:
                self.sim_ns = max(self.sim_ns, source)
            stamp = source or self.sim_ns
        else:
            stamp = info['received_timestamp']
        self.writer.put(topic, msgtype, stamp, data, info['publication_sequence_number'],
                        source_ns=source)
        if topic == topics.DEMO_OUTCOME:
            self.on_outcome(data)


class StreamSet:
    """The subscriptions of the recordings of ``node`` (graph queries, the event topics) and
    ``helper`` (the node no executor spins: the streams): the topics ``wanted(topic)``; each
    message to record goes to ``handler``."""

    def __init__(self, node: Any, helper: Any, *, depth: int, wanted: Callable[[str], bool],
                 handler: Handler) -> None:
        self.node, self.helper, self.depth = node, helper, depth
        self.wanted, self.handler = wanted, handler
        self.streams: list[Stream] = []
        #: the event topics, subscribed for the node's life: ``(subscription, msgtype, stamped)``
        self.events: dict[str, tuple[Any, str, bool]] = {}

    def subscribe_event(self, topic: str, msgtype: str) -> bool:
        """A low-rate event topic, subscribed for the node's life (executor callbacks); False
        for an unknown type."""
        cls = recordable_class(msgtype)
        if cls is None:
            return False
        stamped = stamp_kind(cls)

        def callback(data: bytes, info: dict[str, int]) -> None:
            self.handler(topic, msgtype, data, info, stamped, False)
        # rclpy calls a two-argument callback with the message info too (not in its types)
        sub = self.node.create_subscription(cls, topic, callback, 100, raw=True)
        self.events[topic] = (sub, msgtype, stamped)
        return True

    def topics(self) -> dict[str, str]:
        """Every subscribed topic (streams and events) with its type."""
        out = {s.topic: s.msgtype for s in self.streams}
        out.update({t: mt for t, (_, mt, _) in self.events.items()})
        return out

    def qos_for(self, topic: str) -> QoSProfile:
        """Depth sized for the rate; reliability/durability compatible with every publisher."""
        qos = QoSProfile(depth=self.depth)
        infos = self.node.get_publishers_info_by_topic(topic)
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         for i in infos):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        return qos

    def discover(self) -> dict[str, str]:
        """The wanted stream topics on the graph now, with their types."""
        return {t: types[0] for t, types in self.node.get_topic_names_and_types()
                if types and t not in self.events and self.wanted(t)}

    def subscribe(self) -> list[str]:
        """Subscribe to every wanted topic now on the graph; returns the problems (an
        unknown type) as text."""
        problems = []
        for topic, msgtype in sorted(self.discover().items()):
            if any(s.topic == topic for s in self.streams):
                continue
            cls = recordable_class(msgtype)
            if cls is None:
                problems.append(f'{topic}: unknown type {msgtype}')
                continue
            sub = self.helper.create_subscription(cls, topic, lambda *_: None,
                                                  self.qos_for(topic), raw=True)
            self.streams.append(Stream(sub, topic, msgtype, stamp_kind(cls)))
        return problems

    def unsubscribe(self) -> None:
        for s in self.streams:
            self.helper.destroy_subscription(s.sub)
        self.streams = []

    def wait_matched(self, listed: set[str], *, match_timeout: float, first_message_wait: float,
                     regex_text: str) -> tuple[list[str], list[str]]:
        """Take (and discard) until every stream is matched to all of its publishers and has
        delivered a message or been silent ``first_message_wait`` s since it matched, and every
        ``listed`` topic is subscribed; then ``([], silent)``. After ``match_timeout``:
        ``(unmatched, silent)``."""
        t0 = time.monotonic()
        matched_at: dict[str, float] = {}
        while True:
            now = time.monotonic()
            self.subscribe()
            self.take_all(record=False)
            pending = []
            for s in self.streams:
                publishers = self.node.count_publishers(s.topic)
                if publishers and s.sub.get_publisher_count() >= publishers:
                    matched_at.setdefault(s.topic, now)
                else:
                    matched_at.pop(s.topic, None)
                    pending.append(s.topic)
            missing = sorted(listed - {s.topic for s in self.streams} - set(self.events))
            silent = [s.topic for s in self.streams if s.topic in matched_at and not s.taken]
            waiting = [t for t in silent if now - matched_at[t] < first_message_wait]
            if not pending and not missing and not waiting and self.streams:
                return [], silent
            if now - t0 > match_timeout:
                unmatched = pending + [f'{t} (no publisher)' for t in missing]
                if not self.streams:
                    unmatched.append('no topic on the graph matches '
                                     f'{sorted(listed) or regex_text}')
                return unmatched, silent
            time.sleep(0.005)

    def take_all(self, record: bool = True) -> int:
        """Take every queued message of every stream (to the handler when ``record``)."""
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
                    self.handler(s.topic, s.msgtype, taken[0], taken[1], s.stamped, s.is_clock)
        return n

    def catch_up(self, timeout: float) -> list[str]:
        """Take until every stamped stream has delivered up to the latest stamp any stream has
        (DDS may still be repairing a backlog: reliable resends after a starved moment), within
        ``timeout`` s; returns the streams that did not."""
        self.take_all()
        streams = [s for s in self.streams if s.stamped and s.last]
        if not streams:
            return []
        target = max(s.last for s in streams)
        deadline = time.monotonic() + timeout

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
