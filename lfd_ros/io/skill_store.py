"""The skill library: tasks and their skills in an embedded SQLite database (stdlib sqlite3).

Schema (version :data:`SCHEMA_VERSION`, kept in table ``meta``)::

    meta(key TEXT PRIMARY KEY, value TEXT)
    tasks(name TEXT PRIMARY KEY, robot TEXT, features TEXT (JSON), n_demonstrations INTEGER,
          learned_at REAL, templates BLOB, checksum TEXT)
    skills(name TEXT PRIMARY KEY, task TEXT REFERENCES tasks(name) ON DELETE CASCADE,
           idx INTEGER, meta TEXT (JSON), arrays BLOB, checksum TEXT)

Arrays are stored losslessly as ``np.savez`` bytes (exact dtype, shape and values). Every row
carries a SHA-256 of its content: a row that does not match (a damaged file, a hand edit) is
reported by :meth:`SkillStore.problems` and by a clear :class:`StoreError` when loaded, and does
not stop the other tasks from loading.

Writes are atomic: one task and all its skills are replaced in one ``BEGIN IMMEDIATE``
transaction, so a process killed mid-write leaves the library as it was before. The database is
in WAL mode, so several processes can read while one writes. Each call opens its own
connection, so a store object can be shared by threads and processes.
"""

from __future__ import annotations

import hashlib
import io
import json
import sqlite3
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.core.skills.task import Skill, Task
from lfd_ros.io.errors import StoreCorruptError, StoreError

