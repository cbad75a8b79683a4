"""``lfd dmp``: fit one joint-space DMP to demonstrations in plain files and write its rollout.

Each DEMO file is CSV (comma or whitespace separated; an optional header line) or ``.npy`` (a
2-D array): a time column in seconds, then one column per dimension. The rollout goes from the
demonstrations' mean start to their mean goal, or from ``--start`` to ``--goal``, and is written
as CSV with a header ``t,y0,y1,...``, or as a ``.npy`` array of the same columns when ``--out``
ends in ``.npy``.

``--method conditional`` (the default) learns one DMP per demonstration and, with three or more,
regresses the weights on the start (and goal) offset, so a rollout from a new start uses the
weights its start predicts (:class:`lfd_ros.core.dmp.multi.ConditionalDMP`); with one or two
demonstrations that is their mean. ``--method joint`` fits one set of weights to all of them at
once (the earlier behaviour).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lfd_ros.commands import CommandError
from lfd_ros.core.dmp import DMP
from lfd_ros.core.dmp.basis import WIDTHS
from lfd_ros.core.dmp.multi import ConditionalDMP

NAME = 'dmp'
HELP = 'fit a joint-space DMP to demonstration files (time, then one column per dimension)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('demos', nargs='+', type=Path, metavar='DEMO.csv|DEMO.npy')
    parser.add_argument('--basis', type=int, default=50, help='basis functions (default 50)')
    parser.add_argument('--out', type=Path, required=True, metavar='ROLLOUT.csv|ROLLOUT.npy')
    parser.add_argument('--method', choices=('conditional', 'joint'), default='conditional',
                        help='weights conditioned on the start (default) or one joint fit')
    parser.add_argument('--start', type=float, nargs='+', metavar='V')
    parser.add_argument('--goal', type=float, nargs='+', metavar='V')
    parser.add_argument('--dt', type=float, default=0.0,
                        help="output period (s); default: the first demonstration's")
    parser.add_argument('--duration', type=float, default=0.0,
                        help='tau (s); default: the mean demonstrated duration')
    parser.add_argument('--widths', choices=sorted(WIDTHS), default='paper')
    parser.add_argument('--regularization', type=float, default=1e-8)


def _split(data: np.ndarray, path: Path) -> tuple[np.ndarray, np.ndarray]:
    if data.ndim != 2 or data.shape[1] < 2:
        msg = f'{path}: need a time column and at least one dimension, got shape {data.shape}'
        raise CommandError(msg)
    if not np.all(np.isfinite(data)):
        msg = f'{path}: non-finite values'
        raise CommandError(msg)
    return data[:, 0], data[:, 1:]


def read_demo(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) from a CSV/whitespace file with an optional header line, or a 2-D ``.npy``."""
    if not path.is_file():
        msg = f'{path}: no such file'
        raise CommandError(msg)
    if path.suffix == '.npy':
        try:
            data = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as err:
            msg = f'{path}: not a numeric .npy array ({err})'
            raise CommandError(msg) from None
        try:
            return _split(np.asarray(data, dtype=float), path)
        except (TypeError, ValueError):
            msg = f'{path}: not a numeric .npy array (dtype {data.dtype})'
            raise CommandError(msg) from None
    try:
        text = path.read_text().strip().splitlines()
    except UnicodeDecodeError:
        msg = f'{path}: not a text file (a .npy file must end in .npy)'
        raise CommandError(msg) from None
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
    if not rows:
        msg = f'{path}: no numeric row'
        raise CommandError(msg)
    return _split(np.array(rows), path)


def run(args: argparse.Namespace) -> int:
    demos = [read_demo(p) for p in args.demos]
    model: DMP | ConditionalDMP
    if args.method == 'joint':
        model = DMP(args.basis, widths=args.widths, regularization=args.regularization)
    else:
        model = ConditionalDMP(args.basis, widths=args.widths,
                               regularization=args.regularization)
    model.fit([d[0] for d in demos], [d[1] for d in demos])
    dt = args.dt if args.dt > 0 else float(np.median(np.diff(demos[0][0])))
    tr = model.rollout(args.start, args.goal, dt=dt,
                       duration=args.duration if args.duration > 0 else None)
    table = np.column_stack([tr.t, tr.y])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + '.part')
    if args.out.suffix == '.npy':
        with tmp.open('wb') as fh:
            np.save(fh, table)
    else:
        header = ','.join(['t'] + [f'y{i}' for i in range(tr.y.shape[1])])
        np.savetxt(tmp, table, delimiter=',', header=header, comments='', fmt='%.10g')
    tmp.replace(args.out)
    print(f'fitted {model.n_dims_} dimensions from {len(demos)} demonstration(s) '
          f'({args.method}), {args.basis} basis functions; wrote {len(tr.t)} samples to '
          f'{args.out}')
    return 0
