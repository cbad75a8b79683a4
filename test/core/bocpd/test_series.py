"""Plain-series segmentation defaults (``lfd segment --series``): the faults of issue 17."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.series import (
    SeriesConfig,
    hampel,
    merge_short,
    segment_series,
    standardize,
)
from lfd_ros.core.bocpd.synthetic_series import FAMILIES, synthetic_series


def near(cps: list[int], truth: list[int], tol: int = 5) -> bool:
    return len(cps) == len(truth) and all(abs(a - b) <= tol
                                          for a, b in zip(cps, truth, strict=True))


@pytest.mark.parametrize('seed', range(4))
def test_short_series_with_one_clear_change(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(15, 40))
    k = int(rng.integers(5, n - 5))
    x = np.r_[rng.normal(0, 1, k), rng.normal(6, 1, n - k)]
    assert near(segment_series(x).changepoints, [k], tol=2)


@pytest.mark.parametrize('seed', range(3))
def test_long_noisy_stationary_series_has_no_changepoint(seed: int) -> None:
    rng = np.random.default_rng(10 + seed)
    x = rng.standard_t(5, 3000) * 2.0 + 10.0
    cps = segment_series(x).changepoints
    assert len(cps) <= 1, cps


def test_no_burn_in_changepoints_in_the_first_samples() -> None:
    early = 0
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        x, _ = synthetic_series('none', rng, int(rng.integers(30, 300)))
        early += sum(1 for c in segment_series(x).changepoints if c < 5)
    assert early == 0


def test_isolated_outliers_are_not_changepoints() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(0, 1, 800)
    x[400:] += 5.0
    x[[100, 250, 251, 600, 700]] += np.array([12, -15, -14, 13, 11])
    assert near(segment_series(x).changepoints, [400], tol=2)


def test_change_of_slope_is_found_and_a_steady_trend_is_one_segment() -> None:
    rng = np.random.default_rng(5)
    t = np.arange(120, dtype=float)
    steady = 2.0 * t + rng.normal(0, 1.0, 120)
    assert segment_series(steady).changepoints == []
    bent = np.where(t < 70, 2.0 * t, 140.0 - 1.5 * (t - 70)) + rng.normal(0, 1.0, 120)
    assert near(segment_series(bent).changepoints, [70], tol=4)


def test_multivariate_change_in_some_features() -> None:
    rng = np.random.default_rng(8)
    x = rng.normal(0, 1, (400, 4))
    x[150:, 1] += 4.0
    x[280:, 3] -= 4.0
    assert near(segment_series(x).changepoints, [150, 280], tol=3)


def test_synthetic_families_beat_no_changepoint() -> None:
    from lfd_ros.core.metrics import f_measure
    ours, zero = [], []
    for i, fam in enumerate(FAMILIES):
        for seed in range(2):
            rng = np.random.default_rng(700 + 10 * i + seed)
            x, cps = synthetic_series(fam, rng, int(rng.integers(150, 400)))
            ours.append(f_measure({'t': cps}, segment_series(x).changepoints))
            zero.append(f_measure({'t': cps}, []))
    assert np.mean(ours) > np.mean(zero) + 0.2


def test_merge_short_and_hampel() -> None:
    z = np.r_[np.zeros(10), [9.0], np.zeros(10), np.ones(10) * 5][:, None]
    assert merge_short([10, 11, 21], z, 3) == [21]          # an excursion: both go
    step = np.r_[np.zeros(10), [2.5], np.ones(10) * 5][:, None]
    assert merge_short([10, 11], step, 3) == [11]           # a transition: one stays
    assert merge_short([2, 21], z, 3) == [21]              # burn-in: first segment too short
    assert merge_short([21, 30], z, 3) == [21]             # last segment too short
    assert merge_short([10, 11, 21], z, 1) == [10, 11, 21]
    rng = np.random.default_rng(0)
    y = rng.normal(0, 1, (200, 1))
    y[50] += 20
    y[120:] += 8                                            # a level change is kept
    h = hampel(y, 5.0)
    assert abs(h[50, 0]) < 4 and np.allclose(h[125:], y[125:])
    assert np.array_equal(hampel(y, 0.0), y)


def test_missing_values_and_shapes() -> None:
    rng = np.random.default_rng(1)
    x = np.r_[rng.normal(0, 1, 60), rng.normal(5, 1, 60)]
    x[[10, 70]] = np.nan
    res = segment_series(x)
    assert res.n_skipped == 2 and near(res.changepoints, [60], tol=2)
    assert segment_series(np.array([1.0, 2.0])).changepoints == []
    assert np.allclose(np.nanmedian(standardize(x[:, None])), 0.0)
    with pytest.raises(InputShapeError, match='non-empty'):
        segment_series(np.zeros((0, 2)))
    for bad in ({'ar_orders': ()}, {'expected_changes': 0.0}, {'lam': 0.5}, {'a0': 0.0},
                {'min_segment': -1}, {'prior_precision': -1.0}):
        with pytest.raises(HyperparameterError):
            SeriesConfig(**bad)
    assert SeriesConfig().hazard_lam(300) == pytest.approx(100.0)
    assert SeriesConfig(lam=42.0).hazard_lam(300) == 42.0


def test_a_cumulative_counter_is_segmented_by_its_rate() -> None:
    """An odometer-like feature beside a rate: the counter's slope changes are the changes."""
    from lfd_ros.core.bocpd.series import difference_counters
    rng = np.random.default_rng(2)
    rate = np.r_[np.full(80, 3.0), np.full(60, 8.0), np.full(80, 3.0)] + rng.normal(0, 0.3, 220)
    x = np.c_[rate, np.cumsum(np.abs(rate))]
    d = difference_counters(x, 0.98)
    assert np.allclose(d[1:, 1], np.diff(x[:, 1])) and np.array_equal(d[:, 0], x[:, 0])
    assert np.array_equal(difference_counters(x, 1.5), x)
    assert near(segment_series(x).changepoints, [80, 140], tol=3)
