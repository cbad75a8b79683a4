"""``lfd segment``: changepoints of a demonstration bag, or of a plain series, by BOCPD/BOCPDMS.

``lfd segment BAG`` loads the demonstration (:func:`lfd_ros.io.demos.load_demonstration`),
segments it (:func:`lfd_ros.core.bocpd.segmentation.segment_demonstration`, the MAP
segmentation then the sensory filter) and prints the changepoints, the segments with their
most probable model and, when the bag holds ground-truth phases, F1 (0.25 s margin) and
covering. ``lfd segment --series FILE.csv|FILE.npy`` segments a plain series (one column per
feature, several columns = multivariate; a CSV with or without a header row, comma, semicolon,
tab or space separated, empty or ``nan`` cells skipped, columns without any number such as dates
left out) and prints the changepoint indices as JSON. A plain series has no rate and no typical
phase length, so by default its priors come from the series itself
(:func:`lfd_ros.core.bocpd.series.segment_series`: hazard scaled with the length, robust noise
prior, mean / AR(1) / linear-trend universe, outliers and too-short
segments removed); ``--lam`` (with ``--rate``), ``--detector`` or ``--model`` select the
demonstration detector instead, with those settings.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.commands import CommandError
from lfd_ros.core.bocpd.models import MODELS
from lfd_ros.core.bocpd.segmentation import (
    DETECTORS,
    SegmenterConfig,
    segment_demonstration,
    segment_signal,
)
from lfd_ros.core.bocpd.series import segment_series

NAME = 'segment'
HELP = 'segment a demonstration bag, or a plain series, with BOCPD/BOCPDMS'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', nargs='?', help='a demonstration bag directory')
    parser.add_argument('--series', type=Path, default=None,
                        help='segment a plain series instead: .csv/.txt (a header row '
                             'optional) or .npy, one column per feature (several: '
                             'multivariate); priors from the series itself unless --lam, '
                             '--detector or --model is given; prints the changepoints as JSON')
    parser.add_argument('--features', nargs='+', default=None,
                        help='features of the bag to use (default: all)')
    parser.add_argument('--detector', choices=DETECTORS, default=None,
                        help='BOCPDMS over AR(1..3) (default for bags) or BOCPD with --model')
    parser.add_argument('--model', choices=sorted(MODELS), default=None,
                        help='observation model of --detector bocpd (default independent)')
    parser.add_argument('--raw', action='store_true', help='no preprocessing (no z-score, '
                        'no differencing)')
    parser.add_argument('--no-sensory', action='store_true',
                        help='do not filter with sensory (gripper, contact, motion) events')
    parser.add_argument('--no-motion', action='store_true',
                        help='filter with gripper and contact events only, not with where '
                        'the hands start, stop and pause')
    parser.add_argument('--lam', type=float, default=None,
                        help='expected segment duration in seconds (bags: 1.5; series: '
                        'from the series length unless given)')
    parser.add_argument('--rate', type=float, default=100.0,
                        help='time base of the bag, or sampling rate of the series (100 Hz)')
    parser.add_argument('--json', action='store_true', help='print the bag result as JSON')


def _cells(line: str) -> list[str]:
    for sep in (',', ';', '\t'):
        if sep in line:
            return [c.strip() for c in line.split(sep)]
    return line.split()


def _number(cell: str) -> float:
    """A cell's value; empty, ``nan``, ``NA`` and ``null`` cells are missing (NaN)."""
    if cell.strip().strip('"').lower() in ('', 'nan', 'na', 'null', 'none'):
        return float('nan')
    return float(cell.strip().strip('"'))


