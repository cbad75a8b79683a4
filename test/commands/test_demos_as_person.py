"""``lfd demos --as-person --style continuous``: real nodes over DDS record as a person would.

The bag holds the robot's sensors and the object's pose, and nothing only the scripted
teleoperator knows: no task parameters in its metadata, no /lfd/demo_phase, no outcome. The
ground truth lies beside it in ``<bag>.truth.json``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from lfd_ros import topics
from lfd_ros.commands.demos import truth_path
from lfd_ros.io.bags import bag_info, custom_data, find_bags
from lfd_ros.io.demos import load_demonstration
from lfd_ros.sim.task import PHASES


def test_demos_recorded_as_a_person(tmp_path: Path) -> None:
    out = tmp_path / 'bags' / 'stick_grasp'
    # lfd demos' own deadline (90 s for one demonstration) times the load per core: on a
    # loaded machine the demonstration was done and the demonstrator had not yet exited
    load = max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    proc = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', 'demos', '--as-person',
                           '--style', 'continuous', '--count', '1', '--out', str(out),
                           '--timeout', f'{90 * load:.0f}'],
                          capture_output=True, text=True, timeout=300 * load)
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    bags = find_bags(out)
    assert len(bags) == 1, proc.stdout
    bag = bags[0]
    recorded = set(bag_info(bag).topics)
    assert topics.OBJECT_POSE in recorded and topics.hand_pose('right') in recorded, recorded
    for hidden in (topics.DEMO_PHASE, topics.DEMO_OUTCOME, topics.GOAL_POSE):
        assert hidden not in recorded, (hidden, proc.stdout)
    meta = custom_data(bag)
    zero = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    assert all(meta['parameters'][k] in (zero, [0.0] * 7) for k in ('object_pose', 'goal_pose'))
    assert not meta.get('outcome')
    demo = load_demonstration(bag)
    assert demo.phases is None
    assert demo.has('object/position_x') and demo.has('right_hand/gripper_opening')
    log = proc.stdout + proc.stderr
    assert truth_path(bag).exists(), log
    truth = json.loads(truth_path(bag).read_text())
    assert truth['style'] == 'continuous'
    # the phases it went through, in order: all of them when it succeeded (on a loaded machine
    # the person-style operator, a node over DDS, can lag and drop the stick: returncode 1)
    phases = [p for p, _ in truth['phases']]
    assert phases and phases == list(PHASES[:len(phases)]), (truth, log)
    assert phases == list(PHASES) or not truth['success'], (truth, log)
    assert len(truth['object_pose']) == 7 and 'success' in truth
