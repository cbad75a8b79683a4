"""Segmentation quality on stick-grasp demonstrations against their ground-truth phases.

Data: the stick-grasp bags under ``bags/`` (read by :func:`lfd_ros.io.demos.load_task`) when
there are any; otherwise nine synthetic demonstrations (:mod:`lfd_ros.sim.synthetic_demos`,
seeds 0-8) in the same :class:`~lfd_ros.core.demo.Demonstration` model. The selected features
come from the feature scorer (:func:`lfd_ros.core.selection.score_and_select`, the paper's
T x best rule) run on the same demonstrations.

Metrics (TCPDBench definitions, :mod:`lfd_ros.core.metrics`): F1 with a 0.25 s margin and
covering, one annotator (the phase boundaries), averaged over demonstrations. In the same run:
raw versus preprocessed (position features differenced, all z-scored) features, all versus
selected features, BOCPD (one model) versus BOCPDMS, with and without the sensory filter (and
with only its gripper and contact events, or with motion events that only confirm), and the
live path of the segmenter node (online BOCPDMS and the live sensory filter, run in-process
sample by sample), and the offline baselines ruptures PELT and
BinSeg (l2 cost; penalty ``pen = 2 d log(n) s^2`` with ``s^2`` the median per-feature noise
variance; BinSeg also with the true number of changes, an oracle) on the same preprocessed
selected features (same differencing and z-scoring), with and without the same sensory filter.

Run: ``python benchmarks/bench_segmentation.py [BAG_FOLDER ...]`` (one table per folder).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import ruptures as rpt

from lfd_ros.core.bocpd.live_filter import OnlineSensoryFilter, sensory_feature_names
from lfd_ros.core.bocpd.segmentation import (
    OnlineSegmenter,
    SegmenterConfig,
    diff_mask,
    robust_noise,
    segment_demonstration,
    sensory_events,
)
from lfd_ros.core.demo import Demonstration
from lfd_ros.core.metrics import covering, f_measure
from lfd_ros.core.preprocess import difference, zscore
from lfd_ros.sim.synthetic_demos import synthetic_stick_grasp

MARGIN_S = 0.25
FALLBACK = ('right_hand/linear_velocity_x', 'right_hand/linear_velocity_y',
            'right_hand/linear_velocity_z', 'right_hand/gripper_opening',
            'right_hand/grip_force')


def load(folder: Path) -> tuple[list[Demonstration], str]:
    try:
        from lfd_ros.io.bags import find_bags
        from lfd_ros.io.demos import load_task
        if find_bags(folder):
            demos = [d for d in load_task(folder) if d.phases is not None]
            if demos:
                return demos, f'{len(demos)} bags from {folder}'
    except Exception as err:           # no bags yet, or unreadable: say so and go synthetic
        print(f'(bags unavailable: {err})')
    demos = [synthetic_stick_grasp(np.random.default_rng(s), name=f'synthetic_{s}')
             for s in range(9)]
    return demos, '9 synthetic demonstrations (no stick-grasp bags yet)'


def selected_features(demos: list[Demonstration]) -> tuple[tuple[str, ...], str]:
    try:
        from lfd_ros.core.selection import score_and_select
        sel = score_and_select(demos, method='threshold', both=False)
        return tuple(sel.selection.features), 'feature scorer (threshold T = 0.9)'
    except Exception as err:
        have = tuple(f for f in FALLBACK if demos[0].has(f))
        return have, f'fallback list (scorer failed: {err})'


def ruptures_cps(x: np.ndarray, method: str, n_true: int | None, rate: float) -> list[int]:
    min_size = max(2, int(0.1 * rate))
    if method == 'pelt':
        algo = rpt.Pelt(model='l2', min_size=min_size, jump=5).fit(x)
    else:
        algo = rpt.Binseg(model='l2', min_size=min_size, jump=5).fit(x)
    if n_true is not None:
        bk = algo.predict(n_bkps=n_true)
    else:
        s2 = float(np.median(robust_noise(x)))
        bk = algo.predict(pen=2.0 * x.shape[1] * np.log(len(x)) * max(s2, 1e-6))
    return [int(b) for b in bk[:-1]]


def evaluate(demos: list[Demonstration], run: Callable[[Demonstration], list[int]]
             ) -> tuple[float, float, float, float]:
    f1s, covs, times = [], [], []
    for d in demos:
        t0 = time.perf_counter()
        cps = run(d)
        times.append(time.perf_counter() - t0)
        truth = d.phase_boundaries()
        margin = int(round(MARGIN_S * d.rate))
        f1s.append(f_measure({'truth': truth}, cps, margin=margin))
        covs.append(covering({'truth': truth}, cps, d.n_samples))
    return float(np.mean(f1s)), float(np.min(f1s)), float(np.mean(covs)), float(np.mean(times))


def main() -> None:
    folders = [Path(a) for a in sys.argv[1:]] or [Path(__file__).resolve().parents[1] / 'bags']
    for i, folder in enumerate(folders):
        if i:
            print()
        run_folder(folder)


def run_folder(folder: Path) -> None:
    demos, source = load(folder)
    sel, how = selected_features(demos)
    n = [d.n_samples for d in demos]
    print(f'data: {source}; {len(demos[0].feature_names)} features; {min(n)}-{max(n)} samples '
          f'at {demos[0].rate:.0f} Hz; {len(demos[0].phase_boundaries())} phase boundaries each')
    print(f'selected features ({how}): {list(sel)}')
    print(f'metrics: F1 with a {MARGIN_S} s margin, covering; mean (and min F1) over demos\n')
    default = SegmenterConfig()
    rows: list[tuple[str, Callable[[Demonstration], list[int]]]] = []

    def ours(feats: tuple[str, ...] | None, cfg: SegmenterConfig) -> Callable[[Demonstration],
                                                                              list[int]]:
        return lambda d: segment_demonstration(d, features=feats, config=cfg).changepoints

    rows += [
        ('BOCPDMS AR(1..3), selected, preprocessed, sensory (default)', ours(sel, default)),
        ('BOCPDMS AR(1..3), selected, preprocessed, gripper/contact events only (no motion)',
         ours(sel, default.with_(motion=False, confirm=False, add_motion=False))),
        ('BOCPDMS AR(1..3), selected, preprocessed, sensory, motion events confirm only',
         ours(sel, default.with_(add_motion=False))),
        ('BOCPDMS AR(1..3), selected, raw, sensory', ours(sel, default.with_(preprocess='raw'))),
        ('BOCPDMS AR(1..3), all, preprocessed, sensory', ours(None, default)),
        ('BOCPDMS AR(1..3), all, raw, sensory', ours(None, default.with_(preprocess='raw'))),
        ('BOCPDMS AR(1..3), selected, z-score without differencing, sensory',
         ours(sel, default.with_(diff_positions=False))),
        ('BOCPDMS AR(1..3), selected, preprocessed, no sensory filter',
         ours(sel, default.with_(sensory=False))),
        ('BOCPD independent NG, selected, preprocessed, sensory',
         ours(sel, default.with_(detector='bocpd', model='independent'))),
    ]

    def baseline(method: str, oracle: bool, sensory: bool) -> Callable[[Demonstration], list[int]]:
        def run(d: Demonstration) -> list[int]:
            x = zscore(difference(d.select(sel).features,
                                  diff_mask(sel, default)))[0]
            n_true = len(d.phase_boundaries()) if oracle else None
            cps = ruptures_cps(x, method, n_true, d.rate)
            if sensory:
                cps = default.make_filter(d.rate).filter(cps, sensory_events(d), d.n_samples)
            return cps
        return run

    def live(d: Demonstration) -> list[int]:
        # the segmenter node's live path, in-process: online BOCPDMS on the selected features,
        # the live sensory filter on the gripper, force and hand-velocity samples (1.5 s lag)
        online = OnlineSegmenter(default, rate=d.rate, n_features=len(sel), feature_names=sel)
        names = [n for n in sensory_feature_names(['right', 'left']) if d.has(n)]
        filt = OnlineSensoryFilter(default, d.rate, names)
        x, s = d.select(sel).features, d.select(names).features
        out: list[int] = []
        for i in range(d.n_samples):
            out += filt.update(s[i], [det.index for det, _ in online.update(x[i])])
        return out + filt.flush()

    rows.append(('live: online BOCPDMS + live sensory filter (1.5 s lag), selected', live))
    for method in ('pelt', 'binseg'):
        for sensory in (False, True):
            tag = 'sensory' if sensory else 'no sensory filter'
            rows.append((f'ruptures {method.upper()} l2 (BIC pen), selected, preprocessed, {tag}',
                         baseline(method, False, sensory)))
    rows.append(('ruptures BINSEG l2 (oracle n_bkps), selected, preprocessed, no sensory',
                 baseline('binseg', True, False)))
    print(f'{"method":78s} {"F1":>6s} {"minF1":>6s} {"cover":>6s} {"s/demo":>7s}')
    for label, run in rows:
        f1, f1min, cov, t = evaluate(demos, run)
        print(f'{label:78s} {f1:6.3f} {f1min:6.3f} {cov:6.3f} {t:7.3f}')
    print('\ntargets (default row): F1 >= 0.9, covering >= 0.85')


if __name__ == '__main__':
    main()
