"""``lfd replay``: republish a bag, or every bag of a task folder, over DDS at 1x or faster.

With a folder, the live segmenter (when one runs) is reset before each demonstration, and
``--recognize`` asks the skill server's recognizer which task each one shows.

Every topic of the bag gets an rclpy publisher of its type and the recorded CDR bytes are
published as they are (``Publisher.publish(bytes)``, no deserialization), paced by the bag's
receive timestamps divided by ``--rate``; ``/clock`` (rosgraph_msgs/Clock) carries the bag time
of each message, so nodes with ``use_sim_time`` run on the recording's time, exactly as live.
"""

from __future__ import annotations

import argparse
import importlib
import time
from pathlib import Path
from typing import Any

from lfd_ros.commands import CommandError

NAME = 'replay'
REPLAY_DEPTH = 1000  # publisher history: a slow subscriber catches up instead of losing data
HELP = ('republish a bag or a folder of bags at 1x or faster, with /clock (through the live '
        'segmenter and the recognizer)')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', help='a bag directory, or a folder of bags (bags/<task>/)')
    parser.add_argument('--recognize', action='store_true',
                        help='after each bag, ask the skill server which task it shows')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (1.0)')
    parser.add_argument('--topics', nargs='+', default=None, help='only these topics')
    parser.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    parser.add_argument('--delay', type=float, default=1.0,
                        help='seconds to wait after creating the publishers, for discovery (1.0)')


def message_type(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``; :class:`CommandError` if unavailable."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError, IndexError):
        raise CommandError(f'message type {msgtype!r} is not available to rclpy') from None


def bag_topics(path: Path, wanted: list[str] | None) -> dict[str, str]:
    """The topics of a bag to replay, with their types; errors name what is missing."""
    from lfd_ros.io.bags import bag_info

    info = bag_info(path)
    if wanted:
        missing = sorted(set(wanted) - set(info.topics))
        if missing:
            raise CommandError(f'bag {path} has no topic(s) {missing}; it has '
                               f'{sorted(info.topics)}')
    topics = {t: mt for t, (mt, _) in info.topics.items() if wanted is None or t in wanted}
    if not topics or info.message_count == 0:
        raise CommandError(f'bag {path} has no messages to replay')
    return topics


class Replayer:
    """Publishes bags on one node: a publisher per topic (created on first use) and /clock."""

    def __init__(self, node: Any, *, clock: bool, rate: float) -> None:
        from rosgraph_msgs.msg import Clock

        self.node = node
        self.rate = rate
        self.pubs: dict[str, Any] = {}
        self.clock_cls = Clock
        self.clock_pub = node.create_publisher(Clock, '/clock', REPLAY_DEPTH) if clock else None
        self.last_clock = -1

    def prepare(self, topics: dict[str, str]) -> bool:
        """Create the publishers a bag needs; True when some were new (discovery needed)."""
        new = [t for t in topics if t not in self.pubs]
        for topic in new:
            self.pubs[topic] = self.node.create_publisher(message_type(topics[topic]), topic,
                                                          REPLAY_DEPTH)
        return bool(new)

    def play(self, path: Path, topics: dict[str, str]) -> tuple[int, float]:
        """Republish one bag, paced by its receive stamps / rate; returns (messages, bag s)."""
        from lfd_ros.io.bags import read_bag

        count = 0
        t_bag0: int | None = None
        wall0 = 0.0
        for m in read_bag(path, topics=list(topics), raw=True):
            if t_bag0 is None:
                t_bag0, wall0 = m.timestamp, time.monotonic()
            wait = wall0 + (m.timestamp - t_bag0) / 1e9 / self.rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if self.clock_pub is not None and m.timestamp != self.last_clock:
                msg = self.clock_cls()
                msg.clock.sec, msg.clock.nanosec = divmod(int(m.timestamp), 1_000_000_000)
                self.clock_pub.publish(msg)
                self.last_clock = m.timestamp
            self.pubs[m.topic].publish(bytes(m.data))
            count += 1
            last = m.timestamp
        return count, ((last - t_bag0) / 1e9 if t_bag0 is not None else 0.0)


def call_if_present(node: Any, srv_type: Any, name: str, request: Any,
                    timeout: float = 30.0) -> Any | None:
    """Call a service when a node offers it (None when none does within 0.5 s, or when it
    does not answer within ``timeout``)."""
    from lfd_ros.client import ClientTimeoutError, call

    client = node.create_client(srv_type, name)
    try:
        return call(node, client, request, timeout, ready_timeout=0.5)
    except ClientTimeoutError:
        return None
    finally:
        node.destroy_client(client)


def run(args: argparse.Namespace) -> int:
    from lfd_ros.io.bags import find_bags

    if args.rate <= 0:
        raise CommandError(f'--rate must be positive, got {args.rate}')
    path = Path(args.bag)
    if not path.exists():
        raise CommandError(f'bag {path} does not exist')
    bags = find_bags(path)
    if not bags:
        raise CommandError(f'{path} holds no bags')
    plan = [(bag, bag_topics(bag, args.topics)) for bag in bags]

    import rclpy
    from std_srvs.srv import Trigger

    from lfd_msgs.srv import RecognizeTask

    from lfd_ros import topics as names

    rclpy.init()
    node = rclpy.create_node('lfd_replay')
    try:
        player = Replayer(node, clock=not args.no_clock, rate=args.rate)
        for bag, topics in plan:
            if player.prepare(topics):
                time.sleep(max(args.delay, 0.0))
            if len(plan) > 1:
                # a new demonstration: the live segmenter starts afresh (when one runs)
                call_if_present(node, Trigger, names.SEGMENTER_RESET, Trigger.Request())
            t0 = time.monotonic()
            count, span = player.play(bag, topics)
            wall = time.monotonic() - t0
            print(f'replayed {count} messages on {len(topics)} topic(s) of {bag.name}, '
                  f'{span:.2f} s of bag time at {args.rate:g}x ({span / max(wall, 1e-9):.1f}x '
                  f'achieved)', flush=True)
            if args.recognize:
                reply = call_if_present(node, RecognizeTask, names.RECOGNIZE_TASK,
                                        RecognizeTask.Request(bag_path=str(bag.resolve())))
                if reply is None:
                    print('  recognizer: no skill server running')
                elif not reply.success:
                    print(f'  recognizer: {reply.message}')
                else:
                    what = reply.task if reply.known else 'unknown task'
                    print(f'  recognized: {what} (confidence {reply.confidence:.2f})')
    except KeyboardInterrupt:
        print('lfd replay: interrupted')
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
