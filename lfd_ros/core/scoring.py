r"""Feature scoring: the features with the same shape in every demonstration (sec. III-B of [1]_).

For :math:`N` demonstrations of a task, features normalized to [0, 1] across them
(:class:`lfd_ros.core.features.Normalizer`), and every feature :math:`f` and pair of demonstrations
:math:`a < b` (:math:`P = N(N-1)/2` pairs):

1. the two series are aligned by DTW with a Sakoe–Chiba band (:mod:`lfd_ros.core.dtw`), giving
   the distance :math:`d^f_{ab}` and the path :math:`\{(i_k, j_k)\}_{k=1}^{L}`;
2. :math:`r^f_{ab}` is the Pearson correlation of the aligned signals
   :math:`(x^f_a[i_k])_k` and :math:`(x^f_b[j_k])_k`, with its two-sided p-value
   :math:`p^f_{ab}` from Student's t with :math:`L-2` degrees of freedom [2]_;
3. the feature's *correlation* is the mean off-diagonal entry of its :math:`N \times N`
   correlation matrix and its *distance* the mean pairwise DTW distance,

   .. math::

       C_f = \frac{1}{P}\sum_{a<b} r^f_{ab}, \qquad \bar d_f = \frac{1}{P}\sum_{a<b} d^f_{ab};

4. the distances are normalized to [0, 1] across features and weight the correlation
   (the paper's weighted score; the further apart the trials, the lower the score):

   .. math::

       \tilde d_f = \frac{\bar d_f - \min_g \bar d_g}{\max_g \bar d_g - \min_g \bar d_g},
       \qquad S_f = C_f\,(1 - \tilde d_f),

   with min and max over the non-constant features (:math:`\tilde d_f` clipped to [0, 1]).

The reported p-value of a feature is its worst pairwise one, :math:`\max_{a<b} p^f_{ab}`. A
correlation with a p-value above 0.05 means little: the paper notes that demonstrations shorter
than a few seconds give such p-values, and a warning says so. (Aligned samples are
autocorrelated, so these p-values are optimistic; :mod:`lfd_ros.core.selection` offers a
surrogate test that is not.)

A pair where a feature does not vary in one of the demonstrations has :math:`r = 0`, :math:`p = 1`;
a feature constant over all demonstrations is marked ``constant`` and scores 0.

References
----------
.. [1] "Task learning through teleoperation" (this project's paper, ../shared/paper), sec. III-B.
.. [2] K. Pearson, "Notes on regression and inheritance in the case of two parents",
   Proc. R. Soc. London 58, 1895; the t-test of :func:`scipy.stats.pearsonr`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Self

import numpy as np

# scipy.special, not scipy.stats: 0.4 s less CPU in every start of a node that scores
from scipy.special import stdtr

from lfd_ros.core.demo import Demonstration, check_consistent
from lfd_ros.core.dtw import BACKENDS, BatchDTW, dtw_batch
from lfd_ros.core.errors import ArgumentError, ChoiceError, ScoringError
from lfd_ros.core.features import Normalizer

SCORES = ('weighted', 'correlation')


def aligned_correlation(Xa: np.ndarray, Xb: np.ndarray, res: BatchDTW, *, eps: float = 1e-12
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Pearson ``r`` and two-sided p-value of every row pair ``Xa[f], Xb[f]`` along its path.

    Uses the path moments when the DTW backend computed them (``c``), else gathers the aligned
    values.
    """
    d = Xa.shape[0]
    L = res.lengths.astype(float)
    if res.moments is not None:
        sa, sb, qa, qb, qab = res.moments.T
        saa = np.maximum(qa - sa * sa / L, 0.0)
        sbb = np.maximum(qb - sb * sb / L, 0.0)
        sab = qab - sa * sb / L
    else:
        rows = np.arange(d)[:, None]
        mask = np.arange(res.ii.shape[1])[None, :] < res.lengths[:, None]
        va = np.where(mask, Xa[rows, res.ii], 0.0)
        vb = np.where(mask, Xb[rows, res.jj], 0.0)
        ma = va.sum(axis=1) / L
        mb = vb.sum(axis=1) / L
        ca = np.where(mask, va - ma[:, None], 0.0)
        cb = np.where(mask, vb - mb[:, None], 0.0)
        saa = np.einsum('ij,ij->i', ca, ca)
        sbb = np.einsum('ij,ij->i', cb, cb)
        sab = np.einsum('ij,ij->i', ca, cb)
    ok = (saa > eps * L) & (sbb > eps * L) & (L > 2)
    r = np.zeros(d)
    r[ok] = np.clip(sab[ok] / np.sqrt(saa[ok] * sbb[ok]), -1.0, 1.0)
    p = np.ones(d)
    dof = L[ok] - 2
    with np.errstate(divide='ignore'):
        t = np.abs(r[ok]) * np.sqrt(dof / np.maximum(1.0 - r[ok] ** 2, 1e-300))
    p[ok] = 2.0 * stdtr(dof, -t)       # Student's t: stdtr(df, -t) = scipy.stats.t.sf(t, df)
    return r, p


