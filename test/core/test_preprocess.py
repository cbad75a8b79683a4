"""Preprocessing: z-score, running normalization (against a batch reference), differencing."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.errors import SegmentationError
from lfd_ros.core.preprocess import Preprocessor, RunningNormalizer, difference, zscore


def test_zscore_and_constant_columns() -> None:
    x = np.c_[np.random.default_rng(0).normal(5, 2, 100), np.full(100, 3.0)]
    z, mean, std = zscore(x)
    assert np.allclose(z[:, 0].mean(), 0) and np.allclose(z[:, 0].std(), 1)
    assert np.allclose(z[:, 1], 0) and std[1] == 1.0 and mean[1] == 3.0


def test_running_normalizer_matches_batch_statistics() -> None:
    x = np.random.default_rng(1).normal(2, 3, (50, 2))
    run = RunningNormalizer(warmup=1)
    out = np.array([run.update(r) for r in x])
    for t in (5, 20, 49):
        ref = (x[t] - x[:t + 1].mean(0)) / x[:t + 1].std(0, ddof=1)
        assert np.allclose(out[t], ref)


def test_difference_and_preprocessor_modes() -> None:
    both = np.c_[np.arange(5.0), np.arange(5.0)]
    assert np.array_equal(difference(both, np.array([True, False]))[:, 1], both[:, 1])
    x = np.arange(10.0)[:, None] ** 2
    d = difference(x)
    assert d[0, 0] == 0 and d[3, 0] == 9 - 4
    assert np.array_equal(Preprocessor(mode='raw').transform(x), x)
    online = Preprocessor(mode='raw', diff=True)
    assert np.allclose([online.update(r)[0] for r in x], d[:, 0])
    with pytest.raises(ValueError, match='valid'):
        Preprocessor(mode='minmax')
    with pytest.raises(SegmentationError, match='features'):
        r = RunningNormalizer()
        r.update(np.zeros(2))
        r.update(np.zeros(3))
