"""``lfd replay``: republish a bag over DDS at 1x (or faster), with ``/clock``.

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
HELP = 'republish a bag at 1x or faster, with /clock'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', help='a bag directory')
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


def run(args: argparse.Namespace) -> int:
    from lfd_ros.io.bags import bag_info, read_bag
    if args.rate <= 0:
        raise CommandError(f'--rate must be positive, got {args.rate}')
    path = Path(args.bag)
    info = bag_info(path)
    topics = {t: mt for t, (mt, _) in info.topics.items()
              if args.topics is None or t in args.topics}
    if args.topics:
        missing = sorted(set(args.topics) - set(info.topics))
        if missing:
            raise CommandError(f'bag {path} has no topic(s) {missing}; it has '
                               f'{sorted(info.topics)}')
    if not topics or info.message_count == 0:
        raise CommandError(f'bag {path} has no messages to replay')
    classes = {t: message_type(mt) for t, mt in topics.items()}

    import rclpy
    from rosgraph_msgs.msg import Clock

    rclpy.init()
    node = rclpy.create_node('lfd_replay')
    try:
        pubs = {t: node.create_publisher(cls, t, REPLAY_DEPTH) for t, cls in classes.items()}
        clock_pub = (None if args.no_clock
                     else node.create_publisher(Clock, '/clock', REPLAY_DEPTH))
        time.sleep(max(args.delay, 0.0))
        count = 0
        t_bag0: int | None = None
        wall0 = 0.0
        last_clock = -1
        for m in read_bag(path, topics=list(topics), raw=True):
            if t_bag0 is None:
                t_bag0, wall0 = m.timestamp, time.monotonic()
            due = wall0 + (m.timestamp - t_bag0) / 1e9 / args.rate
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if clock_pub is not None and m.timestamp != last_clock:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(int(m.timestamp), 1_000_000_000)
                clock_pub.publish(msg)
                last_clock = m.timestamp
            pubs[m.topic].publish(bytes(m.data))
            count += 1
        span = (last_clock - (t_bag0 or 0)) / 1e9 if last_clock > 0 else 0.0
        print(f'replayed {count} messages on {len(pubs)} topic(s), {span:.2f} s of bag time '
              f'at {args.rate:g}x')
    except KeyboardInterrupt:
        print('lfd replay: interrupted')
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
