"""Benchmark: the DTW kernels on the scoring benchmark's pairs, side by side with dtaidistance.

Every feature (~200) of the first ``--pairs`` pairs of the 9 synthetic 10-20 s demonstrations at
100 Hz, Sakoe-Chiba band 10 % of the longer series, distance and warping path. Reference:
``dtaidistance.dtw.warping_path_fast`` (C, distance and path, one call per feature) on the same
pairs and band (window = radius + 1, the same cells); ``dtaidistance.dtw.distance_fast``
(distance only, no path) is printed as a lower bound. Target: within 2x of dtaidistance.
"""

from __future__ import annotations

import argparse
import itertools
import os
import time

import numpy as np
from bench_scoring import synthetic_task
from dtaidistance import dtw as dtai

from lfd_ros.core.dtw import band_radius, c_available, dtw_batch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--pairs', type=int, default=4)
    parser.add_argument('--band', type=float, default=0.1)
    args = parser.parse_args()
    demos = synthetic_task()
    pairs = list(itertools.combinations(range(len(demos)), 2))[:args.pairs]
    series = [np.ascontiguousarray(d.features.T) for d in demos]
    d = demos[0].n_features
    cells = 0
    for a, b in pairs:
        n, m = series[a].shape[1], series[b].shape[1]
        r = band_radius(n, m, args.band)
        cells += d * sum(min(m - 1, i + r + max(0, m - n)) - max(0, i - r - max(0, n - m)) + 1
                         for i in range(n))
    print(f'bench_dtw: {len(pairs)} pairs x {d} features, band {args.band}, '
          f'{cells / 1e6:.0f} M cells, load {os.getloadavg()[0]:.2f}')
    times: dict[str, float] = {}
    results = {}
    for name in ['c', 'numpy'] if c_available() else ['numpy']:
        t0 = time.perf_counter()
        results[name] = [dtw_batch(series[a], series[b], band=args.band, backend=name)
                         for a, b in pairs]
        times[name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = []
    for a, b in pairs:
        n, m = series[a].shape[1], series[b].shape[1]
        window = band_radius(n, m, args.band) + 1
        ref.append([dtai.warping_path_fast(series[a][f], series[b][f], include_distance=True,
                                           window=window) for f in range(d)])
    times['dtaidistance path'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for a, b in pairs:
        n, m = series[a].shape[1], series[b].shape[1]
        window = band_radius(n, m, args.band) + 1
        for f in range(d):
            dtai.distance_fast(series[a][f], series[b][f], window=window, use_pruning=False)
    times['dtaidistance distance only'] = time.perf_counter() - t0
    err = max(float(np.max(np.abs(res.distances - np.array([r[1] for r in rr]))))
              for name in results for res, rr in zip(results[name], ref, strict=False))
    base = times['dtaidistance path']
    for name, t in times.items():
        print(f'  {name:<28} {t:7.2f} s  {t / len(pairs) / d * 1e3:6.2f} ms/series pair  '
              f'{t / cells * 1e9:6.2f} ns/cell  ratio to dtaidistance path {t / base:5.2f}')
    print(f'  max |distance - dtaidistance| = {err:.2e}')


if __name__ == '__main__':
    main()