@dataclass(frozen=True)
class FeatureScores:
    """Scores of every feature of a task (columns in ``feature_names`` order)."""

    feature_names: tuple[str, ...]
    demo_names: tuple[str, ...]
    pairs: tuple[tuple[int, int], ...]
    correlation: np.ndarray        # C_f
    distance: np.ndarray           # mean pairwise DTW distance
    distance_normalized: np.ndarray  # ~d_f in [0, 1]
    weighted: np.ndarray           # S_f
    p_value: np.ndarray            # worst pairwise p-value
    constant: np.ndarray           # bool
    pair_correlation: np.ndarray   # (n_pairs, n_features)
    pair_distance: np.ndarray
    pair_p_value: np.ndarray
    warnings: tuple[str, ...] = ()

    def values(self, score: str = 'weighted') -> np.ndarray:
        """The per-feature values of ``score`` ('weighted' or 'correlation').

        Raises:
            ChoiceError: an unknown ``score`` (the message lists the valid ones; a ``ValueError``
                too).
        """
        if score not in SCORES:
            msg = f'unknown score {score!r}; valid: {list(SCORES)}'
            raise ChoiceError(msg)
        return self.weighted if score == 'weighted' else self.correlation

    def ranking(self, score: str = 'weighted') -> np.ndarray:
        """Feature indices, best first (ties: by name)."""
        v = self.values(score)
        return np.array(sorted(range(len(v)), key=lambda k: (-v[k], self.feature_names[k])),
                        dtype=int)

    def ranked_names(self, score: str = 'weighted') -> list[str]:
        return [self.feature_names[k] for k in self.ranking(score)]

    def rank_of(self, name: str, score: str = 'weighted') -> int:
        """0-based rank of a feature."""
        return self.ranked_names(score).index(name)

    def correlation_matrix(self, name: str) -> np.ndarray:
        """The ``(N, N)`` matrix of aligned correlations of one feature (1 on the diagonal)."""
        f = self.feature_names.index(name)
        n = len(self.demo_names)
        mat = np.eye(n)
        for k, (a, b) in enumerate(self.pairs):
            mat[a, b] = mat[b, a] = self.pair_correlation[k, f]
        return mat

    def table(self, score: str = 'weighted', *, top: int | None = None,
              selected: Sequence[str] = ()) -> str:
        """The ranked scores as a text table."""
        chosen = set(selected)
        width = max([len(n) for n in self.feature_names] + [7])
        lines = [f'{"rank":>4}  {"feature":<{width}}  {"weighted":>8}  {"corr":>6}  '
                 f'{"dtw":>6}  {"p_max":>8}  flags']
        for rank, k in enumerate(self.ranking(score)[:top]):
            name = self.feature_names[k]
            flags = ' '.join(f for f, on in (('selected', name in chosen),
                                             ('constant', bool(self.constant[k]))) if on)
            lines.append(f'{rank + 1:>4}  {name:<{width}}  {self.weighted[k]:>8.4f}  '
                         f'{self.correlation[k]:>6.3f}  {self.distance_normalized[k]:>6.3f}  '
                         f'{self.p_value[k]:>8.2e}  {flags}')
        return '\n'.join(lines)


