r"""Preprocessing of feature signals before segmentation: z-scoring, running normalization,
differencing.

Offline, :func:`zscore` standardizes each feature over the whole demonstration,
:math:`\tilde x_{t,j} = (x_{t,j} - \bar x_j)/s_j`. Online, :class:`RunningNormalizer` uses the
mean and variance of the samples seen so far (Welford's recursion [1]_), so it is causal:

.. math::

    n \leftarrow n + 1,\quad \delta = x - \bar x,\quad \bar x \leftarrow \bar x + \delta/n,\quad
    M_2 \leftarrow M_2 + \delta (x - \bar x),\quad s^2 = M_2/(n - 1).

:func:`difference` gives :math:`\Delta x_t = x_t - x_{t-1}` (0 for the first sample, so the
length and the indices stay the same). :class:`Preprocessor` chains them; ``mode='raw'`` leaves
the signal untouched, so raw and preprocessed segmentation can be compared.

References
----------
.. [1] B. P. Welford, "Note on a method for calculating corrected sums of squares and
   products", Technometrics 4(3), 1962.
"""

from __future__ import annotations

from typing import Self

import numpy as np

from lfd_ros.core.errors import ChoiceError, SegmentationError

MODES = ('raw', 'zscore', 'running')


def _as_2d(x: np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        msg = f'signal must be (n_samples, n_features), got shape {np.shape(x)}'
        raise SegmentationError(msg)
    return a


def zscore(x: np.ndarray, *, min_std: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z, mean, std)``: each feature standardized over all samples (NaN-aware).

    Features with a standard deviation below ``min_std`` (constant) are only centered.
    """
    a = _as_2d(x)
    with np.errstate(all='ignore'):
        finite = np.where(np.isfinite(a), a, np.nan)
        mean = np.nanmean(finite, axis=0) if len(a) else np.zeros(a.shape[1])
        std = np.nanstd(finite, axis=0) if len(a) else np.ones(a.shape[1])
    mean = np.nan_to_num(mean)
    std = np.where(np.isfinite(std) & (std >= min_std), std, 1.0)
    return (a - mean) / std, mean, std


def difference(x: np.ndarray, mask: np.ndarray | bool = True) -> np.ndarray:
    """First differences :math:`x_t - x_{t-1}` (0 for the first sample) of the features in
    ``mask`` (a bool, or one per feature); the others are returned as they are."""
    a = _as_2d(x)
    m = np.broadcast_to(np.asarray(mask, dtype=bool), (a.shape[1],))
    out = a.copy()
    d = np.zeros_like(a)
    d[1:] = a[1:] - a[:-1]
    out[:, m] = d[:, m]
    return out


class RunningNormalizer:
    """Causal per-feature standardization with the running mean and variance (Welford).

    Args:
        warmup: samples before scaling starts (before that, the output is only centered on
            the first sample, divided by ``initial_std``).
        initial_std: scale used during the warm-up.
        min_std: floor on the running standard deviation.
    """

    def __init__(self, *, warmup: int = 10, initial_std: float = 1.0,
                 min_std: float = 1e-6) -> None:
        self.warmup = warmup
        self.initial_std = initial_std
        self.min_std = min_std
        self.reset()

    def reset(self) -> Self:
        self.n_ = 0
        self.mean_: np.ndarray | None = None
        self.m2_: np.ndarray | None = None
        return self

    def update(self, x: np.ndarray) -> np.ndarray:
        """Absorb one sample and return it normalized with the statistics including it.

        Raises:
            SegmentationError: the sample's feature count differs from the first sample's.
        """
        v = np.asarray(x, dtype=float)
        if self.mean_ is None:
            self.mean_ = np.zeros_like(v)
            self.m2_ = np.zeros_like(v)
        elif v.shape != self.mean_.shape:
            msg = f'sample has {v.size} features, the normalizer has {self.mean_.size}'
            raise SegmentationError(msg)
        if not np.isfinite(v).all():
            return v                            # left to the detector, which skips it
        assert self.m2_ is not None
        self.n_ += 1
        delta = v - self.mean_
        self.mean_ = self.mean_ + delta / self.n_
        self.m2_ = self.m2_ + delta * (v - self.mean_)
        if self.n_ <= self.warmup or self.n_ < 2:
            std: np.ndarray | float = self.initial_std
        else:
            std = np.sqrt(np.maximum(self.m2_ / (self.n_ - 1), self.min_std ** 2))
        result: np.ndarray = (v - self.mean_) / std
        return result


class Preprocessor:
    """Preprocessing selectable by name, offline (:meth:`transform`) or online (:meth:`update`).

    Args:
        mode: ``'raw'`` (no scaling), ``'zscore'`` (offline standardization; online it falls
            back to ``'running'``) or ``'running'`` (causal running normalization).
        diff: apply first differences before scaling (a bool, or one per feature).
        warmup: warm-up of the running normalization.

    Raises:
        ChoiceError: an unknown ``mode`` (the message lists the valid ones; a ``ValueError`` too).
    """

    def __init__(self, *, mode: str = 'zscore', diff: bool | np.ndarray = False,
                 warmup: int = 10) -> None:
        if mode not in MODES:
            msg = f'unknown preprocessing mode {mode!r}; valid: {list(MODES)}'
            raise ChoiceError(msg)
        self.mode = mode
        self.diff = diff
        self._any_diff = bool(np.any(diff))
        self.warmup = warmup
        self.reset()

    def reset(self) -> Self:
        self._prev: np.ndarray | None = None
        self._running = RunningNormalizer(warmup=self.warmup)
        return self

    def transform(self, x: np.ndarray) -> np.ndarray:
        """The whole signal preprocessed (offline)."""
        a = _as_2d(x)
        if self._any_diff:
            a = difference(a, self.diff)
        if self.mode == 'zscore':
            return zscore(a)[0]
        if self.mode == 'running':
            run = RunningNormalizer(warmup=self.warmup)
            return np.array([run.update(row) for row in a]).reshape(a.shape)
        return a

    def update(self, x: np.ndarray) -> np.ndarray:
        """One sample preprocessed causally (``'zscore'`` uses the running statistics)."""
        v = np.asarray(x, dtype=float)
        if self._any_diff:
            prev = self._prev
            if np.isfinite(v).all():
                self._prev = v
            d = np.zeros_like(v) if prev is None else v - prev
            v = np.where(np.broadcast_to(np.asarray(self.diff, dtype=bool), v.shape), d, v)
        if self.mode == 'raw':
            return v
        return self._running.update(v)
