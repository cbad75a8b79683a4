"""``lfd demo``: the main job — demonstrations to a generalized skill in simulation, with a report.

Starts the graph, records the scripted teleoperated demonstrations with the segmenter running
live, scores the features, segments (live and offline) and learns the task, executes it for new
stick and goal poses, and writes ``OUT/report/index.html`` and ``OUT/report/metrics.json``.
"""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path

from lfd_ros.commands import CommandError

NAME = 'demo'
HELP = 'the main job: demonstrate, score, segment, learn and execute the stick grasp; report'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--out', type=Path, default=Path('out'), help='output folder (out/)')
    parser.add_argument('--robot', default='default', help='default or jvrc1')
    parser.add_argument('--task', default='stick_grasp',
                        help='the task demonstrated, learned and executed (lfd_ros.sim.tasks: '
                        'stick_grasp, box_push)')
    parser.add_argument('--jvrc1-dir', default='', help='JVRC1 model directory (robot jvrc1)')
    parser.add_argument('--count', type=int, default=9, help='demonstrations (9)')
    parser.add_argument('--inside', type=int, default=10,
                        help='executions inside the demonstrated range (10)')
    parser.add_argument('--outside', type=int, default=5,
                        help='executions outside it by up to 10 cm (5)')
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--rtf', type=float, default=3.0,
                        help='real-time factor of the simulation during the executions (3.0; '
                        'no person is in the loop then; 0: as fast as it can); the '
                        'demonstrations run at real time')
    parser.add_argument('--samples', type=Path, default=Path('bags/samples'),
                        help='sample bags whose selection starts the live segmenter')
    parser.add_argument('--segmentation', choices=('bocpd', 'phases'), default='bocpd',
                        help="where the skills are cut: 'bocpd', the segmenter's changepoints "
                        "(default, what a person's recording has), or 'phases', the "
                        'ground-truth phases of the scripted demonstrations (an evaluation '
                        'option: privileged information, labelled so in the report)')
    parser.add_argument('--allow-shared-domain', action='store_true',
                        help='start even when another lfd graph runs on this ROS_DOMAIN_ID '
                        '(by default the demo refuses: two graphs on one domain mix their '
                        'topics)')
    parser.add_argument('--fresh', action='store_true',
                        help='delete OUT first (otherwise OUT must not hold a previous run)')


def run(args: argparse.Namespace) -> int:
    from lfd_ros.io.bags import find_bags
    from lfd_ros.io.demos import load_task
    from lfd_ros.job.main_job import JobConfig, MainJob, Progress
    from lfd_ros.viz.job_report import build_job_report, times_section

    if not args.rtf >= 0:
        raise CommandError(f'--rtf must be >= 0 (0: as fast as the simulation can), got '
                           f'{args.rtf}')
    if args.count < 2:
        raise CommandError(f'--count must be at least 2 (scoring compares demonstrations), '
                           f'got {args.count}')
    # the main job is a simulation on this machine: keep its DDS traffic here unless told otherwise
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from lfd_ros.sim.tasks import TASK_NAMES
    if args.task not in TASK_NAMES:
        raise CommandError(f'unknown task {args.task!r}; known tasks: {list(TASK_NAMES)}')
    if args.fresh and args.out.exists():
        shutil.rmtree(args.out)
    if args.robot == 'jvrc1' and not args.jvrc1_dir:
        args.jvrc1_dir = os.environ.get('JVRC1_DIR', '')
    config = JobConfig(out=args.out, robot=args.robot, jvrc1_dir=args.jvrc1_dir,
                       count=args.count, inside=args.inside, outside=args.outside,
                       seed=args.seed, rtf=args.rtf, samples=args.samples,
                       segmentation=args.segmentation, task=args.task,
                       allow_shared_domain=args.allow_shared_domain)
    progress = Progress()
    job = MainJob(config, progress)
    results = job.run()
    with progress.stage('report', 'drawing the report'):
        demos = load_task(find_bags(job.task_dir))
        report = build_job_report(job.out / 'report', results, demos,
                                  reproductions=job.reproductions, hand=config.hand)
    results['stage_seconds'] = dict(progress.times.seconds)
    times_section(report, results)
    index = report.write()
    ex = results.get('execution', {})
    progress.line(f'report: {index}')
    progress.line(f'success inside the demonstrated range: {ex.get("success_inside", 0):.0%}, '
                  f'outside: {ex.get("success_outside", float("nan")):.0%}')
    return 0
