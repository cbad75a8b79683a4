"""``lfd bag info PATH`` and ``lfd bag repair PATH``: look at a bag, repair an interrupted one."""

from __future__ import annotations

import argparse
import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from lfd_ros.commands import CommandError
from lfd_ros.io.bags import bag_info, read_bag
from lfd_ros.io.recording import stream_rates
from lfd_ros.io.repair import repair_bag

NAME = 'bag'
HELP = 'inspect a bag (info) or make an interrupted recording readable again (repair)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='bag_command', metavar='ACTION')
    info = sub.add_parser('info', help='duration, topics with types and counts, metadata')
    info.add_argument('path', type=Path, help='bag directory')
    info.add_argument('--json', action='store_true', help='print the summary as JSON')
    rep = sub.add_parser('repair', help='rebuild metadata.yaml and the MCAP summary')
    rep.add_argument('path', type=Path, help='bag directory of an interrupted recording')
    rep.add_argument('--force', action='store_true', help='rewrite even a readable bag')
    rep.add_argument('--keep-original', action='store_true',
                     help='keep the damaged file as <name>.mcap.damaged')


def _check_dir(path: Path) -> None:
    if not path.exists():
        msg = f'{path} does not exist'
        raise CommandError(msg)
    if not path.is_dir():
        msg = f'{path} is not a bag directory'
        raise CommandError(msg)


def info(path: Path, *, as_json: bool) -> int:
    _check_dir(path)
    if not (path / 'metadata.yaml').exists():
        hint = ' (an interrupted recording?)' if any(path.glob('*.mcap')) else ''
        msg = f'{path} has no metadata.yaml{hint}: run "lfd bag repair {path}"'
        raise CommandError(msg)
    meta = bag_info(path)
    if as_json:
        print(json.dumps({'path': str(meta.path), 'storage': meta.storage,
                          'duration_s': meta.duration_ns / 1e9, 'start_ns': meta.start_ns,
                          'message_count': meta.message_count,
                          'topics': {t: {'type': ty, 'count': n}
                                     for t, (ty, n) in meta.topics.items()},
                          'custom_data': meta.custom_data}, indent=2, sort_keys=True))
        return 0
    start = datetime.fromtimestamp(meta.start_ns / 1e9, tz=UTC)
    size = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    print(f'bag:       {meta.path}')
    print(f'storage:   {meta.storage}, {size / 1e6:.1f} MB')
    print(f'duration:  {meta.duration_ns / 1e9:.3f} s')
    print(f'start:     {start.isoformat()} ({meta.start_ns} ns)')
    print(f'messages:  {meta.message_count}')
    width = max((len(t) for t in meta.topics), default=5)
    rates, lost, source = topic_rates(path, meta)
    print(f'topics ({source}; "lost": counted by the recorder):')
    print(f'  {"topic":<{width}}  {"count":>9}  {"rate Hz":>9}  {"expected":>9}  {"lost":>6}'
          '  type')
    for topic, (msgtype, count) in sorted(meta.topics.items()):
        r = rates.get(topic, {})
        got = f'{r["achieved"]:9.1f}' if 'achieved' in r else f'{"-":>9}'
        exp = f'{r["expected"]:9.1f}' if 'expected' in r else f'{"-":>9}'
        n_lost = f'{lost[topic]:>6}' if topic in lost else f'{"-":>6}'
        print(f'  {topic:<{width}}  {count:>9}  {got}  {exp}  {n_lost}  {msgtype}')
    if meta.custom_data:
        print('lfd metadata:')
        for key, value in sorted(meta.custom_data.items()):
            print(f'  {key}: {json.dumps(value, sort_keys=True)}')
    return 0


def topic_rates(path: Path, meta: Any) -> tuple[dict[str, dict[str, float]], dict[str, int],
                                               str]:
    """Per topic: the achieved rate against the expected one (the publisher's period, the
    median interval of a periodic stream), from the recorder's metadata, else from the bag's
    timestamps; and the losses the recorder counted (empty for bags without them)."""
    rec = meta.custom_data.get('recording') or {}
    lost = {str(k): int(v) for k, v in (rec.get('lost') or {}).items()}
    if rec.get('rates'):
        return dict(rec['rates']), lost, 'rates from the recorder'
    stamps: dict[str, list[int]] = {}
    for m in read_bag(path, raw=True):
        stamps.setdefault(m.topic, []).append(m.timestamp)
    return stream_rates(stamps), lost, 'rates from the bag timestamps'


def repair(path: Path, *, force: bool, keep_original: bool) -> int:
    _check_dir(path)
    report = repair_bag(path, force=force, keep_original=keep_original)
    if not report.repaired:
        print(f'{path}: readable, nothing to repair ({report.messages} messages); '
              'use --force to rewrite it')
        return 0
    print(f'{path}: repaired, {report.messages} messages on {len(report.topics)} topics')
    if report.truncated:
        print(f'  scan: {report.truncated}')
    if report.skipped_topics:
        print(f'  left out (unknown types): {", ".join(report.skipped_topics)}')
    return 0


def run(args: argparse.Namespace) -> int:
    if args.bag_command == 'info':
        return info(args.path, as_json=args.json)
    if args.bag_command == 'repair':
        return repair(args.path, force=args.force, keep_original=args.keep_original)
    msg = 'expected an action: "lfd bag info PATH" or "lfd bag repair PATH"'
    raise CommandError(msg)
