"""``lfd demos``'s parts without a graph: the arguments refused, the outcomes taken from the
demonstrator's log (and the truth written beside a bag recorded as a person)."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from lfd_ros.commands import CommandError, demos


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    demos.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize(('argv', 'message'), [
    (('--count', '0'), '--count must be >= 1, got 0'),
    (('--rate', '0'), '--rate must be > 0 Hz'),
    (('--rtf', '-1'), '--rtf must be >= 0'),
    (('--out', 'bags/a b'), '--out must end with a task name'),
    (('--robot', 'no_such_robot'), 'no_such_robot'),
])
def test_bad_arguments_are_refused(argv: tuple[str, ...], message: str) -> None:
    with pytest.raises(CommandError, match=message):
        demos._check_args(parse(*argv))


def test_good_arguments_pass(tmp_path: Path) -> None:
    demos._check_args(parse('--out', str(tmp_path / 'my-task_2')))


def test_take_outcomes_prints_each_once_and_writes_the_truth(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / 'teleop_demonstrator.log'
    args = parse('--as-person', '--style', 'continuous')
    outcomes: list[dict[str, object]] = []
    assert demos._take_outcomes(log, 0, outcomes, args) == 0      # no log yet
    bag = tmp_path / 'stick_grasp_demo_000'
    first = {'demo_id': 'demo_000', 'success': True, 'message': 'placed',
             'bag_path': str(bag), 'phases': [['approach', 0.5]]}
    log.write_text('[INFO] starting\nlfd-outcome: ' + json.dumps(first) + '\n')
    assert demos._take_outcomes(log, 0, outcomes, args) == 1
    second = {'demo_id': 'demo_001', 'success': False, 'message': 'dropped'}
    with log.open('a') as f:
        f.write('lfd-outcome: ' + json.dumps(second) + '\n')
    assert demos._take_outcomes(log, 1, outcomes, args) == 2
    assert outcomes == [first, second]
    assert capsys.readouterr().out.splitlines() == [
        f'ok   demo_000: placed  {bag}', 'FAIL demo_001: dropped']
    truth = json.loads(demos.truth_path(bag).read_text())
    assert truth['style'] == 'continuous' and truth['phases'] == [['approach', 0.5]]
    assert 'bag_path' not in truth


def test_exit_codes_follow_the_nodes_convention() -> None:
    runtime = pytest.importorskip('lfd_ros.nodes.runtime')
    assert demos.DEMONSTRATOR_DONE == (runtime.EXIT_OK, runtime.EXIT_FAILED)


@pytest.mark.parametrize(('code', 'done'), [(0, True), (3, True), (1, False), (2, False)])
def test_a_failed_demonstration_is_an_outcome_an_error_is_not(
        tmp_path: Path, code: int, done: bool) -> None:
    """The demonstrator's exit 3 (a demonstration failed its task) gives the outcomes, as 0
    does; 1 (a traceback) or 2 (a bad parameter) is refused with its code."""
    log = tmp_path / 'teleop_demonstrator.log'
    record = {'demo_id': 'demo_000', 'success': code == 0, 'message': 'x'}
    script = (f'import json, sys, pathlib; pathlib.Path({str(log)!r}).write_text('
              f'"lfd-outcome: " + json.dumps({record!r}) + "\\n"); sys.exit({code})')
    demo = subprocess.Popen([sys.executable, '-c', script])
    args = parse('--count', '1', '--timeout', '60')
    if done:
        assert demos._follow([demo], log, tmp_path, args) == [record]
    else:
        with pytest.raises(CommandError, match=f'exited with code {code} after 1 of 1'):
            demos._follow([demo], log, tmp_path, args)
