r"""Matching the segments of several demonstrations of one task.

Each demonstration comes with its changepoints (sample indices). They are carried onto a
reference demonstration through the multivariate DTW alignment of the z-scored selected
features (squared Euclidean local cost, swept along anti-diagonals; :func:`dtw_path`), pooled,
and clustered into the agreed number of boundaries (the median count over demonstrations,
1-D k-means started at the pooled quantiles); the agreed boundaries are then carried back to
every demonstration through the same alignments (snapped to a close own changepoint), so every
demonstration has the same number of
segments in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.distance import cdist

from lfd_ros.core.skills.errors import SkillError

IntArray = NDArray[np.int64]


def dtw_path(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.int64]:
    r"""Warping path (forward, (length, 2)) of multivariate series ``a`` (n, d), ``b`` (m, d).

    :math:`D(i,j) = \|a_i - b_j\|^2 + \min(D(i-1,j-1), D(i-1,j), D(i,j-1))`, computed one
    anti-diagonal :math:`i + j = k` at a time (each depends on diagonals k-1 and k-2).
    """
    n, m = a.shape[0], b.shape[0]
    cost = cdist(a, b, 'sqeuclidean')
    big = np.inf
    acc = np.full((n + 1, m + 1), big)
    acc[0, 0] = 0.0
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        acc[i, j] = cost[i - 1, j - 1] + np.minimum(np.minimum(acc[i - 1, j - 1], acc[i - 1, j]),
                                                    acc[i, j - 1])
    i, j = n, m
    path = [(n - 1, m - 1)]
    while (i, j) != (1, 1):
        steps = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min(steps, key=lambda s: acc[s])
        path.append((i - 1, j - 1))
    return np.array(path[::-1], dtype=np.int64)


def _map(path: NDArray[np.int64], index: int, src: int) -> int:
    """Mean index on the other side of ``path`` of the cells with ``path[:, src] == index``."""
    other = 1 - src
    hits = path[path[:, src] == index, other]
    if hits.size == 0:
        nearest = np.argmin(np.abs(path[:, src] - index))
        return int(path[nearest, other])
    return int(round(float(hits.mean())))


def match_segments(features: Sequence[NDArray[np.float64]],
                   changepoints: Sequence[Sequence[int]], *, n_segments: int | None = None,
                   snap: float = 0.05) -> list[list[int]]:
    """Agreed boundaries (``n_segments - 1`` indices) for each demonstration.

    ``features[j]`` is (n_j, d) for demonstration ``j``, ``changepoints[j]`` its detected
    changepoints. ``n_segments`` defaults to 1 + the median number of changepoints. A
    demonstration with exactly the agreed number keeps its own changepoints; the others get
    the agreed boundaries carried through DTW. A carried
    boundary within ``snap`` (fraction of the demonstration's length) of one of the
    demonstration's own changepoints is moved onto it.

    Raises:
        SkillError: not one changepoint list per feature array, ``n_segments`` < 1, or fewer
            changepoints in all than boundaries.
    """
    if len(features) != len(changepoints) or not features:
        msg = f'{len(features)} feature arrays but {len(changepoints)} changepoint lists'
        raise SkillError(msg)
    counts = [len(c) for c in changepoints]
    k = int(np.median(counts)) if n_segments is None else n_segments - 1
    if k < 0:
        msg = f'n_segments must be >= 1, got {n_segments}'
        raise SkillError(msg)
    lengths = [f.shape[0] for f in features]
    ref = int(np.argsort(lengths)[len(lengths) // 2])
    paths = _paths_to_reference(features, ref)
    pooled = np.array([_map(paths[j], int(c), 0) for j in range(len(features))
                       for c in changepoints[j]], dtype=float)
    if k == 0:
        return [[] for _ in features]
    if pooled.size < k:
        msg = f'{pooled.size} changepoints in all, fewer than the {k} boundaries agreed on'
        raise SkillError(msg)
    ref_bounds = np.sort(np.round(_cluster_centres(pooled, k)).astype(int))
    return [_boundaries(paths[j], changepoints[j], ref_bounds, lengths[j], k, snap)
            for j in range(len(features))]


def _paths_to_reference(features: Sequence[NDArray[np.float64]],
                        ref: int) -> list[NDArray[np.int_]]:
    """The DTW path of each demonstration (standardized over all) to the reference ``ref``
    (the reference's own: the diagonal)."""
    stacked = np.concatenate(features)
    mean, std = stacked.mean(axis=0), stacked.std(axis=0) + 1e-9
    series = [(f - mean) / std for f in features]
    paths = []
    for j, s in enumerate(series):
        if j == ref:
            n = len(s)
            paths.append(np.stack([np.arange(n), np.arange(n)], axis=1))
        else:
            paths.append(dtw_path(s, series[ref]))
    return paths


def _cluster_centres(pooled: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """``k`` centres of the pooled changepoints (1-D k-means from their quantiles)."""
    centres = np.quantile(pooled, (np.arange(k) + 0.5) / k)
    for _ in range(50):
        labels = np.argmin(np.abs(pooled[:, None] - centres[None, :]), axis=1)
        new = np.array([pooled[labels == i].mean() if np.any(labels == i) else centres[i]
                        for i in range(k)])
        if np.allclose(new, centres):
            break
        centres = new
    return centres


def _boundaries(path: NDArray[np.int_], changepoints: Sequence[int],
                ref_bounds: NDArray[np.int_], length: int, k: int, snap: float) -> list[int]:
    """One demonstration's boundaries: its own ``k`` changepoints when they agree in number,
    else the reference's carried along its ``path`` (snapped to its own within ``snap`` of its
    ``length``), strictly increasing inside it."""
    own = np.asarray(sorted(changepoints), dtype=int)
    if own.size == k and np.all(np.diff(own) > 0) and own[0] > 0 \
            and own[-1] < length:
        return [int(v) for v in own]    # its own changepoints already agree
    b = [_map(path, int(r), 1) for r in ref_bounds]
    if own.size:   # snap to the demonstration's own changepoint when one is close
        radius = snap * length
        for i, v in enumerate(b):
            near = own[np.argmin(np.abs(own - v))]
            if abs(near - v) <= radius:
                b[i] = int(near)
    b = list(np.clip(np.maximum.accumulate(np.array(b)), 1, length - 1))
    for i in range(1, len(b)):   # strictly increasing
        b[i] = max(b[i], b[i - 1] + 1)
    return [int(v) for v in b]
