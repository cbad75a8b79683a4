r"""Segmenting a plain series (``lfd segment --series``): defaults for signals of any length.

A demonstration has a known rate and phases of about a second, so its hazard is set in seconds
(:class:`~lfd_ros.core.bocpd.segmentation.SegmenterConfig`). A plain series has neither: it may
be 15 yearly values or 5 000 sensor samples. :func:`segment_series` therefore sets every prior
from the series itself:

* **hazard scaled with the length**: the prior expects ``expected_changes`` changepoints in the
  whole series whatever its length, :math:`\lambda = \max(T / (k + 1), \lambda_{\min})`
  (a long noisy series no longer gets a changepoint every 150 samples, a short one with one
  clear change is no longer ruled out by a hazard longer than itself);
* **noise prior from the series**: each feature is standardized, and the prior noise variance
  of the models is a robust estimate of the one-step noise, the squared normalized median
  absolute deviation of the first differences, :math:`\hat\sigma^2 = (1.4826\,
  \mathrm{MAD}(\Delta x)/\sqrt 2)^2`, floored at ``noise_floor`` of the standardized variance
  (so a smooth trend does not make every small wiggle a change), with ``a0`` pseudo-observations
  (:math:`b_0 = a_0 \hat\sigma^2`): the predictive is a Student-t with :math:`2 a_0` degrees of
  freedom, robust to outliers;
* **counters differenced**: a feature that moves in one direction in at least 98% of its steps
  (a cumulative total) is replaced by its increments, whose changes are the regime changes;
* **model universe**: BOCPDMS over a constant mean, AR(1) (BVAR-NIG, each feature its own
  regression) and a linear trend (:class:`~lfd_ros.core.bocpd.models.trend.LinearTrend`: level
  and slope per segment), so a steady trend or a random walk is one regime and a change of
  level or slope is a changepoint; the coefficient priors are unit-information ones
  (:math:`N(0, 1)` in standardized units whatever the noise level);
* **isolated outliers** (one or two samples far from their 5-sample running median, Hampel's
  identifier, :func:`hampel`) are replaced by that median before the detector sees them;
* **burn-in and minimum segment**: the MAP segmentation (Fearnhead & Liu's Viterbi recursion)
  is then cleaned of segments shorter than ``min_segment`` samples (the first samples, before
  the models have data, make spurious ones; so does an excursion): the shortest first, the
  first and last segments merge inward, an interior one whose neighbours do not differ is an
  excursion and both its changepoints go, otherwise it merges into the closer neighbour
  (:func:`merge_short`).

References
----------
.. [1] R. P. Adams and D. J. C. MacKay, "Bayesian online changepoint detection", 2007.
.. [2] J. Knoblauch and T. Damoulas, "Spatio-temporal Bayesian on-line changepoint detection
   with model selection", ICML 2018.
.. [3] P. Fearnhead and Z. Liu, "On-line inference for multiple changepoint problems", 2007.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lfd_ros.core.bocpd.bocpdms import BOCPDMS
from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.models import BayesianVAR, LinearTrend, ObservationModel


@dataclass(frozen=True)
class SeriesConfig:
    """Defaults of :func:`segment_series` (see the module docstring).

    Attributes:
        ar_orders: the BOCPDMS universe (0: constant mean).
        trend: add the piecewise linear trend model (:class:`LinearTrend`, time in units of
            the expected segment length).
        trend_precision: prior precision of its level and slope.
        expected_changes: prior expected number of changepoints in the whole series.
        min_lam: smallest expected segment length (samples).
        lam: a fixed expected segment length instead (samples; None: from the length).
        a0: prior pseudo-observations of each noise variance.
        noise_floor: floor of the prior noise variance, as a fraction of the (standardized)
            variance of the feature.
        prior_precision: prior precision of the regression coefficients.
        min_segment: shortest segment kept (samples); 0 or 1 keeps everything.
        outlier_k: Hampel identifier threshold (robust standard deviations of the residual
            from the 5-sample running median; 0: off).
        counter_fraction: a feature that moves in one direction in at least this fraction of
            its steps is a counter (a cumulative total, an odometer): its rate, the first
            difference, is segmented instead (> 1: never).
        max_hypotheses, threshold, grace: pruning of the run-length distribution: at most
            ``max_hypotheses`` hypotheses (all models), and those older than ``grace``
            samples whose posterior probability is below ``threshold`` go (1e-4 after 10
            samples: about 70 hypotheses instead of 130 with 1e-6 after 30, the same
            segmentations on the TCPD subset and the synthetic families, ``bench_tcpd.py``).
        fused: all hypotheses of the universe in one set of arrays
            (:mod:`~lfd_ros.core.bocpd.fused`); False: the per-model reference recursion.
    """

    ar_orders: tuple[int, ...] = (0, 1)
    trend: bool = True
    trend_precision: float | None = None
    expected_changes: float = 2.0
    min_lam: float = 5.0
    lam: float | None = None
    a0: float = 1.0
    noise_floor: float = 0.03
    prior_precision: float | None = None
    min_segment: int = 3
    outlier_k: float = 5.0
    counter_fraction: float = 0.98
    max_hypotheses: int | None = 200
    threshold: float | None = 1e-4
    grace: int = 10
    fused: bool = True

    def __post_init__(self) -> None:
        if not self.ar_orders or any(p < 0 for p in self.ar_orders):
            msg = f'ar_orders must be non-empty orders >= 0, got {self.ar_orders}'
            raise HyperparameterError(msg)
        if self.expected_changes <= 0 or self.min_lam <= 1:
            msg = (f'expected_changes must be > 0 and min_lam > 1, got '
                   f'{self.expected_changes}, {self.min_lam}')
            raise HyperparameterError(msg)
        if self.lam is not None and self.lam <= 1:
            msg = f'lam (expected segment length in samples) must be > 1, got {self.lam}'
            raise HyperparameterError(msg)
        precisions = [p for p in (self.prior_precision, self.trend_precision) if p is not None]
        if self.a0 <= 0 or self.noise_floor < 0 or any(p <= 0 for p in precisions):
            msg = (f'a0 and prior_precision must be > 0 and noise_floor >= 0, got {self.a0}, '
                   f'{self.prior_precision}, {self.noise_floor}')
            raise HyperparameterError(msg)
        if self.grace < 0:
            msg = f'grace must be >= 0 samples, got {self.grace}'
            raise HyperparameterError(msg)
        if self.min_segment < 0:
            msg = f'min_segment must be >= 0, got {self.min_segment}'
            raise HyperparameterError(msg)

    def with_(self, **changes: Any) -> SeriesConfig:
        return replace(self, **changes)

    def hazard_lam(self, n: int) -> float:
        """Expected segment length for a series of ``n`` samples."""
        if self.lam is not None:
            return float(self.lam)
        return max(n / (self.expected_changes + 1.0), self.min_lam)


@dataclass(frozen=True)
class SeriesResult:
    """Changepoints (first sample of each new segment), the raw MAP ones, and bookkeeping."""

    changepoints: list[int]
    map_changepoints: list[int]
    n_samples: int
    n_skipped: int
    lam: float


def standardize(x: np.ndarray) -> np.ndarray:
    """Each feature centred on its median and divided by its standard deviation (NaN-aware)."""
    with np.errstate(all='ignore'):
        med = np.nanmedian(x, axis=0)
        sd = np.nanstd(x, axis=0)
    med = np.nan_to_num(med)
    sd = np.where(np.isfinite(sd) & (sd > 1e-12), sd, 1.0)
    result: np.ndarray = (x - med) / sd
    return result


def noise_variance(z: np.ndarray) -> np.ndarray:
    r"""Per-feature one-step noise variance, :math:`(1.4826\,\mathrm{MAD}(\Delta z))^2 / 2`."""
    d = np.diff(z, axis=0)
    d = d[np.isfinite(d).all(axis=1)] if d.size else d
    if len(d) < 2:
        return np.ones(z.shape[1])
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    result: np.ndarray = (1.4826 * mad) ** 2 / 2.0
    return result


def hampel(z: np.ndarray, k: float, half: int = 2) -> np.ndarray:
    r"""Isolated outliers replaced by the running median (Hampel identifier, window
    ``2 half + 1``).

    A sample is an outlier when it is more than ``k`` robust standard deviations
    (:math:`1.4826\,\mathrm{MAD}` of all residuals) from the median of its window; a run of at
    most ``half`` such samples is a spike, a longer one a level change (the running median
    follows it, so it is not flagged).
    """
    n = len(z)
    if k <= 0 or n < 4 * half + 2:
        return z
    pad = np.pad(z, ((half, half), (0, 0)), mode='edge')
    win = np.stack([pad[i:i + n] for i in range(2 * half + 1)])
    with np.errstate(all='ignore'):
        med = np.nanmedian(win, axis=0)
        r = z - med
        scale = 1.4826 * np.nanmedian(np.abs(r - np.nanmedian(r, axis=0)), axis=0)
    scale = np.where(np.isfinite(scale) & (scale > 0), scale, np.inf)
    out = np.abs(r) > k * scale
    return np.where(out, med, z)


def difference_counters(x: np.ndarray, fraction: float) -> np.ndarray:
    """Features that move in one direction in at least ``fraction`` of their steps
    (counters, cumulative totals) replaced by their first differences (their rate), the first
    sample repeating the second."""
    if fraction > 1 or len(x) < 4:
        return x
    out = x.copy()
    d = np.diff(x, axis=0)
    for j in range(x.shape[1]):
        dj = d[np.isfinite(d[:, j]), j]
        if len(dj) < 3:
            continue
        up, down = np.mean(dj > 0), np.mean(dj < 0)
        if max(up, down) >= fraction:
            out[1:, j] = d[:, j]
            out[0, j] = d[0, j]
    return out


def merge_short(cps: list[int], z: np.ndarray, min_segment: int, *,
                same_t: float = 4.0) -> list[int]:
    """Remove changepoints that leave a segment shorter than ``min_segment`` samples.

    The shortest offending segment goes first. The first and last segments merge inward. An
    interior one is an excursion when its two neighbours do not differ (Welch's statistic of
    their means below ``same_t`` in every feature): both its changepoints go. Otherwise it is a
    transition between two regimes and merges into the neighbour whose mean is closer.
    """
    n = len(z)
    cps = sorted(c for c in set(cps) if 0 < c < n)
    if min_segment <= 1:
        return cps
    while cps:
        bounds = [0, *cps, n]
        lens = np.diff(bounds)
        k = int(np.argmin(lens))
        if lens[k] >= min_segment:
            break
        if k == 0:
            cps.pop(0)
            continue
        if k == len(lens) - 1:
            cps.pop()
            continue
        seg = [z[bounds[i]:bounds[i + 1]] for i in (k - 1, k, k + 1)]
        with np.errstate(all='ignore'):
            left, mid, right = (np.nanmean(s, axis=0) for s in seg)
            se = np.sqrt(np.nanvar(seg[0], axis=0) / len(seg[0])
                         + np.nanvar(seg[2], axis=0) / len(seg[2]))
            t = np.abs(left - right) / np.maximum(se, 1e-12)
        if bool(np.all(np.nan_to_num(t) < same_t)):
            del cps[k - 1:k + 1]
            continue
        dl = float(np.nansum((mid - left) ** 2))
        dr = float(np.nansum((mid - right) ** 2))
        cps.pop(k - 1 if dl <= dr else k)
    return cps


def prepare_series(x: np.ndarray, config: SeriesConfig | None = None) -> np.ndarray:
    """The series as the detector sees it: ``(n_samples, n_features)``, non-finite values as
    NaN, counters differenced, standardized, isolated outliers replaced (see the module
    docstring).

    Raises:
        InputShapeError: the series is not a non-empty (n_samples, n_features) array.
    """
    cfg = config or SeriesConfig()
    sig = np.asarray(x, dtype=float)
    if sig.ndim == 1:
        sig = sig[:, None]
    if sig.ndim != 2 or sig.shape[0] == 0 or sig.shape[1] == 0:
        msg = f'series must be a non-empty (n_samples, n_features) array, got {sig.shape}'
        raise InputShapeError(msg)
    sig = np.where(np.isfinite(sig), sig, np.nan)
    sig = difference_counters(sig, cfg.counter_fraction)
    return hampel(standardize(sig), cfg.outlier_k)


def series_detector(z: np.ndarray, config: SeriesConfig | None = None) -> BOCPDMS:
    """The (unfitted) BOCPDMS detector :func:`segment_series` runs on the prepared series
    ``z`` (:func:`prepare_series`): priors from ``z`` and its length."""
    cfg = config or SeriesConfig()
    lam = cfg.hazard_lam(len(z))
    var = np.maximum(noise_variance(z), max(cfg.noise_floor, 1e-6))
    b0 = cfg.a0 * var
    # unit-information prior: coefficients ~ N(0, 1) in standardized units whatever the noise
    unit = float(np.mean(var))
    pp = unit if cfg.prior_precision is None else cfg.prior_precision
    tp = unit if cfg.trend_precision is None else cfg.trend_precision
    models: list[ObservationModel] = [
        BayesianVAR(lags=p, b0=b0, a0=cfg.a0, prior_precision=pp)
        for p in cfg.ar_orders]
    if cfg.trend:
        models.append(LinearTrend(time_scale=lam, level_precision=tp, slope_precision=tp,
                                  a0=cfg.a0, b0=b0))
    return BOCPDMS(models=models, lam=max(lam, 1.0 + 1e-9), threshold=cfg.threshold,
                   max_hypotheses=cfg.max_hypotheses, grace=cfg.grace, fused=cfg.fused)


def segment_series(x: np.ndarray, config: SeriesConfig | None = None) -> SeriesResult:
    """Changepoints of a plain ``(n_samples, n_features)`` (or 1-D) series, offline.

    Non-finite samples are skipped by the detector (counted in ``n_skipped``); indices are
    those of ``x``.
    """
    cfg = config or SeriesConfig()
    z = prepare_series(x, cfg)
    n = len(z)
    lam = cfg.hazard_lam(n)
    if n < 3:
        return SeriesResult([], [], n, int((~np.isfinite(z).all(axis=1)).sum()), lam)
    det = series_detector(z, cfg)
    det.fit(z)
    raw = det.predict()
    cps = merge_short(raw, z, cfg.min_segment)
    return SeriesResult(changepoints=cps, map_changepoints=raw, n_samples=n,
                        n_skipped=det.n_skipped_, lam=lam)


__all__ = ['SeriesConfig', 'SeriesResult', 'difference_counters', 'hampel', 'merge_short',
           'noise_variance', 'prepare_series', 'segment_series', 'series_detector',
           'standardize']
