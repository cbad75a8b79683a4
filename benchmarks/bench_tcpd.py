"""Change-point quality of ``lfd segment --series`` defaults on real and synthetic series.

Real: the 25 annotated series of ``benchmarks/data/tcpd/`` (TCPD, van den Burg & Williams 2020;
24 univariate, 1 bivariate; each marked ``dev`` or ``holdout``, see its README), scored exactly
as TCPDBench scores its "default" experiment: F1 with a 5-sample margin against all the
annotators (precision against their union, recall averaged over them) and segmentation covering
averaged over them (:mod:`lfd_ros.core.metrics`), each averaged over the series. Synthetic:
families of :mod:`lfd_ros.core.bocpd.synthetic_series` with known truth (one annotator),
short (20-60 samples, one change) and long (600-1500 samples, 2-5 changes), 8 seeds each, and
multivariate ones (d = 3 and 6).

Methods: ``zero`` (no changepoint at all, TCPDBench's baseline), ``lfd_ros`` (what ``lfd segment
--series FILE`` does with its default settings: :func:`lfd_ros.core.bocpd.series.segment_series`),
``old`` (the settings ``--series`` used before, :class:`SegmenterConfig` at 100 Hz with a 1.5 s
hazard), and ``binseg`` (ruptures' binary segmentation, normal mean-and-variance cost, penalty
``3 d log T`` per changepoint (MBIC-like) and minimum size 2: an approximation of TCPDBench's
default binseg, which is R ``changepoint``'s BinSeg with the MBIC penalty, not a reproduction of
it). The reference figures (issue 17's table, TCPDBench defaults on 30 real series): zero
F1 0.669 / cover 0.583; binseg 0.744 / 0.706 (the best default); BOCPD 0.690 / 0.636.

Cost: the median per-sample ``update`` of the default detector for d = 6 at T = 500 and 4000
(issue 17: <= 50 us, flat in T) and the whole run's CPU time per sample, against the old
implementation (the per-model recursion with the old pruning, 1e-6 after 30 samples) and the
fused recursion with the old pruning, alternated in this process (the machine may be loaded:
the ratio is the fair figure), with a check that all three give the same changepoints.

Run: ``python benchmarks/bench_tcpd.py`` (``--real`` only the real series, ``--method NAME``
one method besides ``zero``, ``--cost`` only the cost).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lfd_ros.core.bocpd.segmentation import SegmenterConfig, segment_signal
from lfd_ros.core.bocpd.series import SeriesConfig, prepare_series, segment_series, series_detector
from lfd_ros.core.bocpd.synthetic_series import FAMILIES, synthetic_series
from lfd_ros.core.metrics import covering, f_measure

DATA = Path(__file__).parent / 'data' / 'tcpd' / 'tcpd_subset.json'
Method = Callable[[np.ndarray], list[int]]


def _zero(x: np.ndarray) -> list[int]:
    return []


def _ours(x: np.ndarray) -> list[int]:
    return segment_series(x).changepoints


def _old(x: np.ndarray) -> list[int]:
    cps, _, _ = segment_signal(x, rate=100.0, config=SegmenterConfig(sensory=False))
    return cps


def _binseg(x: np.ndarray) -> list[int]:
    import ruptures as rpt
    z = np.where(np.isfinite(x), x, np.nan)
    z = np.where(np.isnan(z), np.nanmean(z, axis=0), z)
    z = (z - z.mean(axis=0)) / np.where(z.std(axis=0) > 0, z.std(axis=0), 1.0)
    n, d = z.shape
    if n < 6:
        return []
    algo = rpt.Binseg(model='normal', min_size=2, jump=1).fit(z)
    try:
        bkps = algo.predict(pen=3 * d * np.log(n))
    except Exception:  # noqa: BLE001 - ruptures raises on degenerate segments
        return []
    return [b for b in bkps if b < n]


METHODS: dict[str, Method] = {'zero': _zero, 'lfd_ros': _ours, 'old': _old, 'binseg': _binseg}


def load_real() -> dict[str, dict]:
    return json.loads(DATA.read_text())


def score(method: Method, x: np.ndarray, ann: dict[str, list[int]]) -> tuple[float, float, int]:
    cps = method(x)
    n = len(x)
    return f_measure(ann, cps, margin=5), covering(ann, cps, n), len(cps)


def synthetic_sets() -> dict[str, list[tuple[np.ndarray, list[int]]]]:
    sets: dict[str, list[tuple[np.ndarray, list[int]]]] = {}
    for fam in FAMILIES:
        for length, lo, hi in (('short', 20, 60), ('long', 600, 1500)):
            items = []
            for seed in range(8):
                rng = np.random.default_rng(1000 * (FAMILIES.index(fam) + 1) + seed
                                            + (500 if length == 'long' else 0))
                n = int(rng.integers(lo, hi + 1))
                items.append(synthetic_series(fam, rng, n))
            sets[f'{fam}/{length}'] = items
    for d in (3, 6):
        items = []
        for seed in range(8):
            rng = np.random.default_rng(90_000 + 10 * d + seed)
            items.append(synthetic_series('multi', rng, int(rng.integers(200, 800)), d=d))
        sets[f'multi/d={d}'] = items
    return sets


#: the defaults before the fused recursion: per-model recursion, prune at 1e-6 after 30 samples
OLD_COST = SeriesConfig(threshold=1e-6, grace=30, fused=False)
COST_CONFIGS = {'old (per-model, 1e-6/30)': OLD_COST,
                'fused, old pruning': SeriesConfig(threshold=1e-6, grace=30),
                'default (fused, 1e-4/10)': SeriesConfig()}


def _per_sample(z: np.ndarray, cfg: SeriesConfig) -> tuple[float, float, list[int]]:
    """Median of the detector's per-sample ``update`` (wall clock, one call at a time) and
    the whole :func:`segment_series` run's CPU time per sample."""
    det = series_detector(z, cfg)
    upd = det.update
    clock = time.perf_counter
    times = np.empty(len(z))
    for i in range(len(z)):
        t0 = clock()
        upd(z[i])
        times[i] = clock() - t0
    t0 = time.process_time()
    cps = segment_series(z, cfg).changepoints
    whole = (time.process_time() - t0) / len(z)
    return float(np.median(times)) * 1e6, whole * 1e6, cps


