r"""Changepoint evaluation metrics, exactly as TCPDBench defines them.

Both metrics take the annotations as ``{annotator: [changepoint indices]}`` and one list of
predicted changepoint indices; indices are 0-based and a changepoint is the first sample of a new
segment. They reproduce ``analysis/scripts/metrics.py`` of TCPDBench [1]_ number for number
(same matching, same averaging, same order of the floating-point operations).

F1 with a margin (Sec. 5.1 of [1]_): the index 0 is added to every annotation set and to the
predictions; precision is taken against the union :math:`T^*` of the annotations, recall is
averaged over the :math:`K` annotators, and a true positive is a greedy one-to-one match within
``margin`` samples:

.. math::

    P = \frac{|TP(T^*, X)|}{|X|}, \qquad
    R = \frac{1}{K} \sum_k \frac{|TP(T_k, X)|}{|T_k|}, \qquad
    F_\alpha = \frac{P R}{\alpha R + (1 - \alpha) P}.

Covering (Eq. (8) of [2]_), averaged over annotators: with partitions :math:`G` (an
annotator's) and :math:`S` (the prediction's) of :math:`\{0, \dots, T-1\}` into segments,

.. math::

    C(S, G) = \frac{1}{T} \sum_{A \in G} |A| \max_{A' \in S} \frac{|A \cap A'|}{|A \cup A'|}.

References
----------
.. [1] G. J. J. van den Burg and C. K. I. Williams, "An evaluation of change point detection
   algorithms", arXiv:2003.06222, 2020 (TCPDBench).
.. [2] P. Arbelaez, M. Maire, C. Fowlkes and J. Malik, "Contour detection and hierarchical image
   segmentation", IEEE TPAMI 33(5), 2011.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from lfd_ros.core.errors import SegmentationError

__all__ = ['covering', 'f_measure', 'partition_from_cps', 'true_positives']


def true_positives(truth: Iterable[int], predictions: Iterable[int], margin: int = 5) -> set[int]:
    """True changepoints matched one-to-one (greedily, nearest first) by a prediction.

    Each true point in turn takes the nearest still unmatched prediction within ``margin``
    samples (ties: the smaller index).
    """
    remaining = set(predictions)
    matched: set[int] = set()
    for tau in set(truth):
        best: tuple[int, int] | None = None
        for x in remaining:
            d = abs(tau - x)
            if d <= margin and (best is None or (d, x) < best):
                best = (d, x)
        if best is None:
            continue
        matched.add(tau)
        remaining.discard(best[1])
    return matched


def _check_annotations(annotations: Mapping[object, Iterable[int]]) -> dict[int, set[int]]:
    if not annotations:
        msg = 'annotations are empty: give at least one annotator (its list may be empty)'
        raise SegmentationError(msg)
    return {k + 1: {int(c) for c in annotations[uid]} for k, uid in enumerate(annotations)}


def f_measure(annotations: Mapping[object, Iterable[int]], predictions: Iterable[int], *,
              margin: int = 5, alpha: float = 0.5) -> float:
    """F-measure of ``predictions`` against the annotators (``alpha=0.5``: F1).

    >>> f_measure({1: [10, 20], 2: [11, 20], 3: [10], 4: [0, 5]}, [10, 20])
    1.0
    """
    return f_measure_pr(annotations, predictions, margin=margin, alpha=alpha)[0]


def f_measure_pr(annotations: Mapping[object, Iterable[int]], predictions: Iterable[int], *,
                 margin: int = 5, alpha: float = 0.5) -> tuple[float, float, float]:
    """``(F, precision, recall)`` as in :func:`f_measure`."""
    tks = _check_annotations(annotations)
    for tk in tks.values():
        tk.add(0)
    x = {int(p) for p in predictions}
    x.add(0)
    tstar: set[int] = set()
    for tk in tks.values():
        tstar.update(tk)
    k = len(tks)
    p = len(true_positives(tstar, x, margin=margin)) / len(x)
    tpk = {i: true_positives(tks[i], x, margin=margin) for i in tks}
    r = 1 / k * sum(len(tpk[i]) / len(tks[i]) for i in tks)
    f = p * r / (alpha * r + (1 - alpha) * p)
    return f, p, r


def partition_from_cps(locations: Iterable[int], n_obs: int) -> list[tuple[int, int]]:
    """Segments ``[start, end)`` of ``range(n_obs)`` cut at ``locations`` (0, repeats ignored).

    Raises:
        SegmentationError: a negative changepoint index.
    """
    cps = sorted({int(c) for c in locations})
    if cps and cps[0] < 0:
        msg = f'changepoint indices must be >= 0, got {cps[0]}'
        raise SegmentationError(msg)
    bounds = [0] + [c for c in cps if 0 < c < n_obs] + [n_obs]
    return list(zip(bounds[:-1], bounds[1:], strict=False))


def _cover_single(pred: list[tuple[int, int]], truth: list[tuple[int, int]], n_obs: int) -> float:
    c = 0.0
    for a, b in truth:
        best = 0.0
        for s, e in pred:
            inter = min(b, e) - max(a, s)
            ov = 0.0 if inter <= 0 else inter / (b - a + (e - s) - inter)
            best = max(best, ov)
        c += (b - a) * best
    c /= n_obs
    return c


def covering(annotations: Mapping[object, Iterable[int]], predictions: Iterable[int],
             n_obs: int) -> float:
    """Segmentation covering of ``predictions`` averaged over the annotators.

    >>> covering({1: [10, 20], 2: [10], 3: [0, 5]}, [10, 20], 45)
    0.7962962962962963

    Raises:
        SegmentationError: ``n_obs`` < 1, or a negative changepoint index.
    """
    if n_obs < 1:
        msg = f'n_obs must be >= 1, got {n_obs}'
        raise SegmentationError(msg)
    tks = _check_annotations(annotations)
    pred = partition_from_cps(predictions, n_obs)
    cs = [_cover_single(pred, partition_from_cps(tks[k], n_obs), n_obs) for k in tks]
    return sum(cs) / len(cs)
