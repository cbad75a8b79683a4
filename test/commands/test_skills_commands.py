"""``lfd learn``, ``lfd skills``, ``lfd plan`` (offline) and ``lfd execute`` (over DDS).

The commands run in this process through ``lfd_ros.cli.main`` (the console entry point is
exercised by test_dmp_command.py); the skill server runs in its own process.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT / 'test' / 'nodes'))
sys.path.insert(0, str(ROOT / 'test' / 'core' / 'skills'))


def lfd_here(capsys, *args: str) -> tuple[int, str, str]:  # type: ignore[no-untyped-def]
    """The ``lfd`` command run in this process (cheaper than a subprocess)."""
    from lfd_ros.cli import main
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_learn_skills_plan(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from synthetic_demos import write_demo_bag
    from synthetic_task import grid_demos, write_bag
    for i, d in enumerate(grid_demos(3, task='synth')):
        write_bag(tmp_path / 'bags' / 'synth' / f'demo_{i}', d, parameters={})
    lib = str(tmp_path / 'lib.db')
    code, out, err = lfd_here(capsys, 'learn', str(tmp_path / 'bags' / 'synth'), '--library',
                              lib, '--basis', '15')
    assert code == 0, err
    assert "learned task 'synth' from 3 demonstrations" in out
    assert 'right hand, skills cut by the segmenter' in out
    assert 'synth/00_reach' in out and 'frame=object' in out and 'frame=goal' in out
    code, out, err = lfd_here(capsys, 'learn', str(tmp_path / 'bags' / 'synth'), '--library',
                              lib, '--basis', '15', '--segmentation', 'ground_truth')
    assert code == 0, err
    assert 'ground-truth phases (evaluation option)' in out and out.count('synth/') == 4
    code, out, err = lfd_here(capsys, 'skills', '--library', lib)
    assert code == 0, err
    assert 'synth (default, 3 demonstrations' in out and 'synth/03_retreat' in out
    code, out, err = lfd_here(capsys, 'skills', 'nope', '--library', lib)
    assert code == 2 and "unknown task 'nope'" in err
    for i in range(2):           # bags without an object pose: a clear error naming the bag
        write_demo_bag(tmp_path / 'bags' / 'bare' / f'demo_{i}', demo_id=f'demo_{i}',
                       task='bare', duration=4.0, rate=100.0, amp=0.3 + 0.05 * i)
    code, out, err = lfd_here(capsys, 'learn', str(tmp_path / 'bags' / 'bare'), '--library',
                              lib)
    assert code == 2 and 'no object pose' in err and 'bare/demo_0' in err
    assert len(err.strip().splitlines()) == 1
    code, out, err = lfd_here(capsys, 'learn', str(tmp_path / 'absent'), '--library', lib)
    assert code == 2 and 'no such file' in err

    # plan needs a task the default robot can reach: the synthetic one around its hand
    from test_skill_server import robot_task

    from lfd_ros.io.skill_store import SkillStore
    task, kw, p = robot_task()
    SkillStore(lib).save_task(task)
    out = tmp_path / 'traj.csv'
    code, out_text, err = lfd_here(capsys, 'plan', 'stick_grasp', '--object',
                                   f'{p[0] + 0.09}', f'{p[1] + 0.07}', '0', '--goal',
                                   f'{p[0] + 0.13}', f'{p[1] + 0.17}', '--library', lib,
                                   '--out', str(out))
    assert code == 0, err
    assert 'planned 4 skill(s)' in out_text
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    assert data.shape[1] == 8 and np.all(np.diff(data[:, 0]) >= 0)
    code, _, err = lfd_here(capsys, 'plan', 'stick_grasp', '--object', '3.0', '0', '0',
                            '--goal', '0.3', '0.1', '--library', lib)
    assert code == 2 and 'not reachable' in err
    assert len(err.strip().splitlines()) == 1


def test_execute_through_the_skill_server(tmp_path: Path, start_node,  # type: ignore
                                          capsys) -> None:
    from test_skill_server import robot_task

    from lfd_ros.io.skill_store import SkillStore
    task, kw, p = robot_task()
    lib = tmp_path / 'lib.db'
    SkillStore(lib).save_task(task)
    # the command runs in this process; the skill server in its own, over DDS
    code, _, err = lfd_here(capsys, 'execute', 'stick_grasp', '--object', '0.3', '0', '0',
                            '--wait', '1')
    assert code == 2 and 'skill server is not running' in err
    start_node('lfd_ros.nodes.skill_server', '--ros-args', '-p', f'library:={lib}', '-p',
               'execution_enabled:=true')     # no sim_bridge here: allowed explicitly
    code, out, err = lfd_here(capsys, 'execute', 'stick_grasp', '--object', f'{p[0] + 0.09}',
                              f'{p[1] + 0.07}', '0', '--goal', f'{p[0] + 0.13}',
                              f'{p[1] + 0.17}', '--duration-scale', '0.5', '--wait', '60')
    # no robot and no simulation here: the first skill's end is not measured, so the
    # execution is judged failed (exit 1) with that skill's line, not assumed done
    assert code == 1, out + err
    assert f'[1/4] {task.skills[0].name}' in out and '[2/4]' not in out
    assert f'FAIL {task.skills[0].name}' in out and 'execution failed' in out
    assert 'not measured' in out
    code, _, err = lfd_here(capsys, 'execute', 'nope', '--object', '0.3', '0', '0', '--goal',
                            '0.3', '0.1')
    assert code == 2 and "unknown task 'nope'" in err