def load_series(path: Path) -> np.ndarray:
    """A ``(n_samples, n_features)`` array from a .npy or .csv/.txt file (header row optional)."""
    if not path.exists():
        raise CommandError(f'{path} does not exist')
    if path.suffix == '.npy':
        try:
            x = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as err:
            raise CommandError(f'{path}: not a numeric .npy array ({err})') from None
    elif path.suffix in ('.csv', '.txt', '.tsv'):
        try:
            lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
        except UnicodeDecodeError:
            raise CommandError(f'{path}: not a text file') from None
        if not lines:
            raise CommandError(f'{path} is empty')
        table = [_cells(line) for line in lines]
        widths = sorted({len(r) for r in table})
        if len(widths) != 1:
            raise CommandError(f'{path}: rows have different numbers of columns ({widths})')

        def numeric(cell: str) -> bool:
            try:
                _number(cell)
            except ValueError:
                return False
            return True

        header = not all(numeric(c) for c in table[0])
        body = table[1:] if header else table
        if not body:
            raise CommandError(f'{path}: no numeric row (only a header?)')
        # a column with no number at all (dates, labels) is not a feature: left out
        keep = [j for j in range(widths[0]) if any(numeric(r[j]) and r[j].strip() for r in body)]
        if not keep:
            raise CommandError(f'{path}: no numeric column')
        rows: list[list[float]] = []
        for i, r in enumerate(body):
            try:
                rows.append([_number(r[j]) for j in keep])
            except ValueError:
                line = lines[i + int(header)].strip()
                raise CommandError(f'{path}:{i + 1 + int(header)}: not a number in '
                                   f'{line!r}') from None
        if len(keep) < widths[0]:
            dropped = [j for j in range(widths[0]) if j not in keep]
            print(f'lfd segment: left out non-numeric column(s) {dropped}', file=sys.stderr)
        x = np.array(rows, dtype=float)
    else:
        raise CommandError(f'{path}: expected a .csv, .txt or .npy file')
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise CommandError(f'{path}: expected a non-empty 2-D series, got shape {x.shape}')
    return x


def run(args: argparse.Namespace) -> int:
    if (args.bag is None) == (args.series is None):
        raise CommandError('give either a BAG or --series FILE')
    if (args.lam is not None and args.lam <= 0) or args.rate <= 0:
        raise CommandError('--lam and --rate must be positive')
    if args.series is not None and args.lam is None and args.detector is None \
            and args.model is None:
        x = load_series(args.series)
        if not np.isfinite(x).any():
            raise CommandError(f'{args.series}: no finite value')
        series = segment_series(x)
        if series.n_skipped:
            print(f'lfd segment: skipped {series.n_skipped} non-finite sample(s)', file=sys.stderr)
        print(json.dumps(series.changepoints))
        return 0
    no_motion: dict[str, Any] = ({'motion': False, 'confirm': False, 'add_motion': False}
                                 if args.no_motion else {})
    cfg = SegmenterConfig(detector=args.detector or 'bocpdms', model=args.model or 'independent',
                          lam_s=1.5 if args.lam is None else args.lam,
                          preprocess='raw' if args.raw else 'zscore',
                          sensory=not args.no_sensory, **no_motion)
    if args.series is not None:
        x = load_series(args.series)
        cps, _, det = segment_signal(x, rate=args.rate, config=cfg)
        if det.n_skipped_:
            print(f'lfd segment: skipped {det.n_skipped_} non-finite sample(s)', file=sys.stderr)
        print(json.dumps(cps))
        return 0
    from lfd_ros.io.demos import load_demonstration
    path = Path(args.bag)
    if not path.exists():
        raise CommandError(f'{path} does not exist')
    demo = load_demonstration(path, rate=args.rate)
    res = segment_demonstration(demo, features=args.features, config=cfg)
    rate = demo.rate or args.rate
    if args.json:
        print(json.dumps({
            'demo': demo.name, 'n_samples': res.n_samples, 'features': list(res.features),
            'changepoints': res.changepoints,
            'times': [round(c / rate, 4) for c in res.changepoints],
            'segments': [{'start': s.start, 'end': s.end, 'model': s.model}
                         for s in res.segments],
            'ground_truth': res.ground_truth, 'f1': res.f1, 'covering': res.covering}))
        return 0
    print(f'demonstration {demo.name!r}: {res.n_samples} samples at {rate:g} Hz, '
          f'{len(res.features)} feature(s)')
    print(f'changepoints: {res.changepoints}')
    print(f'times (s): {[round(c / rate, 2) for c in res.changepoints]}')
    for s in res.segments:
        print(f'  segment {s.start:6d} .. {s.end:6d}  ({(s.end - s.start) / rate:6.2f} s)  '
              f'{s.model}')
    if res.ground_truth is not None:
        print(f'ground truth: {res.ground_truth}')
        print(f'F1 (0.25 s margin) = {res.f1:.3f}, covering = {res.covering:.3f}')
    return 0
