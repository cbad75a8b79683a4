"""The SQLite skill library (lfd_ros.io.skill_store)."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lfd_ros.core.skills.task import POSE_DIMENSIONS, Skill, Task
from lfd_ros.io.errors import StoreError
from lfd_ros.io.skill_store import SCHEMA_VERSION, SkillStore


def make_task(name: str, n_skills: int = 3, seed: int = 0) -> Task:
    rng = np.random.default_rng(seed)
    skills = []
    for i in range(n_skills):
        skills.append(Skill(
            name=f'{name}/{i:02d}_s', task=name, index=i, space='cartesian',
            dimensions=POSE_DIMENSIONS, frame='object', n_basis=10, duration=1.0 + i,
            gripper_start=0.0, gripper_end=1.0, weights=rng.normal(size=(10, 6)),
            start=rng.normal(size=7), goal=rng.normal(size=7), goal_relative=rng.normal(size=7),
            demo_weights=rng.normal(size=(4, 10, 6)), demo_parameters=rng.normal(size=(4, 5))))
    return Task(name=name, robot='default', skills=skills, features=('a', 'b'),
                n_demonstrations=4, learned_at=123.5,
                templates=[rng.normal(size=(50, 3)) for _ in range(4)])


def test_round_trip_is_lossless(tmp_path: Path) -> None:
    store = SkillStore(tmp_path / 'lib.db')
    assert store.schema_version == SCHEMA_VERSION
    task = make_task('t1')
    store.save_task(task)
    back = store.load_task('t1')
    assert back.features == task.features and back.n_demonstrations == 4
    for a, b in zip(task.skills, back.skills, strict=True):
        assert a.meta() == b.meta()
        for k, v in a.arrays().items():
            assert np.array_equal(v, b.arrays()[k]) and v.dtype == b.arrays()[k].dtype
    for a, b in zip(task.templates, back.templates, strict=True):
        assert np.array_equal(a, b)
    summary = store.list_tasks()
    assert [s.name for s in summary] == ['t1'] and len(summary[0].skills) == 3
    assert store.find_skill('t1/01_s').index == 1
    store.save_task(make_task('t1', n_skills=2, seed=5))     # replaces
    assert len(store.load_task('t1').skills) == 2
    with pytest.raises(StoreError, match="unknown task 'nope'"):
        store.load_task('nope')
    with pytest.raises(StoreError, match='unknown skill'):
        store.find_skill('t1/09_s')


def test_not_a_database_is_a_clear_error(tmp_path: Path) -> None:
    p = tmp_path / 'junk.db'
    p.write_bytes(b'this is not sqlite' * 100)
    with pytest.raises(StoreError, match='not a usable skill library'):
        SkillStore(p)


def test_corrupted_row_is_reported_not_fatal(tmp_path: Path) -> None:
    store = SkillStore(tmp_path / 'lib.db')
    store.save_task(make_task('good'))
    store.save_task(make_task('bad', seed=1))
    con = sqlite3.connect(tmp_path / 'lib.db')
    con.execute("UPDATE skills SET arrays = substr(arrays, 1, 40) WHERE name = 'bad/01_s'")
    con.commit()
    con.close()
    problems = store.problems()
    assert problems == ["bad: skill row 'bad/01_s' is corrupted (checksum mismatch)"]
    assert [t.name for t in store.list_tasks()] == ['good']
    assert len(store.load_task('good').skills) == 3
    with pytest.raises(StoreError, match="skill 'bad/01_s' of task 'bad' is corrupted"):
        store.load_task('bad')


KILLED_WRITER = """
import sys, time
sys.path.insert(0, {testdir!r})
from test_skill_store import make_task
from lfd_ros.io.skill_store import SkillStore
store = SkillStore({path!r})
def pause(name):
    if name.endswith('01_s'):
        print('MID-WRITE', flush=True)
        time.sleep(60)
store.save_task(make_task('second', n_skills=4, seed=9), on_row=pause)
"""


def test_survives_a_process_killed_mid_write(tmp_path: Path) -> None:
    path = tmp_path / 'lib.db'
    store = SkillStore(path)
    first = make_task('first')
    store.save_task(first)
    code = KILLED_WRITER.format(testdir=str(Path(__file__).parent), path=str(path))
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    line = ''
    while time.monotonic() < deadline and 'MID-WRITE' not in line:
        line = proc.stdout.readline() if proc.stdout else ''
        if proc.poll() is not None:
            break
    assert 'MID-WRITE' in line
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    # nothing of the killed write, everything stored before
    assert store.task_names() == ['first']
    back = store.load_task('first')
    assert np.array_equal(back.skills[2].weights, first.skills[2].weights)
    assert store.problems() == []
    store.save_task(make_task('second', seed=2))  # and the library is still writable
    assert store.task_names() == ['first', 'second']


READER = """
from lfd_ros.io.skill_store import SkillStore
store = SkillStore({path!r})
ok = 0
for _ in range({n}):
    for name in store.task_names():
        store.load_task(name)
        ok += 1
print(ok)
"""


def test_several_processes_read_while_one_writes(tmp_path: Path) -> None:
    path = tmp_path / 'lib.db'
    store = SkillStore(path)
    store.save_task(make_task('t0'))
    # separate reader processes (spawned, not forked: the test process may hold DDS threads)
    readers = [subprocess.Popen([sys.executable, '-c', READER.format(path=str(path), n=30)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
               for _ in range(3)]
    for i in range(1, 8):
        store.save_task(make_task(f't{i}', seed=i))
    counts = []
    for proc in readers:
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
        counts.append(int(out.strip()))
    assert all(c >= 30 for c in counts)
    assert len(store.task_names()) == 8
