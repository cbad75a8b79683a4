"""Reading and writing rosbag2 bags: the one place that does it, with ``rosbags`` (no rclpy).

Bags are MCAP by default (profile ``ros2``, readable by ``ros2 bag`` and Foxglove), sqlite3 on
request and always readable. ``metadata.yaml`` is written in version 9 of the rosbag2 format, with
this project's demonstration metadata as ``custom_data`` (key ``lfd``, a JSON document).

The typestore is ROS 2 Jazzy's plus the ``lfd_msgs`` messages parsed from their ``.msg`` files, so
offline code can (de)serialize every message of the graph without a ROS installation.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from lfd_ros.io.errors import BagArgumentError, BagError

LFD_MSGS = 'lfd_msgs'
CUSTOM_DATA_KEY = 'lfd'
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


def msg_dirs() -> list[Path]:
    """Where the ``lfd_msgs`` ``.msg`` files can be: the source tree, then installed prefixes."""
    candidates = []
    env_dir = os.environ.get('LFD_MSGS_DIR')
    if env_dir:
        candidates.append(Path(env_dir))
    candidates.append(Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg')
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / LFD_MSGS / 'msg')
    return [c for c in candidates if c.is_dir() and any(c.glob('*.msg'))]


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The ROS 2 Jazzy typestore with the ``lfd_msgs`` messages registered.

    Raises:
        BagError: the lfd_msgs .msg files are found nowhere (msg_defs/msg, $LFD_MSGS_DIR,
            $AMENT_PREFIX_PATH/share/lfd_msgs/msg).
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    dirs = msg_dirs()
    if not dirs:
        msg = ('cannot find the lfd_msgs .msg files (looked in msg_defs/msg, $LFD_MSGS_DIR and '
               '$AMENT_PREFIX_PATH/share/lfd_msgs/msg)')
        raise BagError(msg)
    types: dict[str, Any] = {}
    for path in sorted(dirs[0].glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{LFD_MSGS}/msg/{path.stem}'))
    store.register(types)
    return store


def msgtype_name(msgtype: str) -> str:
    """Normalize ``pkg/Type`` to ``pkg/msg/Type``."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return msgtype


def serialize(message: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (the same bytes rclpy puts on the wire)."""
    return bytes(typestore().serialize_cdr(message, msgtype_name(msgtype)))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """A rosbags message object from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype_name(msgtype))


def message_class(msgtype: str) -> Any:
    """The rosbags dataclass of a message type, e.g. ``message_class('std_msgs/msg/Header')``.

    Raises:
        BagError: ``name`` is neither a Jazzy nor an lfd_msgs message type.
    """
    name = msgtype_name(msgtype)
    try:
        return typestore().types[name]
    except KeyError:
        msg = f'unknown message type {name!r} (not in Jazzy nor lfd_msgs)'
        raise BagError(msg) from None


@dataclass(frozen=True)
class BagMessage:
    """One message read from a bag."""

    topic: str
    msgtype: str
    timestamp: int  # receive time, ns
    data: Any  # deserialized message, or raw CDR bytes when read with raw=True


@dataclass(frozen=True)
class BagInfo:
    """Summary of a bag, as ``ros2 bag info`` gives it."""

    path: Path
    storage: str
    duration_ns: int
    start_ns: int
    message_count: int
    topics: dict[str, tuple[str, int]]  # topic -> (msgtype, count)
    custom_data: dict[str, Any] = field(default_factory=dict)


