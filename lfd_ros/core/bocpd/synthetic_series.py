r"""Synthetic change-point series with known truth, in families (tests and benchmarks).

Each family draws a series of ``n`` samples with a few changepoints (the first sample of each new
segment, as in :mod:`lfd_ros.core.metrics`) from the ``np.random.Generator`` passed in:

``mean``: piecewise-constant mean, Gaussian noise; ``variance``: piecewise noise scale;
``trend``: continuous piecewise-linear trend whose slope changes, Gaussian noise; ``ar``:
an AR(1) process :math:`x_t = \phi x_{t-1} + \varepsilon_t` whose :math:`\phi` (and scale)
changes; ``outliers``: mean shifts plus isolated spikes (3% of the samples, 6-10 noise
scales; spikes are not changepoints); ``seasonal``: a sinusoid (period 7-24 samples) plus a
mean shift; ``none``: stationary AR(1) noise, no changepoint. ``multi`` is a multivariate
series of ``d`` features whose mean and scale change in a random subset of them.
Segments are at least ``max(5, n // 12)`` samples long.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lfd_ros.core.bocpd.errors import HyperparameterError

FAMILIES = ('mean', 'variance', 'trend', 'ar', 'outliers', 'seasonal', 'none')


def _changepoints(rng: np.random.Generator, n: int, k: int) -> list[int]:
    """``k`` sorted changepoints in ``(0, n)``, segments at least ``max(5, n // 12)`` long."""
    gap = max(5, n // 12)
    if k == 0 or n < 2 * gap:
        return []
    for _ in range(200):
        cps = sorted(int(c) for c in rng.integers(gap, n - gap + 1, k))
        bounds = [0, *cps, n]
        if all(b - a >= gap for a, b in zip(bounds[:-1], bounds[1:], strict=False)):
            return cps
    return [n // 2]


def _segments(cps: list[int], n: int) -> list[tuple[int, int]]:
    bounds = [0, *cps, n]
    return list(zip(bounds[:-1], bounds[1:], strict=False))


Segments = list[tuple[int, int]]


def _mean(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    level = rng.normal(0, 1)
    for a, b in segs:
        x[a:b, 0] = level + scale * rng.normal(0, 1, b - a)
        level += rng.choice([-1, 1]) * rng.uniform(1.5, 4.0) * scale


def _variance(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    s = scale
    for a, b in segs:
        x[a:b, 0] = s * rng.normal(0, 1, b - a)
        s *= float(rng.choice([1 / 4, 1 / 3, 3, 4]))


def _trend(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    slope = rng.normal(0, 0.05) * scale
    y = 0.0
    for a, b in segs:
        t = np.arange(1, b - a + 1)
        x[a:b, 0] = y + slope * t
        y = float(x[b - 1, 0])
        slope += rng.choice([-1, 1]) * rng.uniform(0.3, 0.8) * scale
    x[:, 0] += scale * rng.normal(0, 1, len(x)) * 0.5


def _ar(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    """AR(1), its phi (and scale) changing at each changepoint (``ar`` and ``none``)."""
    phi = float(rng.uniform(-0.5, 0.9))
    s = scale
    prev = 0.0
    for a, b in segs:
        for i in range(a, b):
            prev = phi * prev + s * rng.normal()
            x[i, 0] = prev
        new = float(rng.uniform(-0.5, 0.9))
        while abs(new - phi) < 0.6:
            new = float(rng.uniform(-0.8, 0.95))
        phi = new
        s *= float(rng.choice([0.5, 2.0]))


def _outliers(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    n = len(x)
    level = 0.0
    for a, b in segs:
        x[a:b, 0] = level + scale * rng.normal(0, 1, b - a)
        level += rng.choice([-1, 1]) * rng.uniform(2.0, 4.0) * scale
    spikes = rng.random(n) < 0.03
    k = int(spikes.sum())
    x[spikes, 0] += rng.choice([-1, 1], k) * rng.uniform(6, 10, k) * scale


def _seasonal(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    n = len(x)
    period = float(rng.uniform(7, 24))
    amp = rng.uniform(1.0, 3.0) * scale
    t = np.arange(n)
    x[:, 0] = amp * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
    x[:, 0] += scale * 0.5 * rng.normal(0, 1, n)
    level = 0.0
    for a, b in segs:
        x[a:b, 0] += level
        level += rng.choice([-1, 1]) * rng.uniform(2.0, 4.0) * amp


def _multi(x: np.ndarray, segs: Segments, rng: np.random.Generator, scale: float) -> None:
    d = int(x.shape[1])
    levels = rng.normal(0, 1, d)
    scales = np.full(d, scale)
    for a, b in segs:
        x[a:b] = levels + scales * rng.normal(0, 1, (b - a, d))
        which = rng.random(d) < 0.5
        if not which.any():
            which[rng.integers(d)] = True
        levels = levels + which * rng.choice([-1, 1], d) * rng.uniform(1.5, 3.0, d) * scales
        scales = np.where(which & (rng.random(d) < 0.3), scales * 2.5, scales)


#: each family's generator: fills ``x`` (``(n, d)``) segment by segment from ``rng``
_FILL: dict[str, Callable[[np.ndarray, Segments, np.random.Generator, float], None]] = {
    'mean': _mean, 'variance': _variance, 'trend': _trend, 'ar': _ar, 'none': _ar,
    'outliers': _outliers, 'seasonal': _seasonal, 'multi': _multi}


def synthetic_series(family: str, rng: np.random.Generator, n: int, *,
                     n_changes: int | None = None, d: int = 1) -> tuple[np.ndarray, list[int]]:
    """``(x, changepoints)``: a ``(n, d)`` series of ``family`` (see the module docstring).

    ``n_changes`` defaults to 1 for short series (``n < 100``) and 2-5 otherwise (0 for
    ``none``); ``d`` > 1 only for ``multi``.

    Raises:
        HyperparameterError: an unknown ``family`` (the message lists the valid ones), or ``n`` <
            10.
    """
    if family not in (*FAMILIES, 'multi'):
        msg = f'unknown family {family!r}; valid: {[*FAMILIES, "multi"]}'
        raise HyperparameterError(msg)
    if n < 10:
        msg = f'n must be >= 10, got {n}'
        raise HyperparameterError(msg)
    if n_changes is None:
        n_changes = 0 if family == 'none' else (1 if n < 100 else int(rng.integers(2, 6)))
    cps = _changepoints(rng, n, n_changes)
    segs = _segments(cps, n)
    x = np.empty((n, d if family == 'multi' else 1))
    scale = float(rng.uniform(0.5, 2.0))
    _FILL[family](x, segs, rng, scale)
    return x, cps


__all__ = ['FAMILIES', 'synthetic_series']
