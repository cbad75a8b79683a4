r"""Matching the segments of several demonstrations of one task.

Each demonstration comes with its changepoints (sample indices). They are carried onto a
reference demonstration through the multivariate DTW alignment of the z-scored selected
features (squared Euclidean local cost, swept along anti-diagonals; :func:`dtw_path`), pooled,
and clustered into the agreed number of boundaries (the median count over demonstrations,
1-D k-means started at the pooled quantiles); the agreed boundaries are then carried back to
every demonstration through the same alignments (snapped to a close own changepoint), so every
demonstration has the same number of
segments in the same order.

A demonstration whose own changepoints happen to be as many as the agreed boundaries is treated
like any other: its own count says nothing about *which* boundaries they are. A person's
recording cut by the segmenter at arbitrary moments can have an extra cut in one place (the
approach split in two) and miss one elsewhere (one transport instead of two); kept by index,
its third segment (the approach) would be fitted with the others' third (the grasp), and the
grasp skill would average a closing gripper with an open one and close it half-way during the
approach. Each carried boundary :math:`\hat b_i` takes the demonstration's own changepoint
:math:`c` nearest to it when :math:`|c - \hat b_i| \le` ``snap`` times its length, each
changepoint at most once (closest pairs first); a demonstration whose changepoints do agree
with the boundaries therefore keeps them.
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
    changepoints. ``n_segments`` defaults to 1 + the median number of changepoints. Every
    demonstration gets the agreed boundaries carried through DTW (also one with as many
    changepoints as boundaries: the count does not say they correspond); a carried boundary
    within ``snap`` (fraction of the demonstration's length) of one of the demonstration's own
    changepoints is moved onto it, each changepoint used once (:func:`_snap`).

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
    return [_boundaries(paths[j], changepoints[j], ref_bounds, lengths[j], snap)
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


def _snap(carried: Sequence[int], own: NDArray[np.int_], radius: float) -> list[int]:
    """``carried`` boundaries moved onto the demonstration's ``own`` changepoints within
    ``radius`` samples: the closest (boundary, changepoint) pairs first, each of either used
    once; a boundary with no free changepoint that close stays where DTW carried it."""
    out = [int(v) for v in carried]
    if own.size == 0:
        return out
    dist = np.abs(np.asarray(out)[:, None] - own[None, :])
    taken_b: set[int] = set()
    taken_c: set[int] = set()
    for flat in np.argsort(dist, axis=None, kind='stable'):
        i, c = divmod(int(flat), own.size)
        if dist[i, c] > radius:
            break
        if i in taken_b or c in taken_c:
            continue
        out[i] = int(own[c])
        taken_b.add(i)
        taken_c.add(c)
    return out


def _boundaries(path: NDArray[np.int_], changepoints: Sequence[int],
                ref_bounds: NDArray[np.int_], length: int, snap: float) -> list[int]:
    """One demonstration's ``k`` boundaries: the reference's carried along its ``path``,
    snapped to its own ``changepoints`` within ``snap`` of its ``length`` (:func:`_snap`),
    strictly increasing inside it."""
    own = np.unique(np.asarray(changepoints, dtype=int))
    b = _snap([_map(path, int(r), 1) for r in ref_bounds], own, snap * length)
    b = list(np.clip(np.maximum.accumulate(np.array(b)), 1, length - 1))
    for i in range(1, len(b)):   # strictly increasing
        b[i] = max(b[i], b[i - 1] + 1)
    return [int(v) for v in b]
