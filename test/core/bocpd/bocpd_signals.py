"""Seeded piecewise synthetic signals with known changepoints (the ruptures way)."""

from __future__ import annotations

import numpy as np


def piecewise_mean(rng: np.random.Generator, n_features: int, sizes: list[int],
                   sd: float = 0.3, jump: float = 1.5) -> tuple[np.ndarray, list[int]]:
    """Piecewise-constant mean (every feature jumps by ``+-jump``), constant noise ``sd``."""
    parts, mean = [], np.zeros(n_features)
    for i, n in enumerate(sizes):
        if i:
            mean = mean + jump * rng.choice([-1.0, 1.0], n_features)
        parts.append(mean + rng.normal(0.0, sd, (n, n_features)))
    return np.vstack(parts), list(np.cumsum(sizes)[:-1])


def piecewise_variance(rng: np.random.Generator, n_features: int, sizes: list[int],
                       sds: list[float]) -> tuple[np.ndarray, list[int]]:
    parts = [rng.normal(0.0, s, (n, n_features)) for n, s in zip(sizes, sds, strict=False)]
    return np.vstack(parts), list(np.cumsum(sizes)[:-1])


def piecewise_ar(rng: np.random.Generator, sizes: list[int], coefs: list[list[float]],
                 sd: float = 0.3) -> tuple[np.ndarray, list[int]]:
    """A univariate series whose AR coefficients change at the changepoints."""
    x = [0.0, 0.0, 0.0]
    for n, phi in zip(sizes, coefs, strict=False):
        for _ in range(n):
            x.append(sum(p * x[-1 - i] for i, p in enumerate(phi)) + rng.normal(0.0, sd))
    return np.array(x[3:])[:, None], list(np.cumsum(sizes)[:-1])


def close(found: list[int], truth: list[int], tol: int) -> bool:
    """Same number of changepoints, each within ``tol`` samples."""
    return len(found) == len(truth) and all(abs(f - t) <= tol
                                            for f, t in zip(found, truth, strict=True))
