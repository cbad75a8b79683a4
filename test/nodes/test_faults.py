"""Fault injection (issue 14, item 3) on the real graph as users launch it (``lfd launch
launch/graph.launch.yaml``: every node ``respawn``), over real DDS.

Each node is killed with SIGKILL during a recording (sim_bridge, recorder, segmenter,
feature_scorer, skill_server, lfd_monitor), and the nodes an execution involves during an
execution (sim_bridge, skill_server). After every kill: the graph is healthy again (every
heartbeat alive, the monitor's graph status all ok) within the 5 s target, asserted with a
margin that grows with the machine's load (a respawned node's interpreter start and imports
dominate and slow down in proportion; :func:`load_factor`); the measured times
print (``-s``) against the target. The monitor reported the death;
the skill library's rows are unchanged (ListSkills, and the SQLite file's integrity and rows);
the killed recording's bag is repaired with at most 1 s lost; an execution whose sim_bridge dies
is aborted (never succeeded) with a message naming it, and a new one runs once sim_bridge is
back; an execution whose skill_server dies leaves the arm held where it was (sim_bridge stops
following the orphaned trajectory), within a small tolerance for a second.

One graph for the module, the kills in sequence. Part of every ``make test`` (skip it with
LFD_FAULT_TESTS=0). Every wait of the harness has a deadline for a quiet machine times the load
per core (:func:`fault_graph.load_factor`): on a loaded machine the graph's processes, and this
client, run that many times slower.

Why it used to fail under load (3 of 5 runs passed at a load of 20-30, 1 of 8 with a CPU-bound
competitor): the test's client fell minutes behind the graph. It deserialized every 500 Hz joint
state in Python (150 us each on the loaded 2-core machine: more CPU than a nice-19 process got
beside CPU-bound ones), it ran its callbacks one per poll of a wait, in the test's thread, so an
outcome or a reply queued behind the samples, its service client kept sending to a killed
server's lingering endpoint, and it sent action goals from a thread other than the spinning one
(rclpy's ActionClient files the request after sending it, without a lock: "Ignoring unexpected
goal response", the goal never accepted). Now the samples stay serialized (the sim time read from
the CDR header, decoded only for the measurement), the callbacks spin in a thread of their own
that also sends the goals, and :func:`lfd_ros.client.call` re-sends a request once a respawned
server is in the graph. Measured with all of it on the shared 2-core machine (2026-12-25): 4 of 4
passed without a competitor (54-88 s, a load of 6-11 from other sessions and a shutdown soak),
2 of 2 beside `sh -c 'while :; do :; done'` at nice 0 (309 s at a load of 14-16, where the
test process got under 2 % of a core; 86 s at a load of 10-11); before the last fix, 1 of 2
with the competitor (528 s; the other lost its goal's answer as above).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip('rclpy')

if os.environ.get('LFD_FAULT_TESTS') == '0':
    pytest.skip('fault injection skipped (LFD_FAULT_TESTS=0)', allow_module_level=True)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fault_graph import (  # noqa: E402
    ABORTED,
    HEALTHY_S,
    LOST_S,
    SERVER_KILL_SCALE,
    FaultGraph,
    Recovery,
    execution_goal,
    kill_recorder_while_recording,
    kill_server_while_executing,
    kill_sim_while_executing,
    kill_while_recording,
    load_factor,
    snapshot_library,
)

ABORT_S = 1.0               # target: an execution whose sim_bridge died aborted within ~1 s
HOLD_TOLERANCE = 0.01       # rad: the arm's joints stay this close for a second once at rest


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
        late = g.late_heartbeats()
        print(f'heartbeats lost without a kill: {len(late)}: '
              + ', '.join(f'{n} back after {dt:.2f} s' for n, dt in late))
        code = g.close()
        logs = {f.name: f.read_text(errors='replace') for f in (tmp / 'logs').glob('*.log')}
        tracebacks = [n for n, text in logs.items() if 'Traceback' in text]
        assert code == 0, g.out.read_text()
        assert not tracebacks, {n: logs[n][-3000:] for n in tracebacks}


def bound(target: float) -> float:
    """An asserted bound: twice the target, times the load factor."""
    return 2.0 * target * load_factor()


def _check(rec: Recovery) -> None:
    """Healthy again within the (load-scaled) target; the death reported by the monitor."""
    reported = 'not reported' if rec.reported is None else f'reported at {rec.reported:.2f} s'
    text = (f'{rec.node}: heartbeat lost at {rec.lost:.2f} s, {reported}, back at '
            f'{rec.back:.2f} s, healthy at {rec.healthy:.2f} s (target {HEALTHY_S:g} s; load '
            f'{os.getloadavg()[0]:.1f}, bound {bound(HEALTHY_S):.1f} s)')
    print(text)
    assert rec.healthy <= bound(HEALTHY_S), text
    if rec.node != 'lfd_monitor':        # the monitor reports a death within ~1 s
        assert rec.reported is not None and rec.reported <= bound(1.0), text


def test_sigkill_of_each_node_during_a_recording(graph: tuple[FaultGraph, Any, Any]) -> None:
    g, _task, _p = graph
    check0, rows0 = snapshot_library(g.library)
    skills0 = g.list_skills()
    assert check0 == 'ok' and rows0 and skills0

    # the recorder killed mid-recording: its respawn repairs the bag, at most 1 s lost
    out = kill_recorder_while_recording(g, 'killed')
    _check(out.recovery)
    print(f'recorder: {out.lost:.3f} s of the recording lost (target {LOST_S:g} s; '
          f'{out.lost_upper:.3f} s counted to the first sample after the kill), '
          f'{out.kept} joint states kept')
    assert out.kept and out.repaired, out
    assert out.lost <= LOST_S, out

    # every other node killed during a (new) recording: the recording goes on
    bag = g.start_recording('survives')
    g.wait(lambda: g.recording(bag, 200), 30, what='the second recording under way')
    for name in ('segmenter', 'feature_scorer', 'lfd_monitor', 'skill_server', 'sim_bridge'):
        _check(kill_while_recording(g, name, bag))
    res = g.stop_recording()
    assert res.success, res.message

    assert g.list_skills() == skills0
    assert snapshot_library(g.library) == (check0, rows0)


def test_sigkill_during_an_execution(graph: tuple[FaultGraph, Any, Any]) -> None:
    g, task, p = graph
    check0, rows0 = snapshot_library(g.library)
    skills0 = g.list_skills()

    # sim_bridge dies: the execution is aborted, naming it, within ~1 s
    sim = kill_sim_while_executing(g, execution_goal(task.name, p))
    print(f'sim_bridge killed during an execution: aborted after {sim.aborted:.2f} s '
          f'(target {ABORT_S:g} s): {sim.message}')
    assert sim.status == ABORTED and not sim.success, sim
    assert 'sim_bridge' in sim.message, sim.message
    assert sim.aborted <= bound(ABORT_S), sim
    _check(sim.recovery)

    # a new execution runs on the respawned sim_bridge; skill_server dies during it: the arm
    # holds where it is (sim_bridge stops following the trajectory of the dead sender)
    server = kill_server_while_executing(g, execution_goal(task.name, p, SERVER_KILL_SCALE))
    print(f'skill_server killed during an execution: the arm moved {server.moved * 1000:.1f} '
          f'mrad in the 0.5 s before; held {server.held:.2f} s after the kill, came to rest '
          f'within {server.stopping * 1000:.1f} mrad, then moved {server.drift * 1000:.2f} mrad '
          f'in the next second ({server.samples} samples)')
    assert server.moved > 5 * HOLD_TOLERANCE, server      # it was following the trajectory
    assert server.samples >= 10, server
    assert server.drift <= HOLD_TOLERANCE, server
    _check(server.recovery)

    assert g.list_skills() == skills0
    assert snapshot_library(g.library) == (check0, rows0)
