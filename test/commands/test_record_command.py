"""``lfd record TASK --episodes N`` against a real sim_bridge and recorder over DDS, driven through
a pseudo-terminal: keep / discard / re-record yield exactly the kept bags; an interrupted session
resumes where it stopped; the scripted teleoperator records without a terminal."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')

from conftest import NodeProcess, wait_for  # noqa: E402
from test_teleop_keyboard import Pty  # noqa: E402

from lfd_ros.commands import CommandError  # noqa: E402
from lfd_ros.commands.record import Episode, Session, session_for  # noqa: E402
from lfd_ros.io.bags import bag_info  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    d = Path(tmp_path_factory.mktemp('record'))
    bags = d / 'bags'
    procs = [NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                          '-p', 'robot:=default', '-p', 'real_time_factor:=1.0',
                          '-p', 'rate:=100.0'], d / 'sim_bridge.log'),
             NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.recorder', '--ros-args',
                          '-p', f'bag_root:={bags}'], d / 'recorder.log')]
    try:
        yield bags
    finally:
        for p in procs:
            p.stop()


def _record(tmp: Path, task: str, episodes: int, *extra: str) -> Pty:
    return Pty([sys.executable, '-m', 'lfd_ros.cli', 'record', task, '--episodes',
                str(episodes), '--countdown', '0.5', '--session', str(tmp / f'{task}.json'),
                '--wait', '60', *extra], ROOT)


def _scaled(timeout: float) -> float:
    """A deadline for a quiet machine times the 1-minute load per core (at least 1): the
    command, the nodes and this test run that many times slower on a loaded machine."""
    return timeout * max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))


def _wait_text(pty: Pty, pattern: str, timeout: float = 60.0, start: int = 0) -> None:
    wait_for(lambda: re.search(pattern, pty.text[start:]), _scaled(timeout),
             what=f'{pattern!r} on the terminal (got ...{pty.text[-600:]!r})')


def _wait_exit(pty: Pty, timeout: float, what: str) -> None:
    wait_for(lambda: pty.proc.poll() is not None, _scaled(timeout),
             what=f'{what} (load {os.getloadavg()[0]:.1f}; got ...{pty.text[-600:]!r})')


def test_keep_rerecord_discard_yields_exactly_the_kept_bags(graph: Path, tmp_path: Path) -> None:
    pty = _record(tmp_path, 'rec_a', 2)
    try:
        _wait_text(pty, r'episode 1/2 REC')
        pty.type('wwww')
        pty.type('\r')                                   # end episode 1
        _wait_text(pty, r'\[k\]eep')
        pty.type('r')                                    # re-record it
        _wait_text(pty, r'episode 1: deleted, again')
        mark = len(pty.text)
        _wait_text(pty, r'episode 1/2 REC', start=mark)
        pty.type('\r')
        _wait_text(pty, r'\[k\]eep', start=mark)
        pty.type('k')
        _wait_text(pty, r'episode 1/2: kept')
        _wait_text(pty, r'episode 2/2 REC')
        pty.type('\r')
        _wait_text(pty, r'episode 2/2 recorded')
        pty.type('d')                                    # discard episode 2
        _wait_text(pty, r'session complete: 1 kept of 2')
        _wait_exit(pty, 20, 'exit')
        assert pty.proc.returncode == 0, pty.text[-1500:]
    finally:
        pty.close()
    bags = sorted((graph / 'rec_a').iterdir())
    session = json.loads((tmp_path / 'rec_a.json').read_text())
    kept = [e['bag_path'] for e in session['done'] if e['status'] == 'kept']
    assert [str(b) for b in bags] == kept and len(kept) == 1
    assert [e['status'] for e in session['done']] == ['kept', 'discarded']
    info = bag_info(bags[0])
    assert '/joint_states' in info.topics and info.message_count > 0


def test_an_interrupted_session_resumes(graph: Path, tmp_path: Path) -> None:
    pty = _record(tmp_path, 'rec_b', 2)
    try:
        _wait_text(pty, r'episode 1/2 REC')
        pty.type('\r')
        _wait_text(pty, r'\[k\]eep')
        pty.type('k')
        _wait_text(pty, r'episode 2/2 REC')
        pty.proc.send_signal(signal.SIGINT)             # interrupted while recording episode 2
        _wait_exit(pty, 30, 'exit on SIGINT')
        assert pty.proc.returncode == 130, pty.text[-1500:]
    finally:
        pty.close()
    assert len(list((graph / 'rec_b').iterdir())) == 1  # the cut-short bag was deleted
    pty = _record(tmp_path, 'rec_b', 2)
    try:
        _wait_text(pty, r'resuming .* at episode 2/2 \(1 kept\)')
        _wait_text(pty, r'episode 2/2 REC')
        assert 'episode 1/2 REC' not in pty.text
        pty.type('\r')
        _wait_text(pty, r'\[k\]eep')
        pty.type('\r')                                   # Enter keeps
        _wait_text(pty, r'session complete: 2 kept of 2')
        _wait_exit(pty, 20, 'exit')
        assert pty.proc.returncode == 0
    finally:
        pty.close()
    session = json.loads((tmp_path / 'rec_b.json').read_text())
    assert sorted(e['bag_path'] for e in session['done']) == sorted(
        str(b) for b in (graph / 'rec_b').iterdir())


def test_scripted_teleoperator_without_a_terminal(graph: Path, tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'record', 'rec_c', '--episodes',
                          '1', '--input', 'scripted', '--decide', 'keep', '--countdown', '0',
                          '--session', str(tmp_path / 'c.json'), '--wait', '60'],
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300,
                         cwd=ROOT)
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    session = json.loads((tmp_path / 'c.json').read_text())
    (ep,) = session['done']
    assert ep['status'] == 'kept' and ep['outcome']['success'] is True, ep
    info = bag_info(ep['bag_path'])
    assert info.topics['/lfd/demo_phase'][1] >= 3


def test_without_a_terminal_asking_is_refused() -> None:
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'record', 'x', '--episodes', '1'],
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and 'needs a terminal' in res.stderr
    assert res.stderr.strip().count('\n') == 0


def test_session_file_mismatch_and_roundtrip(tmp_path: Path) -> None:
    path = tmp_path / 's.json'
    cfgs = [{'demo_id': 'a', 'object_pose': [0.0] * 7, 'goal_pose': [0.0] * 7, 'seed': 1}]
    s = session_for(path, 't', 1, cfgs, restart=False)
    s.done.append(Episode(0, 'kept', '/x'))
    s.save(path)
    assert session_for(path, 't', 1, cfgs, restart=False).done == s.done
    with pytest.raises(CommandError, match='--restart'):
        session_for(path, 't', 2, cfgs, restart=False)
    assert session_for(path, 't', 2, cfgs, restart=True).done == []
    path.write_text('{')
    with pytest.raises(CommandError, match='unreadable'):
        Session.load(path)


def test_device_input_with_a_duration_records_without_a_terminal(graph: Path,
                                                                 tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'record', 'rec_d', '--episodes',
                          '2', '--input', 'device', '--duration', '1.0', '--decide', 'keep',
                          '--countdown', '0', '--random', '--seed', '3',
                          '--session', str(tmp_path / 'd.json'), '--wait', '60'],
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300,
                         cwd=ROOT)
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    bags = sorted((graph / 'rec_d').iterdir())
    assert len(bags) == 2
    for bag in bags:
        assert 0.8 <= bag_info(bag).duration_ns / 1e9 <= 3.0


def test_given_and_seeded_configurations(tmp_path: Path) -> None:
    import argparse

    from lfd_ros.commands.record import task_configs
    pose = [0.35, -0.2, 1.1, 1.0, 0.0, 0.0, 0.0]
    f = tmp_path / 'c.json'
    f.write_text(json.dumps([{'object_pose': pose, 'goal_pose': pose}] * 2))
    ns = argparse.Namespace(configs=str(f), episodes=2, robot='default', seed=0, random=False)
    got = task_configs(ns)
    assert [c['object_pose'] for c in got] == [pose, pose]
    ns.episodes = 3
    with pytest.raises(CommandError, match='at least 3'):
        task_configs(ns)
    f.write_text(json.dumps([{'object_pose': pose[:3], 'goal_pose': pose}]))
    ns.episodes = 1
    with pytest.raises(CommandError, match='7 numbers'):
        task_configs(ns)
    seeded = argparse.Namespace(configs=None, episodes=4, robot='default', seed=5, random=True)
    a, b = task_configs(seeded), task_configs(seeded)
    assert a == b and len({tuple(c['object_pose']) for c in a}) == 4
    seeded.seed = 6
    assert task_configs(seeded) != a
