"""The live sensory filter: the offline filter's changepoints, final a fixed lag late."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.bocpd.errors import InputShapeError
from lfd_ros.core.bocpd.live_filter import OnlineSensoryFilter, sensory_feature_names
from lfd_ros.core.bocpd.segmentation import SegmenterConfig, segment_demonstration, sensory_events
from lfd_ros.sim.synthetic_demos import synthetic_stick_grasp


def test_live_filter_matches_the_offline_filter_and_never_takes_back() -> None:
    demo = synthetic_stick_grasp(np.random.default_rng(4), name='live')
    cfg = SegmenterConfig()
    names = [n for n in sensory_feature_names(['right']) if demo.has(n)]
    assert len(names) == 5
    offline = cfg.make_filter(demo.rate).filter([], sensory_events(demo), demo.n_samples)
    live = OnlineSensoryFilter(cfg, demo.rate, names, lag_s=1.5)
    x = demo.select(names).features
    final: list[tuple[int, int]] = []                       # (changepoint, when it was final)
    for i in range(demo.n_samples):
        final += [(c, i) for c in live.update(x[i])]
    final += [(c, demo.n_samples) for c in live.flush()]
    cps = [c for c, _ in final]
    assert cps == sorted(cps) and len(cps) >= 5
    assert all(i - c >= 150 for c, i in final if i < demo.n_samples)   # 1.5 s late, not less
    # the same changepoints as the offline filter, within a few samples
    assert len(cps) == len(offline), (cps, offline)
    assert max(abs(a - b) for a, b in zip(cps, offline, strict=False)) <= 3, (cps, offline)
    # and near the truth, like the offline segmentation of the same demonstration
    res = segment_demonstration(demo, config=cfg)
    assert res.f1 is not None and res.f1 >= 0.8


def test_live_filter_errors() -> None:
    cfg = SegmenterConfig()
    with pytest.raises(InputShapeError, match='lag_s'):
        OnlineSensoryFilter(cfg, 100.0, ['right_hand/grip_force'], lag_s=0.2)
    live = OnlineSensoryFilter(cfg, 100.0, ['right_hand/grip_force'])
    with pytest.raises(InputShapeError, match='expects 1'):
        live.update(np.zeros(2))