def cost_per_sample() -> None:
    """Per-sample cost of the defaults against the old implementation, side by side in this
    process (alternated, best of 2), d = 6 at T = 500 and 4000 (flat in T) and d = 1."""
    print(f'\nper-sample cost (uptime: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} '
          f'{os.getloadavg()[2]:.2f} on {os.cpu_count()} cores); median of update() '
          '(wall) / whole segment_series run (CPU) per sample; target <= 50 us median, d = 6')
    rng = np.random.default_rng(0)
    for d, n in ((6, 500), (6, 4000), (1, 4000)):
        x, _ = synthetic_series('multi' if d > 1 else 'mean', rng, n, d=d)
        z = prepare_series(x)
        best: dict[str, list[float]] = {}
        same = True
        for _ in range(2):
            ref = None
            for name, cfg in COST_CONFIGS.items():
                med, whole, cps = _per_sample(z, cfg)
                b = best.setdefault(name, [np.inf, np.inf])
                best[name] = [min(b[0], med), min(b[1], whole)]
                same &= ref is None or cps == ref
                ref = cps
        old = best['old (per-model, 1e-6/30)']
        line = f'  d = {d}, T = {n:5d}:'
        for name, (med, whole) in best.items():
            line += f'  {name} {med:6.1f} / {whole:6.1f} us'
        new = best['default (fused, 1e-4/10)']
        print(line + f'  -> {old[0] / new[0]:.1f}x / {old[1] / new[1]:.1f}x faster, '
              f'changepoints {"identical" if same else "DIFFER"}')


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--real', action='store_true', help='real series only')
    ap.add_argument('--method', action='append', choices=sorted(METHODS), default=None)
    ap.add_argument('--verbose', action='store_true', help='per-series rows')
    ap.add_argument('--cost', action='store_true', help='per-sample cost only')
    args = ap.parse_args()
    if args.cost:
        cost_per_sample()
        return
    names = ['zero', *(args.method or ['lfd_ros', 'old', 'binseg'])]
    methods = {k: METHODS[k] for k in dict.fromkeys(names)}
    real = load_real()
    print(f'TCPD subset: {len(real)} annotated series ({DATA.name}); F1 (margin 5) and covering, '
          'mean over series')
    rows: dict[str, dict[str, list[tuple[float, float, int]]]] = {m: {} for m in methods}
    times = dict.fromkeys(methods, 0.0)
    for name, item in real.items():
        x = np.array([[np.nan if v is None else v for v in r] for r in item['series']], float)
        group = ('multi' if item['n_dim'] > 1 else 'uni') + '/' + item['split']
        for m, fn in methods.items():
            t0 = time.perf_counter()
            res = score(fn, x, item['annotations'])
            times[m] += time.perf_counter() - t0
            rows[m].setdefault(group, []).append(res)
            rows[m].setdefault('uni/all' if item['n_dim'] == 1 else 'multi/all', []).append(res)
            if args.verbose:
                print(f'  {name:20s} {m:8s} F1 {res[0]:.3f} cover {res[1]:.3f} n_cps {res[2]}')
    groups = ['uni/dev', 'uni/holdout', 'uni/all', 'multi/all']
    print(f'{"group":14s}' + ''.join(f'{m:>22s}' for m in methods))
    for g in groups:
        line = f'{g:14s}'
        for m in methods:
            r = rows[m].get(g, [])
            if r:
                line += f'{np.mean([a[0] for a in r]):>10.3f} / {np.mean([a[1] for a in r]):.3f}  '
            else:
                line += f'{"-":>22s}'
        print(line + f'  (n={len(rows[next(iter(methods))].get(g, []))})')
    print('time (s): ' + ', '.join(f'{m} {t:.2f}' for m, t in times.items()))
    ours = rows.get('lfd_ros', {}).get('uni/all')
    if ours:
        f1, cov = np.mean([a[0] for a in ours]), np.mean([a[1] for a in ours])
        print(f'target univariate F1 >= 0.75: {"met" if f1 >= 0.75 else "NOT met"} ({f1:.3f}); '
              f'covering >= 0.71: {"met" if cov >= 0.71 else "NOT met"} ({cov:.3f}); '
              f'vs binseg (published default) F1 {f1 / 0.744:.2f}x, covering {cov / 0.706:.2f}x')
    cost_per_sample()
    if args.real:
        return
    print('\nsynthetic families (8 series each, one annotator = the truth): F1 / covering')
    print(f'{"family":18s}' + ''.join(f'{m:>22s}' for m in methods))
    agg: dict[str, list[tuple[float, float, int]]] = {m: [] for m in methods}
    for fam, items in synthetic_sets().items():
        line = f'{fam:18s}'
        for m, fn in methods.items():
            res = [score(fn, x, {'truth': cps}) for x, cps in items]
            agg[m] += res
            line += (f'{np.mean([a[0] for a in res]):>10.3f} / '
                     f'{np.mean([a[1] for a in res]):.3f}  ')
        print(line)
    print(f'{"all":18s}' + ''.join(f'{np.mean([a[0] for a in agg[m]]):>10.3f} / '
                                   f'{np.mean([a[1] for a in agg[m]]):.3f}  ' for m in methods))


if __name__ == '__main__':
    main()
