"""BOCPD: known changepoints of seeded piecewise signals, pruning, exact MAP, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bocpd_signals import close, piecewise_ar, piecewise_mean, piecewise_variance

from lfd_ros.core.bocpd import BOCPD, make_model
from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError

CASES = {
    'normal-mean': ('normal', {}, lambda r: piecewise_mean(r, 1, [150, 120, 180])),
    'independent-mean': ('independent', {}, lambda r: piecewise_mean(r, 4, [150, 120, 180])),
    'independent-variance': ('independent', {},
                             lambda r: piecewise_variance(r, 3, [200, 200, 200], [0.2, 1.0, 0.3])),
    'niw-mean': ('niw', {}, lambda r: piecewise_mean(r, 3, [150, 120, 180])),
    'niw-variance': ('niw', {}, lambda r: piecewise_variance(r, 3, [200, 200, 200],
                                                          [0.2, 1.0, 0.3])),
    'bvar-ar': ('bvar', {'lags': 2}, lambda r: piecewise_ar(
        r, [250, 250, 250], [[0.9, 0.0], [-0.6, 0.3], [0.2, 0.7]])),
    'bvar-mean': ('bvar', {'lags': 0}, lambda r: piecewise_mean(r, 2, [150, 120, 180])),
}


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('seed', [0, 1])
def test_known_changepoints(case: str, seed: int) -> None:
    name, params, make = CASES[case]
    x, truth = make(np.random.default_rng(seed))
    det = BOCPD(model=name, model_params=params).fit(x)
    assert close(det.predict(), truth, tol=8), (det.predict(), truth)
    online = det.online_changepoints()
    for cp in truth:                         # each true change detected online, causally
        hits = [d for d in det.detections_ if abs(d.index - cp) <= 8]
        assert hits, (online, truth)
        assert all(d.delay >= det.min_delay and d.detected_at == d.index + d.delay for d in hits)


@pytest.mark.parametrize('case', sorted(CASES))
def test_pruning_keeps_map_segmentation(case: str) -> None:
    name, params, make = CASES[case]
    x, _ = make(np.random.default_rng(5))
    full = BOCPD(model=name, model_params=params, threshold=None, max_hypotheses=None).fit(x)
    pruned = BOCPD(model=name, model_params=params, threshold=1e-4, max_hypotheses=200).fit(x)
    assert pruned.predict() == full.predict()
    assert full.n_hypotheses_ == len(x)
    assert pruned.n_hypotheses_ <= 200 + 8 and pruned.n_hypotheses_ < len(x) // 2
    assert pruned.log_evidence_ == pytest.approx(full.log_evidence_, abs=0.1)


def _exact_map(x: np.ndarray, name: str, lam: float) -> list[int]:
    """O(T^2) optimal partitioning with the same path probability (slow obvious reference)."""
    n = len(x)
    log_h, log_1mh = -math.log(lam), math.log1p(-1 / lam)

    def seg(s: int, e: int) -> float:
        m = make_model(name)
        m.initialize(x.shape[1], 2)
        tot = 0.0
        for xi in x[s:e]:
            tot += float(m.log_predictive(xi, 1)[0])
            m.update(xi, 1)
        return tot + (e - s - 1) * log_1mh + (log_h if s > 0 else 0.0)

    best = [0.0] + [-math.inf] * n
    arg = [0] * (n + 1)
    for e in range(1, n + 1):
        for s in range(e):
            v = best[s] + seg(s, e)
            if v > best[e]:
                best[e], arg[e] = v, s
    cps, e = [], n
    while e > 0:
        cps.append(arg[e])
        e = arg[e]
    return sorted(c for c in cps if c > 0)


@pytest.mark.parametrize('name', ['normal', 'niw'])
def test_viterbi_equals_exact_map(name: str) -> None:
    rng = np.random.default_rng(7)
    d = 1 if name == 'normal' else 2
    x, _ = piecewise_mean(rng, d, [20, 15, 25], sd=0.5, jump=1.0)
    det = BOCPD(model=name, lam=20.0, threshold=None, max_hypotheses=None).fit(x)
    assert det.predict() == _exact_map(x, name, 20.0)


def test_nonfinite_samples_skipped_and_counted() -> None:
    x, truth = piecewise_mean(np.random.default_rng(3), 2, [100, 100])
    ref = BOCPD().fit(x).predict()
    bad = x.copy()
    bad[[10, 50, 150]] = np.nan
    bad[120, 1] = np.inf
    clean_idx = [i for i in range(len(x)) if i not in (10, 50, 120, 150)]
    det = BOCPD().fit(bad)
    assert det.n_skipped_ == 4 and det.n_samples_ == len(x)
    # the same detector on the finite rows only, mapped back to stream indices
    sub = BOCPD().fit(x[clean_idx]).predict()
    assert det.predict() == [clean_idx[c] for c in sub]
    assert close(det.predict(), ref, tol=2)


def test_bad_inputs() -> None:
    det = BOCPD()
    det.update([0.0, 1.0, 2.0])
    with pytest.raises(InputShapeError, match='2 features, the stream has 3'):
        det.update([0.0, 1.0])
    with pytest.raises(InputShapeError, match='empty'):
        BOCPD().fit(np.zeros((0, 3)))
    with pytest.raises(InputShapeError, match='n_samples, n_features'):
        BOCPD().fit(np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="valid: \\['bvar'"):
        BOCPD(model='gp')
    with pytest.raises(ValueError, match="valid: \\['constant'\\]"):
        BOCPD(hazard='logistic')
    with pytest.raises(HyperparameterError, match='lam'):
        BOCPD(lam=0.5)
    with pytest.raises(HyperparameterError, match='threshold'):
        BOCPD(threshold=2.0).fit(np.zeros((3, 1)))
    with pytest.raises(InputShapeError, match='no finite sample'):
        BOCPD().fit(np.full((4, 2), np.nan)).predict()


def test_empirical_bayes_on_unscaled_signal() -> None:
    """Data far from the default prior's scale: the empirical-Bayes prior still segments it."""
    x, truth = piecewise_mean(np.random.default_rng(4), 2, [150, 150], sd=30.0, jump=150.0)
    x += 1000.0
    det = BOCPD(empirical_bayes=True, n_init=30).fit(x)
    assert close(det.predict(), truth, tol=5)


def test_run_length_posterior_is_a_distribution() -> None:
    x, _ = piecewise_mean(np.random.default_rng(6), 2, [80, 40])
    det = BOCPD().fit(x)
    rl, pr = det.run_length_posterior()
    assert pr.sum() == pytest.approx(1.0, abs=1e-3)
    assert abs(rl[pr.argmax()] - 40) <= 3
    assert det.map_run_length_ == rl[pr.argmax()]
