"""The fused recursion (one set of arrays for a mean / AR(1) / trend universe) against the
per-model reference recursion: the same posterior, evidence, MAP path and detections."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.bocpd import BOCPDMS
from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.fused import FusedRegressionRecursion, fusable
from lfd_ros.core.bocpd.hazards import ConstantHazard
from lfd_ros.core.bocpd.models import BayesianVAR, IndependentNormalGamma, LinearTrend
from lfd_ros.core.bocpd.synthetic_series import synthetic_series


def universe(b0: float | np.ndarray = 0.1, lam: float = 100.0) -> list:
    return [BayesianVAR(lags=0, b0=b0), BayesianVAR(lags=1, b0=b0, prior_precision=2.0),
            LinearTrend(time_scale=lam, level_precision=0.5, slope_precision=3.0, b0=b0,
                        a0=2.0)]


def both(x: np.ndarray, **kw: object) -> tuple[BOCPDMS, BOCPDMS]:
    models = kw.pop('models', None) or universe()
    out = []
    for fused in (False, True):
        det = BOCPDMS(models=models, fused=fused, **kw)  # type: ignore[arg-type]
        out.append(det.fit(x))
    return out[0], out[1]


def assert_same(ref: BOCPDMS, fus: BOCPDMS) -> None:
    assert type(fus._rec) is FusedRegressionRecursion
    assert type(ref._rec) is not FusedRegressionRecursion
    assert fus.segments() == ref.segments()
    assert fus.online_changepoints() == ref.online_changepoints()
    assert fus.log_evidence_ == pytest.approx(ref.log_evidence_, rel=1e-9, abs=1e-6)
    assert fus.n_hypotheses_ == ref.n_hypotheses_
    rl_r, p_r = ref.run_length_posterior()
    rl_f, p_f = fus.run_length_posterior()
    np.testing.assert_array_equal(rl_f, rl_r)
    np.testing.assert_allclose(p_f, p_r, rtol=1e-6, atol=1e-12)
    post_r, post_f = ref.model_posterior(), fus.model_posterior()
    assert post_f.keys() == post_r.keys()
    for name in post_r:
        assert post_f[name] == pytest.approx(post_r[name], rel=1e-6, abs=1e-12)


@pytest.mark.parametrize(('family', 'd', 'seed'), [
    ('mean', 1, 0), ('trend', 1, 1), ('ar', 1, 2), ('variance', 1, 3), ('multi', 3, 4),
    ('multi', 6, 5), ('multi', 10, 6)])   # d = 10: sums of logarithms, not products
def test_fused_equals_reference_with_pruning(family: str, d: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, truth = synthetic_series(family, rng, 700, d=d)
    ref, fus = both(x, lam=150.0, threshold=1e-4, max_hypotheses=60, grace=10)
    assert_same(ref, fus)
    assert fus.n_hypotheses_ > 3 and len(truth) >= 1


def test_fused_equals_reference_without_pruning_past_the_count_tables() -> None:
    """1300 samples and no pruning: every run since the start stays, counts pass the first
    1024-entry tables (regrown) and the arrays grow."""
    rng = np.random.default_rng(6)
    x = np.r_[rng.normal(0, 1, 650), rng.normal(3, 1, 650)][:, None]
    ref, fus = both(x, lam=500.0, threshold=None, max_hypotheses=None)
    assert fus.n_hypotheses_ == 3 * 1300
    assert_same(ref, fus)


def test_fused_equals_reference_when_the_products_overflow() -> None:
    """Features 1e30 times the prior scale: the products over 6 features overflow and the
    fused recursion falls back to sums of logarithms."""
    rng = np.random.default_rng(7)
    x = np.r_[rng.normal(0, 1, (200, 6)), rng.normal(4, 1, (200, 6))] * 1e30
    with np.errstate(over='ignore'):
        assert np.isinf(np.prod(np.square(x[:3]), axis=1)).all()
    models = [BayesianVAR(lags=0), LinearTrend(time_scale=100.0)]   # regressors not from x
    ref, fus = both(x, models=models, lam=100.0, threshold=1e-4, max_hypotheses=100)
    assert np.isfinite(ref.log_evidence_) and np.isfinite(fus.log_evidence_)
    assert_same(ref, fus)


def test_fused_with_max_run_length_and_skipped_samples() -> None:
    rng = np.random.default_rng(8)
    x, _ = synthetic_series('mean', rng, 500, d=2)
    x[[10, 11, 200]] = np.nan
    ref, fus = both(x, lam=100.0, max_run_length=80, threshold=1e-5)
    assert fus.n_skipped_ == 3
    assert_same(ref, fus)


def test_fusable_universes() -> None:
    assert fusable(universe())
    assert not fusable([])
    assert not fusable([BayesianVAR(lags=2)])
    assert not fusable([BayesianVAR(lags=1, cross_lags=True)])
    assert not fusable([BayesianVAR(lags=1, intercept=False)])
    assert not fusable([BayesianVAR(lags=0), IndependentNormalGamma()])
    rng = np.random.default_rng(9)
    x, _ = synthetic_series('mean', rng, 100)
    det = BOCPDMS(models=[BayesianVAR(lags=0), BayesianVAR(lags=2)]).fit(x)
    assert type(det._rec) is not FusedRegressionRecursion
    with pytest.raises(HyperparameterError, match='constant-mean, AR\\(1\\)'):
        FusedRegressionRecursion([BayesianVAR(lags=2)], ['ar(2)'], np.zeros(1),
                                 ConstantHazard(50.0), n_features=1, threshold=None,
                                 max_run_length=None, max_hypotheses=None, min_delay=5)
