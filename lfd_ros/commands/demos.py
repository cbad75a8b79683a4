"""``lfd demos``: record scripted demonstrations of the stick-grasp task in simulation.

Starts ``sim_bridge`` and ``teleop_demonstrator`` (and ``recorder``, when
``lfd_ros.nodes.recorder`` exists) as processes on one DDS domain, waits for the demonstrator to
perform ``--count`` demonstrations, prints each outcome, and stops the nodes. With a recorder,
``--out bags/<task>/`` receives one bag per demonstration (the recorder's layout
``<root>/<task>/<task>_<demo_id>_<time>/``, with ``root`` = the parent of ``--out`` and ``task`` =
its name); without one, only the outcomes are reported.

``--style`` picks the operator: ``scripted`` (the phase-by-phase FSM) or ``continuous`` (a
person-like style: lfd_ros.sim.continuous_operator). ``--as-person`` records as a person at a
teleoperation device would: the StartRecording request carries no task parameters, the bag
holds neither ``/lfd/demo_phase`` nor ``/lfd/demo_outcome`` nor ``/lfd/goal/pose``, and the
recorder gets no outcome. The ground truth (the configuration, the operator's phases in
simulation time, the outcome) goes to a side file next to each bag,
``<bag>.truth.json``, for scoring only; nothing that loads bags reads it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from lfd_ros import topics
from lfd_ros.commands import CommandError
from lfd_ros.sim.continuous_operator import STYLES
from lfd_ros.sim.errors import RobotConfigError
from lfd_ros.sim.robots import available_robots, load_robot

#: teleop_demonstrator's exit codes when its demonstrations are done, by the nodes' convention
#: (:mod:`lfd_ros.nodes.runtime`, not imported here: it imports rclpy): ``EXIT_OK`` (0: every
#: one succeeded, or it was stopped) and ``EXIT_FAILED`` (3: one failed its task, an outcome
#: like the others; this command then exits 1). Any other code (1: a traceback, 2: a bad
#: parameter) is the demonstrator's error.
DEMONSTRATOR_DONE = (0, 3)

NAME = 'demos'
HELP = 'perform scripted stick-grasp demonstrations in simulation (one bag each with a recorder)'


#: what a person's recording holds: the robot's sensors and the perceived object pose (no goal
#: marker, no ground-truth phases, no outcome)
PERSON_TOPICS = (
    '^(' + '|'.join(re.escape(t) for t in (topics.CLOCK, topics.JOINT_STATES, topics.IMU,
                                            topics.OBJECT_POSE))
    + '|' + re.escape(topics.wrench('')) + r'[^/]+'
    + '|/lfd/(' + '|'.join(topics.HANDS) + r')_hand/(pose|twist|gripper)' + ')$')
TRUTH_SUFFIX = '.truth.json'


def truth_path(bag_path: str | Path) -> Path:
    """The ground-truth side file of a bag recorded with ``--as-person``."""
    p = Path(bag_path)
    return p.with_name(p.name + TRUTH_SUFFIX)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--robot', default='default', help='robot config '
                        f'({", ".join(available_robots())}; default: default)')
    parser.add_argument('--count', type=int, default=9, help='demonstrations (default 9)')
    parser.add_argument('--out', type=Path, default=Path('bags/stick_grasp'),
                        help='bag folder bags/<task>/ (default bags/stick_grasp)')
    parser.add_argument('--seed', type=int, default=0, help='variation seed (default 0)')
    parser.add_argument('--random', action='store_true',
                        help='seeded random configurations instead of the 3x3 grid')
    parser.add_argument('--rtf', type=float, default=1.0,
                        help='real-time factor of the simulation (default 1; 0 = unpaced)')
    parser.add_argument('--jvrc1-dir', default='', help='JVRC1 model directory')
    parser.add_argument('--rate', type=float, default=500.0,
                        help='state publishing rate of the simulation, Hz (default 500)')
    parser.add_argument('--compress', action='store_true',
                        help="zstd-compress the bags' MCAP chunks")
    parser.add_argument('--no-recorder', action='store_true', help='do not start a recorder')
    parser.add_argument('--style', choices=STYLES, default='scripted',
                        help='operator style: scripted (phase by phase) or continuous '
                        '(person-like); default scripted')
    parser.add_argument('--as-person', action='store_true',
                        help='record as a person would: no task parameters, no phases, no '
                        'outcome in the bag (the ground truth goes to <bag>.truth.json)')
    parser.add_argument('--snapshots', type=Path, default=None,
                        help='save PNG frames of the run there (10 per simulated second)')
    parser.add_argument('--timeout', type=float, default=0.0,
                        help='give up after this many seconds (default: 60 s per demo)')
    parser.add_argument('--log-dir', type=Path, default=None,
                        help='node logs (default: <out>/../.logs/demos-<time>/)')


def _node(module: str, params: dict[str, object], log: Path) -> subprocess.Popen[bytes]:
    args = [sys.executable, '-m', module, '--ros-args']
    for key, value in params.items():
        if value == '':
            continue            # rcl cannot parse an empty override; the default is empty
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        args += ['-p', f'{key}:={value}']
    env = dict(os.environ)
    env.setdefault('MUJOCO_GL', 'egl')
    env.setdefault('PYTHONUNBUFFERED', '1')
    with log.open('wb') as out:
        return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=env)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _write_truth(record: dict[str, object], style: str) -> None:
    """The ground truth of one demonstration, beside its bag (written whole or not at all)."""
    path = truth_path(str(record['bag_path']))
    truth = {'note': 'ground truth for scoring only; not part of the recording',
             'style': style, 'time_base': "simulation time, s (the bag's message stamps)",
             **{k: v for k, v in record.items() if k != 'bag_path'}}
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(json.dumps(truth, indent=1, default=float))
    tmp.replace(path)


def _check_args(args: argparse.Namespace) -> None:
    """Refuse bad arguments (``--out`` must end with a task name)."""
    if args.count < 1:
        msg = f'--count must be >= 1, got {args.count}'
        raise CommandError(msg)
    if not args.rate > 0:
        msg = f'--rate must be > 0 Hz, got {args.rate}'
        raise CommandError(msg)
    if args.rtf < 0:
        msg = f'--rtf must be >= 0, got {args.rtf}'
        raise CommandError(msg)
    try:
        load_robot(args.robot, jvrc1_dir=args.jvrc1_dir or None)
    except RobotConfigError as err:
        raise CommandError(str(err)) from None
    out = args.out.resolve()
    if not out.name.replace('_', '').replace('-', '').isalnum():
        msg = f'--out must end with a task name of [A-Za-z0-9_-], got {out.name!r}'
        raise CommandError(msg)


def _start_graph(procs: list[subprocess.Popen[bytes]], args: argparse.Namespace, out: Path,
                 log_dir: Path, *, have_recorder: bool) -> Path:
    """Start sim_bridge, the recorder (``have_recorder``) and teleop_demonstrator, appended to
    ``procs`` as they start (the demonstrator last); its log."""
    common = {'robot': args.robot, 'jvrc1_dir': args.jvrc1_dir or ''}
    procs.append(_node('lfd_ros.nodes.sim_bridge',
                       {**common, 'real_time_factor': args.rtf, 'ready': True,
                        'rate': args.rate,
                        'snapshot_dir': str(args.snapshots.resolve()) if args.snapshots
                        else ''},
                       log_dir / 'sim_bridge.log'))
    if have_recorder:
        rec = {'bag_root': str(out.parent), 'robot': args.robot, 'compress': args.compress,
               'use_sim_time': True}
        if args.as_person:
            rec['topic_regex'] = PERSON_TOPICS
        procs.append(_node('lfd_ros.nodes.recorder', rec, log_dir / 'recorder.log'))
    demo_log = log_dir / 'teleop_demonstrator.log'
    procs.append(_node('lfd_ros.nodes.teleop_demonstrator',
                       {**common, 'count': args.count, 'seed': args.seed,
                        'random': args.random, 'task': out.name,
                        # the recorder started here is waited for (it imports more than the
                        # demonstrator: under load its services came after a 3 s wait, and
                        # the demonstrations went unrecorded)
                        'recorder': 'always' if have_recorder else 'never',
                        'recorder_wait': 30.0,
                        'style': args.style, 'as_person': args.as_person}, demo_log))
    return demo_log


def _take_outcomes(demo_log: Path, seen: int, outcomes: list[dict[str, object]],
                   args: argparse.Namespace) -> int:
    """Print (and, recorded as a person, write the truth of) the outcomes logged since the
    first ``seen``, appended to ``outcomes``; how many are logged."""
    text = demo_log.read_text(errors='replace') if demo_log.exists() else ''
    lines = [ln for ln in text.splitlines() if ln.startswith('lfd-outcome: ')]
    for line in lines[seen:]:
        rec = json.loads(line[len('lfd-outcome: '):])
        outcomes.append(rec)
        if args.as_person and rec.get('bag_path'):
            _write_truth(rec, args.style)
        mark = 'ok  ' if rec.get('success') else 'FAIL'
        bag = f'  {rec["bag_path"]}' if rec.get('bag_path') else ''
        print(f'{mark} {rec["demo_id"]}: {rec["message"]}{bag}', flush=True)
    return len(lines)


def _follow(procs: list[subprocess.Popen[bytes]], demo_log: Path, log_dir: Path,
            args: argparse.Namespace) -> list[dict[str, object]]:
    """The outcomes, as the demonstrator (the last of ``procs``) logs them, until it exits;
    refused when another process exits first, at the timeout, or when outcomes are missing."""
    demo = procs[-1]
    timeout = args.timeout or 60.0 * args.count + 30.0
    deadline = time.monotonic() + timeout
    seen = 0
    outcomes: list[dict[str, object]] = []
    while True:
        seen = _take_outcomes(demo_log, seen, outcomes, args)
        if demo.poll() is not None:
            break
        for p in procs[:-1]:
            if p.poll() is not None:
                module: str = p.args[2]  # type: ignore[index,assignment]  # _node's list
                msg = f'{module} exited early (code {p.returncode}); see {log_dir}'
                raise CommandError(msg)
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout:.0f} s with {seen} of {args.count} ' \
                  f'demonstrations; see {log_dir}'
            raise CommandError(msg)
        time.sleep(0.2)
    if demo.returncode not in DEMONSTRATOR_DONE or seen < args.count:
        msg = (f'teleop_demonstrator exited with code {demo.returncode} after {seen} of '
               f'{args.count} demonstrations; see {demo_log}')
        raise CommandError(msg)
    return outcomes


def run(args: argparse.Namespace) -> int:
    _check_args(args)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    log_dir = args.log_dir or out.parent / '.logs' / f'demos-{time.strftime("%Y%m%d-%H%M%S")}'
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: list[subprocess.Popen[bytes]] = []
    have_recorder = (not args.no_recorder
                     and importlib.util.find_spec('lfd_ros.nodes.recorder') is not None)
    try:
        demo_log = _start_graph(procs, args, out, log_dir, have_recorder=have_recorder)
        outcomes = _follow(procs, demo_log, log_dir, args)
    finally:
        for p in reversed(procs):
            _stop(p)
    ok = sum(bool(o.get('success')) for o in outcomes)
    where = f'bags in {out}' if have_recorder else 'no recorder: outcomes only'
    print(f'{ok}/{len(outcomes)} demonstrations succeeded ({where}; logs in {log_dir})')
    return 0 if ok == len(outcomes) == args.count else 1