class FeatureScorer:
    """The paper's feature scoring (module docstring), as an estimator.

    Args:
        band: Sakoe–Chiba radius for DTW: a fraction of the longer series (float) or samples
            (int), None for none.
        backend: DTW backend, a key of :data:`lfd_ros.core.dtw.BACKENDS`.
        normalize: map features to [0, 1] across the demonstrations first (the paper's skill
            maps); False if they already are.
        n_jobs: threads aligning pairs of demonstrations in parallel.
        alpha: significance level of the p-value warnings.
        min_duration: demonstrations shorter than this (s) get a warning.

    Raises:
        ChoiceError: an unknown DTW ``backend`` (a ``ValueError`` too).
        ArgumentError: ``n_jobs`` < 1 (a ``ValueError`` too).
    """

    def __init__(self, *, band: float | int | None = 0.1, backend: str = 'auto',
                 normalize: bool = True, n_jobs: int = 1, alpha: float = 0.05,
                 min_duration: float = 3.0) -> None:
        if backend not in BACKENDS:
            msg = f'unknown DTW backend {backend!r}; valid: {sorted(BACKENDS)}'
            raise ChoiceError(msg)
        if n_jobs < 1:
            msg = f'n_jobs must be >= 1, got {n_jobs}'
            raise ArgumentError(msg)
        self.band = band
        self.backend = backend
        self.normalize = normalize
        self.n_jobs = int(n_jobs)
        self.alpha = float(alpha)
        self.min_duration = float(min_duration)

    def fit(self, demos: Sequence[Demonstration]) -> Self:
        """Score every feature of ``demos`` (at least 2, the same robot and features): normalized,
        aligned by DTW pairwise, correlated.

        Raises:
            DemoError: inconsistent demonstrations (:func:`~lfd_ros.core.demo.check_consistent`).
            ScoringError: a demonstration with fewer than 3 samples.
        """
        check_consistent(demos, min_demos=2)
        names = demos[0].feature_names
        demos = [d if d.feature_names == names else d.select(names) for d in demos]
        demos, constant = self._normalized(demos)
        short = [d.name for d in demos if d.n_samples < 3]
        if short:
            msg = f'demonstration(s) {short} have fewer than 3 samples: nothing to correlate'
            raise ScoringError(msg)
        # normalized constant features are 0 everywhere: distance 0, r = 0, p = 1 without DTW
        live = ~constant if self.normalize else np.ones(len(names), dtype=bool)
        series = [np.ascontiguousarray(d.features[:, live].T) for d in demos]
        pairs = tuple(itertools.combinations(range(len(demos)), 2))
        pd, pr, pp = self._pair_scores(series, live, pairs)
        corr = pr.mean(axis=0)
        dist = pd.mean(axis=0)
        varying = dist[~constant] if (~constant).any() else dist
        lo, hi = float(varying.min()), float(varying.max())
        dnorm = (np.clip((dist - lo) / (hi - lo), 0.0, 1.0) if hi - lo > 0
                 else np.zeros_like(dist))
        weighted = corr * (1.0 - dnorm)
        weighted[constant] = 0.0
        corr[constant] = 0.0
        pmax = pp.max(axis=0)
        warnings = self._warnings(demos, names, weighted, constant, pmax)
        self.scores_ = FeatureScores(
            feature_names=names, demo_names=tuple(d.name for d in demos), pairs=pairs,
            correlation=corr, distance=dist, distance_normalized=dnorm, weighted=weighted,
            p_value=pmax, constant=constant, pair_correlation=pr, pair_distance=pd,
            pair_p_value=pp, warnings=tuple(warnings))
        self.demos_ = demos
        return self

    def _normalized(self, demos: list[Demonstration]) -> tuple[list[Demonstration], np.ndarray]:
        """The demonstrations normalized (``normalize``; else as they are) and which features
        are constant over all of them."""
        if self.normalize:
            norm = Normalizer().fit(demos)
            constant = norm.constant_.copy()
            demos = [norm.transform(d) for d in demos]
        else:
            hi = np.max([d.features.max(axis=0) for d in demos], axis=0)
            lo = np.min([d.features.min(axis=0) for d in demos], axis=0)
            constant = ~(hi - lo > 1e-6 + 1e-6 * np.maximum(np.abs(lo), np.abs(hi)))
        return demos, constant

    def _pair_scores(self, series: Sequence[np.ndarray], live: np.ndarray,
                     pairs: Sequence[tuple[int, int]]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The DTW distance, aligned correlation and its p-value of every feature (the
        ``live`` ones computed; the others 0, 0, 1) for each pair of ``series``:
        ``(n_pairs, n_features)`` each."""
        n_features = len(live)

        def one(pair: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            a, b = pair
            dist, r, p = np.zeros(n_features), np.zeros(n_features), np.ones(n_features)
            if live.any():
                res = dtw_batch(series[a], series[b], band=self.band, backend=self.backend)
                dist[live] = res.distances
                r[live], p[live] = aligned_correlation(series[a], series[b], res)
            return dist, r, p

        if self.n_jobs > 1 and len(pairs) > 1:
            with ThreadPoolExecutor(self.n_jobs) as pool:
                results = list(pool.map(one, pairs))
        else:
            results = [one(p) for p in pairs]
        return (np.array([r[0] for r in results]), np.array([r[1] for r in results]),
                np.array([r[2] for r in results]))

    def _warnings(self, demos: Sequence[Demonstration], names: Sequence[str],
                  weighted: np.ndarray, constant: np.ndarray, pmax: np.ndarray) -> list[str]:
        """Why the scores may mean little: short demonstrations, weak correlations among the
        top 10 features, only one pair."""
        warnings: list[str] = []
        shorts = [f'{d.name} ({d.duration:.1f} s)' for d in demos
                  if d.duration < self.min_duration]
        if shorts:
            warnings.append(f'demonstration(s) shorter than {self.min_duration:g} s: '
                            f'{", ".join(shorts)}; correlations may be irrelevant')
        order = sorted(range(len(names)), key=lambda k: (-weighted[k], names[k]))
        top = [k for k in order[:10] if not constant[k]]
        weak = [names[k] for k in top if pmax[k] > self.alpha]
        if weak:
            warnings.append(f'{len(weak)} of the top {len(top)} features have a pairwise '
                            f'Pearson p-value above {self.alpha:g} ({weak[:3]}...): the '
                            'demonstrations may be too short for the correlations to mean '
                            'anything')
        if len(demos) < 3:
            warnings.append(f'only {len(demos)} demonstrations: one pair to compare')
        return warnings


def score_features(demos: Sequence[Demonstration], *, band: float | int | None = 0.1,
                   backend: str = 'auto', n_jobs: int = 1) -> FeatureScores:
    """Score every feature of ``demos`` (see :class:`FeatureScorer`)."""
    return FeatureScorer(band=band, backend=backend, n_jobs=n_jobs).fit(demos).scores_
