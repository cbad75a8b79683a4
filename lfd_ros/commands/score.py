"""``lfd score``: rank every feature of a task's demonstrations and select the relevant ones."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lfd_ros.commands import CommandError
from lfd_ros.core.selection import SELECTIONS, score_and_select
from lfd_ros.io.demos import load_task

NAME = 'score'
HELP = "score the features of a task's demonstrations (DTW + weighted correlation)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bags', nargs='+', help='a task folder of bags, or bag directories')
    parser.add_argument('--method', choices=SELECTIONS, default='threshold',
                        help="selection: the paper's T x best rule, or the surrogate test "
                             'with FDR control (both are reported)')
    parser.add_argument('--threshold', type=float, default=0.0,
                        help='T of the threshold rule (0.9) or q of the FDR (0.05)')
    parser.add_argument('--band', type=float, default=0.1,
                        help='Sakoe-Chiba band, fraction of the longer demonstration (0.1)')
    parser.add_argument('--rate', type=float, default=100.0, help='time base (Hz)')
    parser.add_argument('--jobs', type=int, default=2, help='threads (2)')
    parser.add_argument('--top', type=int, default=30, help='rows of the table (0: all)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the surrogates')
    parser.add_argument('--plots', type=Path, default=None, help='write plots to this folder')
    parser.add_argument('--json', type=Path, default=None, help='write the scores as JSON')


def run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise CommandError(f'--jobs must be >= 1, got {args.jobs}')
    if not 0.0 < args.band <= 1.0:
        raise CommandError(f'--band must be in (0, 1], got {args.band}')
    paths = [Path(p) for p in args.bags]
    for p in paths:
        if not p.exists():
            raise CommandError(f'{p} does not exist')
    source = paths[0] if len(paths) == 1 else paths
    demos = load_task(source, rate=args.rate)
    result = score_and_select(demos, method=args.method, threshold=args.threshold or None,
                              band=args.band, n_jobs=args.jobs, seed=args.seed)
    scores, sel = result.scores, result.selection
    print(f'task {demos[0].task!r}: {len(demos)} demonstrations, {len(scores.feature_names)} '
          f'features, robot {demos[0].robot!r}')
    print(scores.table(top=args.top or None, selected=sel.features))
    for s in (sel, result.other):
        if s is not None:
            print(f'selection ({s.method}, {"T" if s.method == "threshold" else "q"} = '
                  f'{s.threshold:g}): {len(s.features)} feature(s): {", ".join(s.features)}')
    for w in result.warnings:
        print(f'warning: {w}')
    if args.plots is not None:
        from lfd_ros.core.features import Normalizer
        from lfd_ros.viz.feature_plots import write_scoring_plots
        normalized = Normalizer().fit_transform(demos)
        written = write_scoring_plots(scores, normalized, sel.features, args.plots)
        print(f'wrote {len(written)} plots to {args.plots}')
    if args.json is not None:
        doc = {'task': demos[0].task, 'demos': list(scores.demo_names),
               'selection': {'method': sel.method, 'threshold': sel.threshold,
                             'features': list(sel.features)},
               'scores': [{'name': n, 'correlation': float(scores.correlation[k]),
                           'dtw_distance': float(scores.distance_normalized[k]),
                           'weighted_score': float(scores.weighted[k]),
                           'p_value': float(scores.p_value[k]),
                           'constant': bool(scores.constant[k])}
                          for k, n in ((k, scores.feature_names[k])
                                       for k in scores.ranking())],
               'warnings': list(result.warnings)}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=1))
    return 0