SCHEMA_VERSION = 1
DEFAULT_PATH = Path('~/.lfd_ros/skills.db')

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tasks (
    name TEXT PRIMARY KEY, robot TEXT NOT NULL, features TEXT NOT NULL,
    n_demonstrations INTEGER NOT NULL, learned_at REAL NOT NULL, templates BLOB NOT NULL,
    checksum TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS skills (
    name TEXT PRIMARY KEY, task TEXT NOT NULL REFERENCES tasks(name) ON DELETE CASCADE,
    idx INTEGER NOT NULL, meta TEXT NOT NULL, arrays BLOB NOT NULL, checksum TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS skills_task ON skills(task, idx);
"""


def pack_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})  # type: ignore[arg-type]  # names, never allow_pickle
    return buf.getvalue()


def unpack_arrays(blob: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def checksum(*parts: bytes | str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode() if isinstance(p, str) else p)
        h.update(b'\0')
    return h.hexdigest()


@dataclass(frozen=True)
class TaskSummary:
    """A task of the library without its arrays."""

    name: str
    robot: str
    features: tuple[str, ...]
    n_demonstrations: int
    learned_at: float
    skills: tuple[dict[str, Any], ...]   # each skill's metadata (name, space, frame, ...)


class SkillStore:
    """The SQLite skill library at ``path`` (created with its schema when missing).

    Raises:
        StoreError: the file is not a usable SQLite skill library, or its schema version is not
            this lfd_ros's.
    """

    def __init__(self, path: str | Path = DEFAULT_PATH, *, timeout: float = 30.0) -> None:
        self.path = Path(path).expanduser()
        self.timeout = timeout
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self._connect() as con:
                con.execute('PRAGMA journal_mode=WAL')
                con.executescript(_SCHEMA)
                row = con.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
                if row is None:
                    con.execute("INSERT INTO meta VALUES ('schema_version', ?)",
                                (str(SCHEMA_VERSION),))
                elif int(row[0]) != SCHEMA_VERSION:
                    msg = f'{self.path}: skill library schema version {row[0]}, this lfd_ros ' \
                          f'reads version {SCHEMA_VERSION}'
                    raise StoreError(msg)
        except sqlite3.DatabaseError as err:
            msg = f'{self.path}: not a usable skill library ({err})'
            raise StoreError(msg) from None

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        con = sqlite3.connect(self.path, timeout=self.timeout, isolation_level=None)
        try:
            con.execute('PRAGMA foreign_keys=ON')
            con.execute('PRAGMA synchronous=FULL')
            yield con
        finally:
            con.close()

    @property
    def schema_version(self) -> int:
        with self._connect() as con:
            return int(con.execute("SELECT value FROM meta WHERE key='schema_version'"
                                   ).fetchone()[0])

    # ------------------------------------------------------------------ writing
    def save_task(self, task: Task, *, on_row: Callable[[str], None] | None = None) -> None:
        """Store ``task`` and its skills, replacing a task of the same name, atomically.

        ``on_row(name)`` is called after each row is written (inside the transaction).

        Raises:
            StoreError: the database refuses the task (e.g. a skill name another task uses).
        """
        templates = pack_arrays({f't{i}': t for i, t in enumerate(task.templates)})
        features = json.dumps(list(task.features))
        rows = []
        for s in task.skills:
            meta = json.dumps(s.meta(), sort_keys=True)
            blob = pack_arrays(s.arrays())
            rows.append((s.name, task.name, s.index, meta, blob, checksum(meta, blob)))
        head = (task.name, task.robot, features, task.n_demonstrations, task.learned_at,
                templates, checksum(task.name, task.robot, features,
                                    str(task.n_demonstrations), templates))
        try:
            with self._connect() as con:
                con.execute('BEGIN IMMEDIATE')
                try:
                    con.execute('DELETE FROM tasks WHERE name = ?', (task.name,))
                    con.execute('INSERT INTO tasks VALUES (?, ?, ?, ?, ?, ?, ?)', head)
                    if on_row:
                        on_row(task.name)
                    for row in rows:
                        con.execute('INSERT INTO skills VALUES (?, ?, ?, ?, ?, ?)', row)
                        if on_row:
                            on_row(row[0])
                    con.execute('COMMIT')
                except BaseException:
                    con.execute('ROLLBACK')
                    raise
        except sqlite3.IntegrityError as err:
            msg = f'cannot store task {task.name!r}: {err} (a skill name used by another task?)'
            raise StoreError(msg) from None
        except sqlite3.DatabaseError as err:
            msg = f'{self.path}: cannot store task {task.name!r}: {err}'
            raise StoreError(msg) from None

    def delete_task(self, name: str) -> bool:
        with self._connect() as con:
            cur = con.execute('DELETE FROM tasks WHERE name = ?', (name,))
            return cur.rowcount > 0

    # ------------------------------------------------------------------ reading
    def task_names(self) -> list[str]:
        with self._connect() as con:
            return [r[0] for r in con.execute('SELECT name FROM tasks ORDER BY name')]

    def list_tasks(self, name: str = '') -> list[TaskSummary]:
        """Summaries of every task (or of ``name``); corrupted rows are skipped, see
        :meth:`problems`."""
        out = []
        bad = {p.split(':')[0] for p in self.problems()}
        with self._connect() as con:
            q = 'SELECT name, robot, features, n_demonstrations, learned_at FROM tasks'
            args: tuple[Any, ...] = ()
            if name:
                q += ' WHERE name = ?'
                args = (name,)
            for tname, robot, feats, n, at in con.execute(q + ' ORDER BY name', args).fetchall():
                if tname in bad:
                    continue
                metas = [json.loads(m) for (m,) in con.execute(
                    'SELECT meta FROM skills WHERE task = ? ORDER BY idx', (tname,))]
                out.append(TaskSummary(tname, robot, tuple(json.loads(feats)), int(n),
                                       float(at), tuple(metas)))
        return out

    def problems(self) -> list[str]:
        """One line per corrupted row: ``'<task>: <what is wrong>'``."""
        found = []
        with self._connect() as con:
            for name, robot, feats, n, tmpl, cs in con.execute(
                    'SELECT name, robot, features, n_demonstrations, templates, checksum '
                    'FROM tasks'):
                if checksum(name, robot, feats, str(n), tmpl) != cs:
                    found.append(f'{name}: task row is corrupted (checksum mismatch)')
            for sname, task, meta, blob, cs in con.execute(
                    'SELECT name, task, meta, arrays, checksum FROM skills'):
                if not isinstance(meta, str) or not isinstance(blob, bytes) \
                        or checksum(meta, blob) != cs:
                    found.append(f'{task}: skill row {sname!r} is corrupted (checksum mismatch)')
        return found

    def load_task(self, name: str) -> Task:
        """The task ``name`` with its skills; :class:`StoreError` if unknown or corrupted.

        Raises:
            StoreError: no task ``name`` (the message lists the known ones), or the task or one of
                its skills fails its checksum or cannot be decoded (learn it again).
        """
        with self._connect() as con:
            head = con.execute('SELECT name, robot, features, n_demonstrations, learned_at, '
                               'templates, checksum FROM tasks WHERE name = ?',
                               (name,)).fetchone()
            if head is None:
                known = self.task_names()
                msg = f'unknown task {name!r}; the library has {known or "no tasks"}'
                raise StoreError(msg)
            tname, robot, feats, n, at, tmpl, cs = head
            if checksum(tname, robot, feats, str(n), tmpl) != cs:
                msg = f'task {name!r} is corrupted in {self.path} (checksum mismatch): learn ' \
                      'it again'
                raise StoreError(msg)
            skills = []
            for sname, meta, blob, scs in con.execute(
                    'SELECT name, meta, arrays, checksum FROM skills WHERE task = ? ORDER BY idx',
                    (name,)):
                try:
                    if checksum(meta, blob) != scs:
                        raise StoreCorruptError('checksum mismatch')
                    skills.append(Skill.from_parts(json.loads(meta), unpack_arrays(blob)))
                except (ValueError, KeyError, TypeError, OSError) as err:
                    msg = f'skill {sname!r} of task {name!r} is corrupted in {self.path} ' \
                          f'({err}): learn the task again'
                    raise StoreError(msg) from None
            t = unpack_arrays(tmpl)
            templates = [t[f't{i}'] for i in range(len(t))]
        return Task(name=tname, robot=robot, skills=skills, features=tuple(json.loads(feats)),
                    n_demonstrations=int(n), learned_at=float(at), templates=templates)

    def find_skill(self, name: str) -> Skill:
        """The skill called ``name``, loaded with its task.

        Raises:
            StoreError: no skill ``name`` (the message lists known ones).
        """
        with self._connect() as con:
            row = con.execute('SELECT task FROM skills WHERE name = ?', (name,)).fetchone()
            if row is None:
                names = [r[0] for r in con.execute('SELECT name FROM skills ORDER BY name')]
                msg = f'unknown skill {name!r}; known skills: {names[:20] or "none"}'
                raise StoreError(msg)
        task = self.load_task(row[0])
        return next(s for s in task.skills if s.name == name)
