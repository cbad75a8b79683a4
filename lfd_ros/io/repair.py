"""Making an interrupted recording readable again (``lfd bag repair``), without rclpy.

A recorder killed with SIGKILL leaves its bag directory with an MCAP file that has no summary
section and no footer (and maybe a torn last record), and no ``metadata.yaml``; rosbags (and
``ros2 bag``) cannot open it. Every chunk the recorder flushed before it died is complete in the
file, though: the MCAP data section is a sequence of self-delimiting records.

:func:`repair_bag` reads the data section record by record with the ``mcap`` package's stream
reader (schemas, channels and the messages of each complete chunk), stops at the first record
that is cut off or unreadable, and writes the salvaged messages into a fresh bag through
:class:`lfd_ros.io.bags.BagWriter` — so the result has the same MCAP layout, summary and
``metadata.yaml`` as any bag this project writes. The demonstration metadata comes from the
``recording.json`` the recorder keeps beside the MCAP file while recording (or from an existing
``metadata.yaml``), with ``recording.repaired = true`` added. The damaged file is replaced
(or kept as ``<name>.mcap.damaged`` on request).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lfd_ros.io.bags import BagWriter, bag_info, custom_data, message_class
from lfd_ros.io.errors import BagError
from lfd_ros.io.recording import SIDECAR


@dataclass(frozen=True)
class RepairReport:
    """Outcome of :func:`repair_bag`."""

    path: Path
    repaired: bool  # False: the bag was readable, nothing done
    messages: int  # messages in the repaired bag
    topics: dict[str, int]
    skipped_topics: tuple[str, ...]  # channels whose type is unknown (left out)
    truncated: str  # why the scan stopped early ('' if it reached the footer)


def bag_is_readable(path: Path) -> bool:
    """True when the bag opens and its summary matches (``metadata.yaml`` present and valid)."""
    if not (path / 'metadata.yaml').exists():
        return False
    try:
        bag_info(path)
    except (BagError, Exception):  # noqa: BLE001 - any failure means "needs repair"
        return False
    return True


def _mcap_file(path: Path) -> Path:
    files = sorted(path.glob('*.mcap'))
    if not files:
        msg = f'{path} holds no .mcap file (only MCAP bags can be repaired)'
        raise BagError(msg)
    if len(files) > 1:
        msg = f'{path} holds {len(files)} .mcap files; expected one'
        raise BagError(msg)
    return files[0]


def _metadata(path: Path) -> dict[str, Any]:
    sidecar = path / SIDECAR
    if sidecar.exists():
        try:
            data = json.loads(sidecar.read_text())
        except (OSError, json.JSONDecodeError):
            data = {}
        meta = data.get('lfd') if isinstance(data, dict) else None
        if isinstance(meta, dict):
            return meta
    if (path / 'metadata.yaml').exists():
        try:
            return custom_data(path)
        except BagError:
            return {}
    return {}


def _compressed(path: Path) -> bool:
    try:
        return bool(json.loads((path / SIDECAR).read_text()).get('compress', False))
    except (OSError, json.JSONDecodeError, AttributeError):
        return False


def _salvage(src: Path, out: BagWriter) -> tuple[int, dict[str, int], tuple[str, ...], str]:
    """Copy every readable message of ``src`` (an MCAP file) into ``out``."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    skipped: set[str] = set()
    counts: dict[str, int] = {}
    reason = 'no footer (the recording was interrupted)'
    with src.open('rb') as fh:
        reader = StreamReader(fh, record_size_limit=2**31)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    msgtype = schemas.get(record.schema_id, '')
                    channels[record.id] = (record.topic, msgtype)
                    try:
                        message_class(msgtype)
                        out.add_topic(record.topic, msgtype)
                    except BagError:
                        skipped.add(record.topic)
                elif isinstance(record, Message):
                    topic, msgtype = channels.get(record.channel_id, ('', ''))
                    if not topic or topic in skipped:
                        continue
                    out.write(topic, msgtype, record.log_time, record.data)
                    counts[topic] = counts.get(topic, 0) + 1
                elif isinstance(record, Footer):
                    reason = ''
        except EndOfFile:
            reason = 'the file ends without a footer (an interrupted recording)'
        except Exception as err:  # noqa: BLE001 - a torn record: keep what came before it
            reason = f'stopped at a damaged or cut-off record ({type(err).__name__}: {err})'
    return sum(counts.values()), counts, tuple(sorted(skipped)), reason


