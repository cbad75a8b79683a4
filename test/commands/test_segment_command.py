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
    assert all(abs(a - b) <= 1 for a, b in zip(doc['ground_truth'], truth, strict=False))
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
    (tmp_path / 'w.csv').write_text('a,b\n1,2\n3,x\n')
    for args, what in ((['--series', str(tmp_path / 'w.csv')], 'not a number'),
                       ([], 'give either')):
        out = lfd('segment', *args)
        assert out.returncode == 2 and what in out.stderr, out.stderr


def test_segment_series_defaults_short_series_and_formats(tmp_path: Path) -> None:
    """A short series with one clear change, written with and without a header, ``;`` and
    tab separated, with an empty cell: the same single changepoint each time."""
    rng = np.random.default_rng(4)
    y = np.r_[rng.normal(10, 1, 14), rng.normal(20, 1, 12)]
    y2 = np.c_[y, y[::-1] * 0 + rng.normal(0, 1, len(y))]
    (tmp_path / 'a.csv').write_text('\n'.join(f'{v:.4f}' for v in y))
    (tmp_path / 'b.csv').write_text('value\n' + '\n'.join(f'{v:.4f}' for v in y))
    (tmp_path / 'c.csv').write_text('x;y\n' + '\n'.join(f'{a:.4f};{b:.4f}' for a, b in y2))
    rows = [f'{a:.4f}\t{b:.4f}' for a, b in y2]
    rows[3] = f'{y2[3, 0]:.4f}\t'
    (tmp_path / 'd.txt').write_text('\n'.join(rows))
    for f in ('a.csv', 'b.csv', 'c.csv', 'd.txt'):
        out = lfd('segment', '--series', str(tmp_path / f))
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout) == [14], (f, out.stdout)
    (tmp_path / 'r.csv').write_text('1,2\n3\n')
    out = lfd('segment', '--series', str(tmp_path / 'r.csv'))
    assert out.returncode == 2 and 'different numbers of columns' in out.stderr
    (tmp_path / 'e.csv').write_text('a,b\n')
    out = lfd('segment', '--series', str(tmp_path / 'e.csv'))
    assert out.returncode == 2 and 'no numeric row' in out.stderr
    # a date column is not a feature: left out, with a note
    dated = '\n'.join(f'20{i:02d}-01,{v:.4f}' for i, v in enumerate(y))
    (tmp_path / 'dated.csv').write_text('month,value\n' + dated)
    out = lfd('segment', '--series', str(tmp_path / 'dated.csv'))
    assert out.returncode == 0 and json.loads(out.stdout) == [14], out.stderr
    assert 'left out non-numeric column(s) [0]' in out.stderr
    # --lam selects the demonstration detector with that hazard
    out = lfd('segment', '--series', str(tmp_path / 'a.csv'), '--lam', '0.1', '--rate', '100')
    assert out.returncode == 0 and isinstance(json.loads(out.stdout), list)
