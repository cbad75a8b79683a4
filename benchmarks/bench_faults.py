"""Node faults: SIGKILL of each node of the launched graph, the time until it is healthy again
and the recording lost, against issue 14's targets (5 s, 1 s).

The graph is ``launch/graph.launch.yaml`` as users launch it (``lfd launch``, every node
``respawn``), watched over real DDS by the harness of ``test/fault_graph.py`` (the one the
fault-injection test uses). Each round kills, in turn:

- the recorder during a recording (lost: the sim time at the kill minus the repaired bag's
  last joint state);
- segmenter, feature_scorer, lfd_monitor, skill_server, sim_bridge during a recording;
- sim_bridge during an execution (the time from the kill to the aborted result);
- skill_server during an execution (the time until sim_bridge holds the arm, and how far the
  arm moves in the second after).

"Healthy again": the node's heartbeat lost and back (a new process), every heartbeat alive,
and the monitor's graph status all ok after that. Printed per node and situation: the median
and the worst over the rounds, and the worst's ratio to the target (<= 1 meets it), with the
machine's load (``os.getloadavg``) before and after.

    python benchmarks/bench_faults.py [--rounds 1]       # ~1.5 min a round on 2 cores
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

from fault_graph import (  # noqa: E402
    HEALTHY_S,
    LOST_S,
    FaultGraph,
    execution_goal,
    kill_recorder_while_recording,
    kill_server_while_executing,
    kill_sim_while_executing,
    kill_while_recording,
)

ABORT_S = 1.0       # an execution whose sim_bridge died: aborted within ~1 s
OTHERS = ('segmenter', 'feature_scorer', 'lfd_monitor', 'skill_server', 'sim_bridge')


def load() -> str:
    one, five, _ = os.getloadavg()
    return f'load {one:.1f} (1 min), {five:.1f} (5 min) on {os.cpu_count()} cores'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=1, help='kills of each node (default 1)')
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error('--rounds must be >= 1')
    from test_skill_server import robot_task

    from lfd_ros.io.skill_store import SkillStore
    from lfd_ros.sim.robots import load_robot
    print(f'before: {load()}')
    healthy: dict[str, list[float]] = defaultdict(list)
    extra: dict[str, list[float]] = defaultdict(list)
    drift: list[float] = []
    with tempfile.TemporaryDirectory(prefix='bench_faults_') as tmp_dir:
        tmp = Path(tmp_dir)
        task, _kw, p = robot_task()
        SkillStore(tmp / 'lib.sqlite').save_task(task)
        robot = load_robot()
        t0 = time.monotonic()
        g = FaultGraph(tmp, tmp / 'lib.sqlite', arm=robot.arms[robot.grasp_hand])
        try:
            g.wait(g.healthy, 180, what='the graph healthy')
            print(f'graph healthy {time.monotonic() - t0:.1f} s after the launch')
            goal = execution_goal(task.name, p)
            for r in range(args.rounds):
                rec = kill_recorder_while_recording(g, f'killed_{r}')
                healthy['recorder, recording'].append(rec.recovery.healthy)
                extra['recorder: recording lost'].append(rec.lost)
                extra['recorder: lost, to the sample after'].append(rec.lost_upper)
                bag = g.start_recording(f'survives_{r}')
                g.wait(lambda bag=bag: g.recording(bag, 200), 30, what='the recording')
                for name in OTHERS:
                    healthy[f'{name}, recording'].append(
                        kill_while_recording(g, name, bag).healthy)
                g.stop_recording()
                sim = kill_sim_while_executing(g, goal)
                healthy['sim_bridge, execution'].append(sim.recovery.healthy)
                extra['sim_bridge: execution aborted after'].append(sim.aborted)
                server = kill_server_while_executing(g, goal)
                healthy['skill_server, execution'].append(server.recovery.healthy)
                extra['skill_server: arm held after'].append(server.held)
                drift.append(server.drift)
                extra['skill_server: held arm came to rest within (rad)'].append(server.stopping)
                print(f'round {r + 1}/{args.rounds} done ({load()})')
        finally:
            g.close()
    print(f'after: {load()}')
    print(f'\n{"killed node, during":34s} {"healthy again (s)":>18s} {"worst":>7s} '
          f'{"ratio to " + format(HEALTHY_S, "g") + " s":>14s}')
    for key, values in healthy.items():
        worst = max(values)
        print(f'{key:34s} {statistics.median(values):18.2f} {worst:7.2f} '
              f'{worst / HEALTHY_S:14.2f}')
    targets = {'recorder: recording lost': LOST_S,
               'recorder: lost, to the sample after': LOST_S,
               'sim_bridge: execution aborted after': ABORT_S}
    print()
    for key, values in extra.items():
        worst = max(values)
        target = targets.get(key)
        ratio = f'ratio to {target:g} s: {worst / target:.2f}' if target else '(no target)'
        unit = 'rad' if key.endswith('(rad)') else 's'
        print(f'{key:38s} median {statistics.median(values):.3f} {unit}, worst {worst:.3f} '
              f'{unit}, {ratio}')
    print(f'{"skill_server: held arm moved":38s} worst {max(drift) * 1000:.2f} mrad in the '
          'second after it came to rest (0.1 s of sim time after the hold)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