def repair_bag(path: str | Path, *, force: bool = False,
               keep_original: bool = False) -> RepairReport:
    """Rebuild the MCAP summary and ``metadata.yaml`` of an interrupted recording at ``path``.

    A readable bag is left alone unless ``force``. Raises :class:`BagError` when ``path`` is not
    a bag directory with one MCAP file, or when nothing can be salvaged.
    """
    path = Path(path)
    if not path.is_dir():
        msg = f'{path} is not a bag directory'
        raise BagError(msg)
    src = _mcap_file(path)
    if not force and bag_is_readable(path):
        info = bag_info(path)
        return RepairReport(path, False, info.message_count,
                            {t: n for t, (_, n) in info.topics.items()}, (), '')
    meta = dict(_metadata(path))
    recording = dict(meta.get('recording') or {})
    recording['repaired'] = True
    meta['recording'] = recording
    work = path.parent / f'.{path.name}.repair'
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    tmp_bag = work / path.name
    try:
        out = BagWriter(tmp_bag, compress=_compressed(path), metadata=meta)
        out.open()
        try:
            n, counts, skipped, reason = _salvage(src, out)
        finally:
            out.close()
        new_mcap = tmp_bag / f'{path.name}.mcap'
        if keep_original:
            src.replace(src.with_name(src.name + '.damaged'))
        new_mcap.replace(path / f'{path.name}.mcap')
        if src.name != f'{path.name}.mcap' and src.exists():
            src.unlink()
        (tmp_bag / 'metadata.yaml').replace(path / 'metadata.yaml')
    finally:
        shutil.rmtree(work, ignore_errors=True)
    sidecar = path / SIDECAR
    if sidecar.exists():
        sidecar.unlink()
    return RepairReport(path, True, n, counts, skipped, reason)


def interrupted_bags(root: str | Path) -> list[Path]:
    """Bag directories under ``root`` (``<root>/<task>/<bag>/``) whose recording never closed:
    the recorder's ``recording.json`` sidecar is still there (it is removed on a clean close)."""
    root = Path(root)
    if not root.is_dir():
        return []
    return sorted(p.parent for p in root.glob(f'*/*/{SIDECAR}') if p.parent.is_dir())


def repair_interrupted(bags: list[Path], *, quiet_s: float = 2.0, now: float | None = None,
                       ) -> tuple[list[RepairReport], list[Path], list[tuple[Path, str]]]:
    """Repair each interrupted bag of ``bags`` (from :func:`interrupted_bags`) whose files have
    not changed for ``quiet_s`` seconds (a live recorder flushes at least every second, so a bag
    that is still being written is left alone). Returns the reports, the bags left for later (still
    changing) and the bags that could not be repaired, with the reason; it raises nothing for one
    bad bag.
    """
    import time as _time
    now = _time.time() if now is None else now
    reports: list[RepairReport] = []
    later: list[Path] = []
    failed: list[tuple[Path, str]] = []
    for bag in bags:
        if not (bag / SIDECAR).exists():
            continue                    # closed or repaired meanwhile
        try:
            changed = max(f.stat().st_mtime for f in bag.iterdir() if f.is_file())
        except (OSError, ValueError):
            later.append(bag)
            continue
        if now - changed < quiet_s:
            later.append(bag)
            continue
        try:
            reports.append(repair_bag(bag, force=True))
        except BagError as err:
            failed.append((bag, str(err)))
    return reports, later, failed
