"""BOCPDMS: model selection per segment on piecewise AR signals."""

from __future__ import annotations

import numpy as np
import pytest
from bocpd_signals import close, piecewise_ar, piecewise_mean

from lfd_ros.core.bocpd import BOCPD, BOCPDMS
from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.models import BayesianVAR, IndependentNormalGamma


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_ar_orders_recovered_per_segment(seed: int) -> None:
    x, truth = piecewise_ar(np.random.default_rng(seed), [225, 225, 225],
                            [[0.9], [-0.5, 0.4], [0.1, 0.0, 0.8]])
    det = BOCPDMS().fit(x)
    assert close(det.predict(), truth, tol=8)
    assert [s.model for s in det.segments()] == ['ar(1)', 'ar(2)', 'ar(3)']
    post = det.model_posterior()
    assert set(post) == {'ar(1)', 'ar(2)', 'ar(3)'}
    assert sum(post.values()) == pytest.approx(1.0, abs=1e-3)
    assert max(post, key=post.get) == 'ar(3)'


def test_single_model_universe_equals_bocpd() -> None:
    x, _ = piecewise_ar(np.random.default_rng(3), [200, 200], [[0.8], [-0.5]])
    a = BOCPDMS(models=[BayesianVAR(lags=1)]).fit(x)
    b = BOCPD(model='bvar', model_params={'lags': 1}, max_hypotheses=300).fit(x)
    assert a.predict() == b.predict()
    assert a.log_evidence_ == pytest.approx(b.log_evidence_)


def test_mixed_universe_picks_the_mean_model_for_iid_segments() -> None:
    rng = np.random.default_rng(4)
    ar_part, _ = piecewise_ar(rng, [300], [[0.95]], sd=0.2)
    iid, _ = piecewise_mean(rng, 1, [300], sd=0.3)
    x = np.vstack([ar_part, iid + 3.0])
    det = BOCPDMS(models=[IndependentNormalGamma(), BayesianVAR(lags=1)]).fit(x)
    segs = det.segments()
    assert close(det.predict(), [300], tol=8)
    assert [s.model for s in segs] == ['ar(1)', 'independent']


def test_empirical_bayes_and_prior_validation() -> None:
    x, truth = piecewise_ar(np.random.default_rng(5), [225, 225], [[0.9], [-0.6]], sd=5.0)
    det = BOCPDMS(empirical_bayes=True, n_init=30).fit(x)
    assert close(det.predict(), truth, tol=10)
    with pytest.raises(HyperparameterError, match='3 positive weights'):
        BOCPDMS(model_prior=[1.0, 0.0, 1.0])
    with pytest.raises(HyperparameterError, match='empty'):
        BOCPDMS(models=[])
    with pytest.raises(ValueError, match='valid'):
        BOCPDMS(models=['ar7'])
