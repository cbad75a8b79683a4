"""``lfd segment``: changepoints of a demonstration bag, or of a plain series, by BOCPD/BOCPDMS.

``lfd segment BAG`` loads the demonstration (:func:`lfd_ros.io.demos.load_demonstration`),
segments it (:func:`lfd_ros.core.bocpd.segmentation.segment_demonstration`, the MAP
segmentation then the sensory filter) and prints the changepoints, the segments with their
most probable model and, when the bag holds ground-truth phases, F1 (0.25 s margin) and
covering. ``lfd segment --series FILE.csv|FILE.npy`` runs the same detector on a plain series
(one column per feature; a CSV with or without a header row) and prints the changepoint indices
as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lfd_ros.commands import CommandError
from lfd_ros.core.bocpd.models import MODELS
from lfd_ros.core.bocpd.segmentation import (DETECTORS, SegmenterConfig, segment_demonstration,
                                             segment_signal)

NAME = 'segment'
HELP = 'segment a demonstration bag, or a plain series, with BOCPD/BOCPDMS'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', nargs='?', help='a demonstration bag directory')
    parser.add_argument('--series', type=Path, default=None,
                        help='segment a plain series instead: .csv (a header row optional) '
                             'or .npy, one column per feature; prints the changepoints as JSON')
    parser.add_argument('--features', nargs='+', default=None,
                        help='features of the bag to use (default: all)')
    parser.add_argument('--detector', choices=DETECTORS, default='bocpdms',
                        help='BOCPDMS over AR(1..3) (default) or BOCPD with --model')
    parser.add_argument('--model', choices=sorted(MODELS), default='independent',
                        help='observation model of --detector bocpd')
    parser.add_argument('--raw', action='store_true', help='no preprocessing (no z-score, '
                        'no differencing)')
    parser.add_argument('--no-sensory', action='store_true',
                        help='do not filter with sensory (gripper, contact, motion) events')
    parser.add_argument('--no-motion', action='store_true',
                        help='filter with gripper and contact events only, not with where '
                        'the hands start, stop and pause')
    parser.add_argument('--lam', type=float, default=1.5,
                        help='expected segment duration in seconds (1.5)')
    parser.add_argument('--rate', type=float, default=100.0,
                        help='time base of the bag, or sampling rate of the series (100 Hz)')
    parser.add_argument('--json', action='store_true', help='print the bag result as JSON')


def load_series(path: Path) -> np.ndarray:
    """A ``(n_samples, n_features)`` array from a .npy or .csv file (header row optional)."""
    if not path.exists():
        raise CommandError(f'{path} does not exist')
    if path.suffix == '.npy':
        try:
            x = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as err:
            raise CommandError(f'{path}: not a numeric .npy array ({err})') from None
    elif path.suffix == '.csv':
        lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
        if not lines:
            raise CommandError(f'{path} is empty')
        try:
            [float(c) for c in lines[0].split(',')]
            skip = 0
        except ValueError:
            skip = 1                                    # a header row
        try:
            x = np.loadtxt(path, delimiter=',', skiprows=skip, ndmin=2)
        except ValueError as err:
            raise CommandError(f'{path}: not a numeric CSV ({err})') from None
    else:
        raise CommandError(f'{path}: expected a .csv or .npy file')
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise CommandError(f'{path}: expected a non-empty 2-D series, got shape {x.shape}')
    return x


def run(args: argparse.Namespace) -> int:
    if (args.bag is None) == (args.series is None):
        raise CommandError('give either a BAG or --series FILE')
    if args.lam <= 0 or args.rate <= 0:
        raise CommandError('--lam and --rate must be positive')
    cfg = SegmenterConfig(detector=args.detector, model=args.model, lam_s=args.lam,
                          preprocess='raw' if args.raw else 'zscore',
                          sensory=not args.no_sensory,
                          **(dict(motion=False, confirm=False, add_motion=False)
                             if args.no_motion else {}))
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
