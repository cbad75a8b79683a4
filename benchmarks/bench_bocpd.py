"""BOCPD / BOCPDMS speed, side by side with the PyPI package ``bayesian_changepoint_detection``.

1. Per-sample ``update`` of :class:`lfd_ros.core.bocpd.BOCPD` (independent Normal-Gamma model,
   d = 6 features, pruning on: threshold 1e-4, at most 200 hypotheses) on a piecewise signal
   (a change every 300-700 samples), timed one call at a time with ``time.perf_counter``:
   median and p99 at T = 1 000 (best of 3 runs: the machine is shared) and T = 100 000
   (flat in T).
2. The online BOCPD of ``bayesian_changepoint_detection`` (univariate StudentT model, constant
   hazard) against ours on the same univariate series of T = 5 000 samples, same hazard and
   prior (ours with pruning, and without for reference), with the agreement of the MAP run
   lengths; the reference and ours alternate twice, best times reported.
3. BOCPDMS with an AR(1), AR(2), AR(3) universe on a 675-sample piecewise AR series.

Run: ``python benchmarks/bench_bocpd.py`` (add ``--quick`` for T = 20 000 instead of 100 000).
"""

from __future__ import annotations

import sys
import time
from functools import partial

import numpy as np
from bayesian_changepoint_detection import online_changepoint_detection as bcd

from lfd_ros.core.bocpd import BOCPD, BOCPDMS

LAM = 250.0


def piecewise(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    out = np.empty((n, d))
    i = 0
    mean = np.zeros(d)
    while i < n:
        k = int(rng.integers(300, 700))
        out[i:i + k] = mean + rng.normal(0, 0.3, (min(k, n - i), d))
        mean = mean + rng.choice([-1.0, 1.0], d)
        i += k
    return out


def per_sample(n: int, d: int = 6, seed: int = 0) -> tuple[float, float, int]:
    x = piecewise(np.random.default_rng(seed), n, d)
    det = BOCPD(model='independent', lam=LAM, threshold=1e-4, max_hypotheses=200)
    times = np.empty(n)
    upd = det.update
    clock = time.perf_counter
    for i in range(n):
        t0 = clock()
        upd(x[i])
        times[i] = clock() - t0
    times *= 1e6
    return float(np.median(times)), float(np.percentile(times, 99)), det.n_hypotheses_


def _ours(x: np.ndarray, kw: dict[str, object]) -> tuple[float, np.ndarray, BOCPD]:
    params = {'mean0': 0.0, 'kappa0': 0.1, 'alpha0': 1.0, 'beta0': 0.1}
    det = BOCPD(model='normal', model_params=params, lam=LAM, **kw)  # type: ignore[arg-type]
    ours_map = np.empty(len(x), dtype=int)
    t0 = time.perf_counter()
    for i in range(len(x)):
        det.update(x[i:i + 1])
        ours_map[i] = det.map_run_length_
    return time.perf_counter() - t0, ours_map, det


def versus_reference(n: int = 5000, seed: int = 1, repeats: int = 2) -> None:
    x = piecewise(np.random.default_rng(seed), n, 1)[:, 0]
    prior = {'alpha': 1.0, 'beta': 0.1, 'kappa': 0.1, 'mu': 0.0}
    pruned = {'threshold': 1e-4, 'max_hypotheses': 200}
    t_ref, t_ours = [], []
    for _ in range(repeats):          # alternated, so that load bursts hit both alike
        t0 = time.perf_counter()
        r_mat, _ = bcd.online_changepoint_detection(
            x, partial(bcd.constant_hazard, LAM), bcd.StudentT(**prior))
        t_ref.append(time.perf_counter() - t0)
        t, ours_map, det = _ours(x, pruned)
        t_ours.append(t)
    ref_map = r_mat[:, 1:].argmax(axis=0)
    t_full, full_map, full = _ours(x, {'threshold': None, 'max_hypotheses': None})
    best_ref = min(t_ref)
    print(f'\n[2] online BOCPD, univariate, T = {n}, constant hazard 1/{LAM:.0f} '
          f'(best of {repeats} alternated runs)')
    print(f'  bayesian_changepoint_detection: {best_ref:8.3f} s  '
          f'({best_ref / n * 1e6:8.1f} us/sample)')
    for label, t, run_map, d in (('pruned', min(t_ours), ours_map, det),
                                 ('no pruning', t_full, full_map, full)):
        agree = float(np.mean(run_map == ref_map))
        print(f'  lfd_ros BOCPD ({label:10s}): {t:8.3f} s  ({t / n * 1e6:8.1f} us/sample)  '
              f'speed-up {best_ref / t:7.1f}x  MAP run length agrees on {agree:6.1%} of samples  '
              f'changepoints {d.predict()}')


def bocpdms(seed: int = 2) -> None:
    rng = np.random.default_rng(seed)
    x = [0.0, 0.0, 0.0]
    for phi in ([0.9], [-0.5, 0.4], [0.1, 0.0, 0.8]):
        for _ in range(225):
            x.append(sum(p * x[-1 - i] for i, p in enumerate(phi)) + rng.normal(0, 0.3))
    series = np.array(x[3:])
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        det = BOCPDMS().fit(series)
        times.append(time.perf_counter() - t0)
    print(f'\n[3] BOCPDMS, AR(1..3) universe, {len(series)} samples (true changes at 225, 450; '
          'models ar(1), ar(2), ar(3))')
    print(f'  fit: median {np.median(times):.3f} s, best {min(times):.3f} s over 3 runs '
          f'(target <= 2 s)')
    print(f'  segments: {[(s.start, s.end, s.model) for s in det.segments()]}')


def main() -> None:
    quick = '--quick' in sys.argv
    big = 20_000 if quick else 100_000
    print('[1] BOCPD per-sample update, d = 6, independent Normal-Gamma, pruning on '
          '(threshold 1e-4, <= 200 hypotheses)')
    for n, reps in ((1_000, 3), (big, 1)):
        med, p99, nh = min(per_sample(n) for _ in range(reps))
        print(f'  T = {n:7d}: median {med:6.1f} us   p99 {p99:6.1f} us   '
              f'(targets 50 / 200 us)   live hypotheses at the end: {nh}'
              + (f'   (best of {reps} runs)' if reps > 1 else ''))
    versus_reference()
    bocpdms()


if __name__ == '__main__':
    main()
