"""``lfd dmp``: fit one joint-space DMP to demonstrations in plain files and write its rollout.

Each DEMO file is CSV (comma or whitespace separated; an optional header line): a time column in
seconds, then one column per dimension. The rollout goes from the demonstrations' mean start to
their mean goal, or from ``--start`` to ``--goal``, and is written as CSV with a header
``t,y0,y1,...``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lfd_ros.commands import CommandError
from lfd_ros.core.dmp import DMP
from lfd_ros.core.dmp.basis import WIDTHS

NAME = 'dmp'
HELP = 'fit a joint-space DMP to demonstration files (time, then one column per dimension)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('demos', nargs='+', type=Path, metavar='DEMO.csv')
    parser.add_argument('--basis', type=int, default=50, help='basis functions (default 50)')
    parser.add_argument('--out', type=Path, required=True, metavar='ROLLOUT.csv')
    parser.add_argument('--start', type=float, nargs='+', metavar='V')
    parser.add_argument('--goal', type=float, nargs='+', metavar='V')
    parser.add_argument('--dt', type=float, default=0.0,
                        help='output period (s); default: the first demonstration\'s')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='tau (s); default: the mean demonstrated duration')
    parser.add_argument('--widths', choices=sorted(WIDTHS), default='paper')
    parser.add_argument('--regularization', type=float, default=1e-8)


def read_demo(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) from a CSV/whitespace file with an optional header line."""
    if not path.is_file():
        msg = f'{path}: no such file'
        raise CommandError(msg)
    text = path.read_text().strip().splitlines()
    if not text:
        msg = f'{path}: empty file'
        raise CommandError(msg)
    rows = []
    for i, line in enumerate(text):
        parts = line.replace(',', ' ').split()
        if not parts:
            continue
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            if i == 0:
                continue  # header
            msg = f'{path}:{i + 1}: not a number in {line.strip()!r}'
            raise CommandError(msg) from None
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        msg = f'{path}: rows have different numbers of columns ({sorted(widths)})'
        raise CommandError(msg)
    data = np.array(rows)
    if data.ndim != 2 or data.shape[1] < 2:
        msg = f'{path}: need a time column and at least one dimension'
        raise CommandError(msg)
    return data[:, 0], data[:, 1:]


def run(args: argparse.Namespace) -> int:
    demos = [read_demo(p) for p in args.demos]
    dmp = DMP(args.basis, widths=args.widths, regularization=args.regularization)
    dmp.fit([d[0] for d in demos], [d[1] for d in demos])
    dt = args.dt if args.dt > 0 else float(np.median(np.diff(demos[0][0])))
    tr = dmp.rollout(args.start, args.goal, dt=dt,
                     duration=args.duration if args.duration > 0 else None)
    header = ','.join(['t'] + [f'y{i}' for i in range(tr.y.shape[1])])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(args.out, np.column_stack([tr.t, tr.y]), delimiter=',', header=header,
               comments='', fmt='%.10g')
    print(f'fitted {dmp.n_dims_} dimensions from {len(demos)} demonstration(s), '
          f'{args.basis} basis functions; wrote {len(tr.t)} samples to {args.out}')
    return 0
