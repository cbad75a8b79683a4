"""Fault injection (issue 14, item 3) on the real graph as users launch it (``lfd launch
launch/graph.launch.yaml``: every node ``respawn``), over real DDS.

Each node is killed with SIGKILL during a recording (sim_bridge, recorder, segmenter,
feature_scorer, skill_server, lfd_monitor), and the nodes an execution involves during an
execution (sim_bridge, skill_server). After every kill: the graph is healthy again (every
heartbeat alive, the monitor's graph status all ok) within the 5 s target (asserted with a
margin for a loaded CI machine; the measured times are printed), the monitor reported the death,
the skill library's rows are unchanged (ListSkills, and the SQLite file's integrity and rows);
the killed recording's bag is repaired with at most 1 s lost; an execution whose sim_bridge dies
is aborted (never succeeded) with a message naming it, and a new one runs once sim_bridge is
back; an execution whose skill_server dies leaves the arm held where it was (sim_bridge stops
following the orphaned trajectory), within a small tolerance for a second.

One graph for the module, the kills in sequence (~2 minutes on 2 loaded cores).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip('rclpy')

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fault_graph import HEALTHY_S, LOST_S, FaultGraph, Recovery, snapshot_library  # noqa: E402

#: the asserted bound: the 5 s target, with a margin for a loaded 2-core CI machine (a node's
#: interpreter start and imports dominate and slow down with the load); measured figures print
HEALTHY_BOUND_S = 3 * HEALTHY_S
ABORT_BOUND_S = 3.0         # the ~1 s target (a 0.5 s lease, a 50 ms poll) with a margin
HOLD_TOLERANCE = 0.01       # rad: the arm's joints stay this close for a second once held
DURATION_SCALE = 3.0        # the task 3x slower than demonstrated: skills of 2-4 s to kill in
ABORTED = 6                 # action_msgs/GoalStatus.STATUS_ABORTED


@pytest.fixture(scope='module')
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[FaultGraph, Any, Any]]:
    from test_skill_server import robot_task

    from lfd_ros.io.skill_store import SkillStore
    from lfd_ros.sim.robots import load_robot
    tmp = tmp_path_factory.mktemp('faults')
    task, _kw, p = robot_task()
    library = tmp / 'lib.sqlite'
    SkillStore(library).save_task(task)
    robot = load_robot()
    g = FaultGraph(tmp, library, arm=robot.arms[robot.grasp_hand])
    try:
        g.wait(g.healthy, 180, what='the graph healthy (every heartbeat, the monitor all ok)')
        yield g, task, p
    finally:
        code = g.close()
        logs = {f.name: f.read_text(errors='replace') for f in (tmp / 'logs').glob('*.log')}
        tracebacks = [n for n, text in logs.items() if 'Traceback' in text]
        assert code == 0, g.out.read_text()
        assert not tracebacks, {n: logs[n][-3000:] for n in tracebacks}


def _goal(task: Any, p: np.ndarray) -> Any:
    """The task for object and goal poses near the robot's home hand pose (reachable)."""
    from lfd_msgs.action import ExecuteTask
    g = ExecuteTask.Goal(task=task.name, duration_scale=DURATION_SCALE)
    for pose, (dx, dy) in ((g.parameters.object_pose, (0.09, 0.0)),
                           (g.parameters.goal_pose, (0.13, 0.1))):
        pose.position.x, pose.position.y, pose.position.z = p[0] + dx, p[1] + dy, p[2]
        pose.orientation.w = 1.0
    return g


def _report(rec: Recovery) -> str:
    reported = 'not reported' if rec.reported is None else f'reported at {rec.reported:.2f} s'
    return (f'{rec.node}: heartbeat lost at {rec.lost:.2f} s, {reported}, back at '
            f'{rec.back:.2f} s, healthy at {rec.healthy:.2f} s (target {HEALTHY_S:g} s)')


def _check_recovery(g: FaultGraph, name: str, killed: float) -> Recovery:
    rec = g.wait_recovered(name, killed, timeout=90)
    print(_report(rec))
    assert rec.healthy <= HEALTHY_BOUND_S, _report(rec)
    if name != 'lfd_monitor':
        assert rec.reported is not None and rec.reported <= 3.0, _report(rec)
    return rec


def _wait_running(g: FaultGraph, skill: int, at_least: float) -> None:
    """Wait until the execution's feedback shows skill ``skill`` running with at least
    ``at_least`` of its task progress done (the trajectory is being followed)."""
    def running() -> bool:
        return any(fb.skill_index == skill and fb.progress >= at_least for _t, fb in g.feedback)
    g.wait(running, 60, what=f'skill {skill} of the execution running')


