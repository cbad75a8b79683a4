"""The main job end to end at a reduced scale: 4 demonstrations, 3 executions, the report.

Runs ``lfd demo`` as a user would, with its default settings (its own process, real nodes over
DDS, real MuJoCo): the skills are cut by the segmentation, not at the ground-truth phases. Checks
that the demonstrations' outcomes came from ``/lfd/demo_outcome`` with their bags, that the
learned task succeeds in the simulation inside the demonstrated range (the stick's own state;
the skill server's per-skill judgement beside it), and that the report's page, images and
metrics exist and are non-empty.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_main_job_reduced(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    proc = subprocess.run(
        [sys.executable, '-m', 'lfd_ros.cli', 'demo', '--count', '4', '--inside', '2',
         '--outside', '1', '--out', str(out), '--seed', '7'],
        cwd=ROOT, env=dict(os.environ), capture_output=True, text=True, timeout=1500)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]

    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    demos = metrics['demonstrations']
    # the scripted teleoperator is judged like a person: most of its demonstrations succeed
    assert len(demos) == 4 and sum(d['success'] for d in demos) >= 2, demos
    assert all(d['bag_path'] for d in demos), demos          # from the recorder's status
    # learned without ground truth: the default is the segmentation
    assert metrics['config']['segmentation'] == 'bocpd'
    assert len(metrics['learning']['skills']) >= 2
    runs = metrics['execution']['runs']
    inside = [r for r in runs if r['kind'] == 'inside']
    assert len(inside) == 2 and len(runs) == 3
    # the success rates: an execution succeeds when the stick's own state says so (lifted,
    # set down at the goal, released) and the skill server judged every skill at its planned
    # end with its gripper state; at this reduced scale (4 demonstrations, 2 executions inside)
    # at least one of the two inside succeeds (the issue's >= 95 % is for the full main job)
    ex = metrics['execution']
    assert ex['success_inside'] >= 0.5, [
        (r['message'], r.get('execution', {}).get('message')) for r in inside]
    n_skills = len(metrics['learning']['skills'])
    for r in runs:
        judged = r['execution']
        if r['success']:
            assert judged['success'] and r['max_lift'] >= 0.05 and r['place_error'] <= 0.03
        if not judged['success']:
            assert not r['success'] and 'execution failed' in r['message']
        assert [s['reached'] for s in judged['skills']] == [
            s['end_error_m'] <= judged['position_tolerance_m']
            and s['end_error_rad'] <= judged['orientation_tolerance_rad']
            for s in judged['skills']]
        if judged['success']:
            assert judged['skills_executed'] == len(judged['skills']) == n_skills
            assert all(s['gripper_measured'] == s['gripper_expected']
                       for s in judged['skills'])
    assert ex['judged_inside'] >= ex['success_inside']
    assert metrics['features']['selected']
    assert len(metrics['segmentation']['offline']) == 4
    assert set(metrics['stage_seconds']) >= {'graph', 'demonstrations', 'features',
                                              'segmentation', 'learning', 'execution', 'report'}

    page = (out / 'report' / 'index.html').read_text()
    images = re.findall(r'<img src="([^"]+)"', page)
    assert len(images) >= 5, images
    for rel in images:
        assert (out / 'report' / rel).stat().st_size > 1000, rel
    for title in ('Demonstrations', 'Feature ranking', 'Segmentation against the ground truth',
                  'Learned skills', 'Generalization to new object and goal poses',
                  'Time per stage'):
        assert f'<h2>{title}</h2>' in page
    assert 'success inside the demonstrated range' in log