class BagWriter:
    """Write one bag. Use as a context manager; the bag is only complete after ``close``.

    >>> with BagWriter('out/demo_0') as bag:               # doctest: +SKIP
    ...     bag.write('/joint_states', 'sensor_msgs/msg/JointState', t_ns, msg)

    Raises:
        BagArgumentError: an unknown ``storage`` (a ``ValueError`` too; the message lists the valid
            ones).
        BagError: the bag already exists.
    """

    def __init__(self, path: str | Path, *, storage: str = 'mcap', compress: bool = False,
                 metadata: dict[str, Any] | None = None) -> None:
        if storage not in STORAGES:
            msg = f'unknown bag storage {storage!r}; valid: {sorted(STORAGES)}'
            raise BagArgumentError(msg)
        self.path = Path(path)
        if self.path.exists():
            msg = f'bag {self.path} already exists'
            raise BagError(msg)
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        if compress:
            mode = CompressionMode.STORAGE if storage == 'mcap' else CompressionMode.MESSAGE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        self._connections: dict[str, Connection] = {}
        self._metadata: dict[str, Any] = dict(metadata or {})
        self._open = False

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Create the bag (and its folder).

        Raises:
            BagError: the bag cannot be created (the OS error's reason).
        """
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer.open()
        except OSError as err:
            msg = f'cannot create bag {self.path}: {err.strerror or err}'
            raise BagError(msg) from None
        self._open = True

    def set_metadata(self, **items: Any) -> None:
        """Add demonstration metadata (JSON-serializable), stored in metadata.yaml on close."""
        self._metadata.update(items)

    def add_topic(self, topic: str, msgtype: str, *, offered_qos: Sequence[Any] = ()) -> None:
        """Declare a topic before its first message (``write`` does it on demand)."""
        if topic in self._connections:
            return
        name = msgtype_name(msgtype)
        message_class(name)  # validates the type
        self._connections[topic] = self._writer.add_connection(
            topic, name, typestore=typestore(), offered_qos_profiles=offered_qos)

    def write(self, topic: str, msgtype: str, timestamp: int, message: Any) -> None:
        """Write a message: a rosbags message object, or CDR bytes (rclpy ``raw=True``)."""
        if topic not in self._connections:
            self.add_topic(topic, msgtype)
        data = message if isinstance(message, (bytes, bytearray, memoryview)) else serialize(
            message, msgtype)
        self._writer.write(self._connections[topic], int(timestamp), bytes(data))

    def flush(self) -> None:
        """Write what is buffered to the file now (MCAP: close the pending chunk).

        rosbags' MCAP writer keeps a chunk in memory until it reaches 1 MiB; a recorder calls this
        periodically so that a killed process loses at most one flush period of data (the bag is
        then made readable again by ``lfd bag repair``). Added for the recorder (issue 4).
        """
        storage = getattr(self._writer, 'storage', None)
        if not self._open or storage is None:
            return
        chunk = getattr(storage, 'chunk', None)
        if chunk is not None and chunk.bio.tell():
            storage.close_chunk()
        bio = getattr(storage, 'bio', None)
        if bio is not None:
            bio.flush()
        db = getattr(storage, 'conn', None) or getattr(storage, 'db', None)
        if db is not None and hasattr(db, 'commit'):
            db.commit()

    def close(self) -> None:
        if not self._open:
            return
        if self._metadata:
            self._writer.set_custom_data(CUSTOM_DATA_KEY, json.dumps(self._metadata,
                                                                     sort_keys=True))
        self._writer.close()
        self._open = False


def write_bag(path: str | Path, messages: Iterable[tuple[str, str, int, Any]], *,
              storage: str = 'mcap', compress: bool = False,
              metadata: dict[str, Any] | None = None) -> Path:
    """Write ``(topic, msgtype, timestamp_ns, message)`` tuples to a new bag; return its path."""
    with BagWriter(path, storage=storage, compress=compress, metadata=metadata) as bag:
        for topic, msgtype, stamp, message in messages:
            bag.write(topic, msgtype, stamp, message)
    return Path(path)


def _open_reader(path: str | Path) -> Reader:
    path = Path(path)
    if not path.exists():
        msg = f'bag {path} does not exist'
        raise BagError(msg)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # rosbags raises several types for unreadable bags
        msg = f'cannot read bag {path}: {err}'
        raise BagError(msg) from None
    return reader


def read_bag(path: str | Path, *, topics: Sequence[str] | None = None,
             raw: bool = False) -> Iterator[BagMessage]:
    """Yield the messages of a bag in time order, deserialized unless ``raw``."""
    reader = _open_reader(path)
    store = typestore()
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn in conns:
            if conn.msgtype not in store.types:
                store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype)
                               if conn.msgdef.data else {})
        for conn, stamp, data in reader.messages(connections=conns):
            payload = bytes(data) if raw else store.deserialize_cdr(data, conn.msgtype)
            yield BagMessage(conn.topic, conn.msgtype, stamp, payload)
    finally:
        reader.close()


def _bag_metadata(path: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag's metadata.yaml."""
    meta = path / 'metadata.yaml'
    try:
        info = yaml.safe_load(meta.read_text()).get('rosbag2_bagfile_information')
    except (OSError, AttributeError, yaml.YAMLError):
        info = None
    except UnicodeDecodeError as err:     # garbage bytes: name the file
        msg = f'cannot read bag {path}: {meta} is not text (byte {err.start}: {err.reason})'
        raise BagError(msg) from None
    if not isinstance(info, dict):
        msg = f'cannot read bag {path}: {meta} is missing or not rosbag2 metadata'
        raise BagError(msg)
    return info


def custom_data(path: str | Path) -> dict[str, Any]:
    """The demonstration metadata stored in a bag (empty if it has none).

    Raises:
        BagError: the bag does not exist, or its lfd custom data is not valid JSON.
    """
    path = Path(path)
    if not path.exists():
        msg = f'bag {path} does not exist'
        raise BagError(msg)
    raw = (_bag_metadata(path).get('custom_data') or {}).get(CUSTOM_DATA_KEY)
    if not raw:
        return {}
    try:
        data = json.loads(raw)
    except json.JSONDecodeError:
        msg = f'bag {path}: custom_data {CUSTOM_DATA_KEY!r} is not valid JSON'
        raise BagError(msg) from None
    return data if isinstance(data, dict) else {}


def update_custom_data(path: str | Path, **items: Any) -> None:
    """Merge ``items`` into a closed bag's demonstration metadata (``custom_data['lfd']``).

    metadata.yaml is rewritten through a temporary file and an atomic rename, so a reader sees
    the old or the new metadata, never a half-written file.

    Raises:
        BagError: the bag does not exist or its metadata.yaml is not rosbag2 metadata.
    """
    path = Path(path)
    data = {**custom_data(path), **items}
    meta = path / 'metadata.yaml'
    doc = yaml.safe_load(meta.read_text())
    info = doc['rosbag2_bagfile_information']
    info['custom_data'] = {**(info.get('custom_data') or {}),
                           CUSTOM_DATA_KEY: json.dumps(data, sort_keys=True)}
    tmp = meta.with_name(f'.{meta.name}.tmp')
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    tmp.replace(meta)


def bag_info(path: str | Path) -> BagInfo:
    """Summary of a bag: storage, duration, topics with types and counts, metadata."""
    reader = _open_reader(path)
    try:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        duration, count = reader.duration, reader.message_count
        start = reader.start_time if count else 0
    finally:
        reader.close()
    path = Path(path)
    storage = str(_bag_metadata(path).get('storage_identifier', 'unknown'))
    return BagInfo(path=path, storage=storage, duration_ns=duration, start_ns=start,
                   message_count=count, topics=topics, custom_data=custom_data(path))


def find_bags(folder: str | Path) -> list[Path]:
    """Every bag directory (holding a metadata.yaml) under ``folder``, sorted by name.

    Raises:
        BagError: ``folder`` is not a directory.
    """
    folder = Path(folder)
    if (folder / 'metadata.yaml').exists():
        return [folder]
    if not folder.is_dir():
        msg = f'{folder} is not a directory of bags'
        raise BagError(msg)
    return sorted(p.parent for p in folder.rglob('metadata.yaml'))
