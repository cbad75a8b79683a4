"""``lfd segment``: a bag with ground truth, plain series (CSV/NPY), one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from segment_bags import write_stick_grasp_bag

SEL = ['right_hand/linear_velocity_x', 'right_hand/linear_velocity_y',
       'right_hand/linear_velocity_z', 'right_hand/gripper_opening', 'right_hand/grip_force']


def lfd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'lfd_ros.cli', *args], capture_output=True,
                          text=True, timeout=120)


def test_segment_bag_with_ground_truth(tmp_path: Path) -> None:
    bag, demo = write_stick_grasp_bag(tmp_path / 'demo_0', seed=1)
    out = lfd('segment', str(bag), '--features', *SEL, '--json')
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['n_samples'] == demo.n_samples and doc['features'] == SEL
    # the phases come from the DemoPhase stamps through the resampling: within one sample
    truth = demo.phase_boundaries()
    assert len(doc['ground_truth']) == len(truth)
    assert all(abs(a - b) <= 1 for a, b in zip(doc['ground_truth'], truth))
    assert doc['f1'] > 0.7 and doc['covering'] > 0.6
    assert [s['start'] for s in doc['segments'][1:]] == doc['changepoints']
    text = lfd('segment', str(bag), '--features', *SEL)
    assert text.returncode == 0 and 'F1 (0.25 s margin) = ' in text.stdout
    bad = lfd('segment', str(bag), '--features', 'joint/NOPE/position')
    assert bad.returncode == 2 and 'joint/NOPE/position' in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    from lfd_ros.io.bags import write_bag
    empty = write_bag(tmp_path / 'empty', [], metadata={'task': 'stick_grasp'})
    out = lfd('segment', str(empty))
    assert out.returncode == 2 and 'no feature topics' in out.stderr, out.stderr


def test_segment_series_csv_npy(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    x = np.r_[rng.normal(0, 1, (150, 2)), rng.normal(4, 1, (150, 2)), rng.normal(0, 1, (150, 2))]
    x[20] = np.nan
    np.save(tmp_path / 's.npy', x)
    np.savetxt(tmp_path / 'h.csv', x, delimiter=',', header='a,b', comments='')
    np.savetxt(tmp_path / 'n.csv', x, delimiter=',')
    results = []
    for f in ('s.npy', 'h.csv', 'n.csv'):
        out = lfd('segment', '--series', str(tmp_path / f))
        assert out.returncode == 0, out.stderr
        assert 'skipped 1 non-finite' in out.stderr
        results.append(json.loads(out.stdout))
    assert results[0] == results[1] == results[2]
    assert len(results[0]) == 2 and abs(results[0][0] - 150) <= 3 and abs(results[0][1] - 300) <= 3
    (tmp_path / 'w.csv').write_text('a,b\n1,x\n')
    for args, what in ((['--series', str(tmp_path / 'w.csv')], 'not a numeric CSV'),
                       ([], 'give either')):
        out = lfd('segment', *args)
        assert out.returncode == 2 and what in out.stderr, out.stderr
