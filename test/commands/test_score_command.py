"""``lfd score``: the ranked table, plots, JSON, and one-line errors (run as a real process)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from synthetic_demos import write_demo_bag


def lfd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'lfd_ros.cli', *args], capture_output=True,
                          text=True, timeout=120)


def test_score_table_plots_json(tmp_path: Path) -> None:
    for i in range(3):
        write_demo_bag(tmp_path / 'task' / f'demo_{i}', demo_id=f'demo_{i}', duration=3.0,
                       rate=100.0, amp=0.3 + 0.05 * i, freq=0.25 + 0.03 * i)
    out = lfd('score', str(tmp_path / 'task'), '--plots', str(tmp_path / 'plots'), '--json',
              str(tmp_path / 's.json'), '--top', '0')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("task 'stick_grasp': 3 demonstrations")
    assert lines[1].split()[:3] == ['rank', 'feature', 'weighted']
    assert any(line.startswith('selection (threshold, T = 0.9)') for line in lines)
    assert any(line.startswith('selection (permutation, q = 0.05)') for line in lines)
    doc = json.loads((tmp_path / 's.json').read_text())
    ranked = [s['name'] for s in doc['scores']]
    assert {'right_hand/gripper_opening', 'right_hand/grip_force'} <= set(ranked[:4])
    assert doc['selection']['features'][0] == ranked[0]
    pngs = sorted(p.name for p in (tmp_path / 'plots').iterdir())
    assert pngs == ['correlation_matrices.png', 'score_histograms.png', 'skill_map_demo_0.png',
                    'skill_map_demo_1.png', 'skill_map_demo_2.png']
    assert all((tmp_path / 'plots' / p).read_bytes()[:4] == b'\x89PNG' for p in pngs)


def test_score_errors_are_one_line(tmp_path: Path) -> None:
    write_demo_bag(tmp_path / 'one' / 'demo_0', duration=1.0, rate=100.0)
    for args, expected in [((str(tmp_path / 'nope'),), 'does not exist'),
                           ((str(tmp_path / 'one'),), 'at least 2 needed'),
                           ((str(tmp_path / 'one'), '--band', '3'), '--band')]:
        out = lfd('score', *args)
        assert out.returncode == 2, out
        err = out.stderr.strip().splitlines()
        assert len(err) == 1 and expected in err[0] and err[0].startswith('lfd score: error')