def test_sigkill_of_each_node_during_a_recording(graph: tuple[FaultGraph, Any, Any]) -> None:
    g, _task, _p = graph
    check0, rows0 = snapshot_library(g.library)
    skills0 = g.list_skills()
    assert check0 == 'ok' and rows0 and skills0

    # the recorder killed mid-recording: its respawn repairs the bag, at most 1 s lost
    bag = g.start_recording('killed')
    g.wait(lambda: g.recording(bag, 500), 30, what='the recording under way')
    g.wait(lambda: g.recorder.duration > 1.5, 30, what='1.5 s recorded')
    killed = g.kill('recorder')
    at_kill, _ = g.fresh_q(killed)          # sim time of the first sample after the kill
    _check_recovery(g, 'recorder', killed)
    g.wait(lambda: (bag / 'metadata.yaml').exists(), 30, what='the killed bag repaired')
    from lfd_ros import topics
    from lfd_ros.io.bags import custom_data, read_bag
    stamps = [m.data.header.stamp.sec + m.data.header.stamp.nanosec * 1e-9
              for m in read_bag(bag, topics=[topics.JOINT_STATES])]
    assert stamps, 'the repaired bag has no joint states'
    lost = at_kill - stamps[-1]
    print(f'recorder: {lost:.3f} s of the recording lost (target {LOST_S:g} s), '
          f'{len(stamps)} joint states kept')
    assert lost <= LOST_S, lost
    assert custom_data(bag)['recording']['repaired'] is True

    # every other node killed during a (new) recording: the recording goes on
    bag = g.start_recording('survives')
    g.wait(lambda: g.recording(bag, 200), 30, what='the second recording under way')
    for name in ('segmenter', 'feature_scorer', 'lfd_monitor', 'skill_server', 'sim_bridge'):
        killed = g.kill(name)
        _check_recovery(g, name, killed)
        n = g.recorder.messages
        g.wait(lambda n=n: g.recording(bag, n + 200), 30,
               what=f'the recording going on after killing {name}')
    res = g.stop_recording()
    assert res.success, res.message

    assert g.list_skills() == skills0
    assert snapshot_library(g.library) == (check0, rows0)


def test_sigkill_during_an_execution(graph: tuple[FaultGraph, Any, Any]) -> None:
    g, task, p = graph
    check0, rows0 = snapshot_library(g.library)
    skills0 = g.list_skills()

    # sim_bridge dies: the execution is aborted, naming it, within ~1 s
    _handle, result = g.execute(_goal(task, p))
    _wait_running(g, 0, 0.05)
    killed = g.kill('sim_bridge')
    g.wait(result.done, 30, what='the execution to end')
    aborted = time.monotonic() - killed
    out = result.result()
    print(f'sim_bridge killed during an execution: aborted after {aborted:.2f} s: '
          f'{out.result.message}')
    assert out.status == ABORTED and not out.result.success, out
    assert 'sim_bridge' in out.result.message, out.result.message
    assert aborted <= ABORT_BOUND_S, aborted
    _check_recovery(g, 'sim_bridge', killed)

    # a new execution runs on the respawned sim_bridge; skill_server dies during it: the arm
    # holds where it is (sim_bridge stops following the trajectory of the dead sender)
    for _attempt in range(10):   # the server may not have seen the new heartbeat yet
        _handle, result = g.execute(_goal(task, p))
        g.wait(lambda: result.done() or g.feedback, 60, what='the new execution to start')
        if not result.done():
            break
        refused = result.result().result.message
        assert 'not running' in refused, refused
        pause = time.monotonic() + 0.5
        g.wait(lambda: time.monotonic() > pause, 5, what='a moment')
    _wait_running(g, 0, 0.05)
    g.samples = []
    g.wait(lambda: len(g.samples) > 5 and g.samples[-1][0] - g.samples[0][0] > 0.5, 10,
           what='half a second of the moving arm')
    n_outcomes = len(g.outcomes)
    killed = g.kill('skill_server')

    def held() -> Any:
        return next((t for t, m in g.outcomes[n_outcomes:] if 'skill_server' in m.message
                     and not m.arrived), None)
    t_held = g.wait(held, 10, what='sim_bridge holding the arm')
    g.wait(lambda: g.samples[-1][0] > t_held + 1.05, 10, what='a second of the held arm')
    samples, g.samples = g.samples, None
    before = [q for t, q in samples if t <= killed]
    moved = float(np.max(np.abs(before[-1] - before[0])))
    after = np.array([q for t, q in samples if t > t_held + 0.05])
    drift = float(np.max(np.abs(after - after[0])))
    print(f'skill_server killed during an execution: the arm moved {moved * 1000:.1f} mrad in '
          f'the {killed - samples[0][0]:.2f} s before; held {t_held - killed:.2f} s after the '
          f'kill, then moved {drift * 1000:.2f} mrad in the next second')
    assert moved > 5 * HOLD_TOLERANCE, moved       # it was following the trajectory
    assert len(after) >= 10, len(after)
    assert drift <= HOLD_TOLERANCE, drift
    _check_recovery(g, 'skill_server', killed)

    assert g.list_skills() == skills0
    assert snapshot_library(g.library) == (check0, rows0)
