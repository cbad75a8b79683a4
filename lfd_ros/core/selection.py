r"""Feature selection from :class:`~lfd_ros.core.scoring.FeatureScores`.

Two rules (:data:`SELECTIONS`):

``threshold`` — the paper's rule (sec. III-B of [1]_): the best feature :math:`F` and every
feature whose score reaches :math:`T` times the best,

.. math:: \mathcal{S} = \{F\} \cup \{f : S_f \ge T\, S_F\}, \qquad T = 0.9.

``permutation`` — beyond the paper (its future work asks for a selection without a hand-set
threshold): a surrogate test of each feature's across-trial similarity. The statistic is the mean
aligned correlation :math:`C_f` over the pairs of demonstrations (all of them, or the ring
:math:`(a, a+1 \bmod N)`), at a reduced rate (``test_rate``, block means). Surrogates circularly
shift feature :math:`f` of the second demonstration of each pair by a random lag in
:math:`[0.1\,n, 0.9\,n]` — which keeps its amplitude distribution and autocorrelation but
breaks its timing — and go through *the same* DTW alignment, so the null includes what
alignment alone adds to a correlation [2]_. From :math:`B` surrogate statistics with mean
:math:`\mu_f` and standard deviation :math:`\sigma_f`, the one-sided p-value is the tail of the
normal predictive distribution (Student's t with :math:`B-1` degrees of freedom, a mean of
:math:`N` correlations being close to normal),

.. math:: p_f = 1 - F_{t, B-1}\!\left(\frac{C_f - \mu_f}{\sigma_f\sqrt{1 + 1/B}}\right),

which resolves p-values far below :math:`1/(B+1)` with few surrogates (the empirical
:math:`(1 + \#\{C^{(b)}_f \ge C_f\})/(B + 1)` is reported too), and the
features kept are those the Benjamini–Hochberg procedure [3]_ rejects at false discovery rate
:math:`q`: with sorted p-values :math:`p_{(1)} \le \dots \le p_{(m)}`, every :math:`f` with
:math:`p_f \le p_{(k^*)}`, :math:`k^* = \max\{k : p_{(k)} \le k q / m\}`.

References
----------
.. [1] "Task learning through teleoperation" (this project's paper, ../shared/paper), sec. III-B.
.. [2] T. Schreiber and A. Schmitz, "Surrogate time series", Physica D 142, 2000.
.. [3] Y. Benjamini and Y. Hochberg, "Controlling the false discovery rate", J. R. Stat. Soc. B
   57(1), 1995.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

# scipy.special, not scipy.stats: 0.4 s less CPU in every start of a node that scores
from scipy.special import stdtr

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dtw import dtw_batch
from lfd_ros.core.errors import ChoiceError, ScoringError
from lfd_ros.core.scoring import FeatureScores, aligned_correlation

SELECTIONS = ('threshold', 'permutation')
DEFAULT_T = 0.9
DEFAULT_Q = 0.05


@dataclass(frozen=True)
class Selection:
    """Selected features, best first, and how they were chosen."""

    method: str
    threshold: float  # T for "threshold", q for "permutation"
    features: tuple[str, ...]
    score: str = 'weighted'
    p_values: np.ndarray | None = None       # permutation: per feature (scores order)
    p_empirical: np.ndarray | None = None
    statistic: np.ndarray | None = None      # permutation: observed ring correlation

    def __contains__(self, name: object) -> bool:
        return name in self.features


def _among(scores: FeatureScores, among: Collection[str] | None) -> np.ndarray:
    """Boolean mask of the scored features that are in ``among`` (None: all of them).

    Raises:
        ScoringError: none of them is.
    """
    names = scores.feature_names
    mask = np.array([among is None or n in among for n in names], dtype=bool)
    if not mask.any():
        msg = (f'none of the {len(names)} scored features (e.g. {list(names[:3])}) is among '
               f'the {len(among or ())} candidates (e.g. {sorted(among or ())[:3]})')
        raise ScoringError(msg)
    return mask


def threshold_selection(scores: FeatureScores, *, threshold: float = DEFAULT_T,
                        score: str = 'weighted',
                        among: Collection[str] | None = None) -> Selection:
    """The paper's rule: best feature plus those scoring at least ``threshold`` x the best;
    with ``among``, the rule applied to those features only (the best of them, ...).

    Raises:
        ScoringError: ``threshold`` outside (0, 1], or no scored feature ``among`` those given.
    """
    if not 0.0 < threshold <= 1.0:
        msg = f'threshold T must be in (0, 1], got {threshold}'
        raise ScoringError(msg)
    values = scores.values(score)
    mask = _among(scores, among)
    order = [int(k) for k in scores.ranking(score) if mask[k]]
    best = float(values[order[0]])
    chosen = [int(order[0])]
    if best > 0:
        chosen += [int(k) for k in order[1:] if values[k] >= threshold * best]
    return Selection(method='threshold', threshold=float(threshold),
                     features=tuple(scores.feature_names[k] for k in chosen), score=score)


def benjamini_hochberg(p: np.ndarray, q: float) -> np.ndarray:
    """Boolean mask of the hypotheses rejected at false discovery rate ``q``."""
    p = np.asarray(p, dtype=float)
    m = len(p)
    if m == 0:
        return np.zeros(0, dtype=bool)
    order = np.argsort(p, kind='stable')
    below = p[order] <= q * np.arange(1, m + 1) / m
    reject = np.zeros(m, dtype=bool)
    if below.any():
        kmax = int(np.flatnonzero(below).max())
        reject[order[:kmax + 1]] = True
    return reject


def _decimate(x: np.ndarray, factor: int) -> np.ndarray:
    """Block means of ``factor`` samples along the first axis (``(n, d)``)."""
    if factor <= 1:
        return x
    n = (len(x) // factor) * factor
    if n == 0:
        return x[:1]
    result: np.ndarray = x[:n].reshape(n // factor, factor, -1).mean(axis=1)
    return result


def _check_test(q: float, n_surrogates: int, n_demos: int) -> None:
    """Refuse the permutation test's arguments out of range (ScoringError)."""
    if not 0.0 < q < 1.0:
        msg = f'FDR level q must be in (0, 1), got {q}'
        raise ScoringError(msg)
    if n_surrogates < 2:
        msg = f'n_surrogates must be >= 2, got {n_surrogates}'
        raise ScoringError(msg)
    if n_demos < 2:
        msg = f'{n_demos} demonstration(s): the permutation test needs at least 2'
        raise ScoringError(msg)


def _test_series(demos: Sequence[Demonstration], names: Sequence[str],
                 test_rate: float) -> list[np.ndarray]:
    """Each demonstration's features ``names``, decimated to about ``test_rate`` Hz, as
    ``(d, n)`` (refused: one has fewer than 10 samples then)."""
    series = []
    for demo in demos:
        x = demo.features if demo.feature_names == names else demo.select(names).features
        factor = max(1, int(round(demo.rate / test_rate))) if demo.rate > 0 else 1
        series.append(np.ascontiguousarray(_decimate(x, factor).T))  # (d, n)
    short = [demo.name for demo, s in zip(demos, series, strict=False) if s.shape[1] < 10]
    if short:
        msg = (f'demonstration(s) {short} have fewer than 10 samples at {test_rate:g} Hz: '
               'too short for the permutation test')
        raise ScoringError(msg)
    return series


def _pair_statistics(xa: np.ndarray, xb: np.ndarray, shifts: np.ndarray, *,
                     band: float | int | None, backend: str) -> tuple[np.ndarray, np.ndarray]:
    """The aligned correlation of each feature of a pair ``(d, n_a)``, ``(d, n_b)``, and of
    each of its ``B`` surrogates (``xb`` rolled by ``shifts``, ``(d, B)``): ``(d,)``,
    ``(d, B)``."""
    d, B = shifts.shape
    res = dtw_batch(xa, xb, band=band, backend=backend)
    r, _ = aligned_correlation(xa, xb, res)
    m = xb.shape[1]
    cols = (np.arange(m)[None, None, :] - shifts[:, :, None]) % m  # roll
    surr = np.take_along_axis(np.broadcast_to(xb[:, None, :], (d, B, m)), cols, axis=2)
    big_a = np.ascontiguousarray(np.broadcast_to(xa[:, None, :], (d, B, xa.shape[1]))
                                 ).reshape(d * B, -1)
    big_b = np.ascontiguousarray(surr).reshape(d * B, m)
    res_s = dtw_batch(big_a, big_b, band=band, backend=backend)
    rs, _ = aligned_correlation(big_a, big_b, res_s)
    return r, rs.reshape(d, B)


def _p_values(observed: np.ndarray, null: np.ndarray,
              constant: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The p-value of each feature's statistic against its ``B`` surrogates' (``null``,
    ``(d, B)``: a t test on their mean and deviation; 1 for a constant feature) and the
    empirical p-value."""
    B = null.shape[1]
    mu = null.mean(axis=1)
    sd = null.std(axis=1, ddof=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        z = (observed - mu) / (sd * np.sqrt(1.0 + 1.0 / B))
    # Student's t survival function, stdtr(df, -z) = scipy.stats.t.sf(z, df)
    p = np.where(sd > 1e-12, stdtr(B - 1, -z), np.where(observed > mu + 1e-12, 0.0, 1.0))
    p = np.where(constant, 1.0, p)
    p_emp = (1.0 + (null >= observed[:, None]).sum(axis=1)) / (B + 1.0)
    return p, p_emp


def permutation_selection(scores: FeatureScores, demos: Sequence[Demonstration], *,
                          q: float = DEFAULT_Q, n_surrogates: int = 20,
                          test_rate: float = 10.0, band: float | int | None = 0.1,
                          seed: int | np.random.Generator | None = 0,
                          backend: str = 'auto', score: str = 'weighted',
                          pairs: str = 'all', n_jobs: int = 1) -> Selection:
    """Surrogate test with Benjamini–Hochberg FDR control (module docstring).

    ``demos`` are the (normalized) demonstrations that were scored, in the same order;
    ``pairs``: every pair of them (``'all'``) or the ring ``(a, a+1 mod N)`` (``'ring'``, N
    pairs: cheaper, less powerful); ``n_jobs`` threads align pairs in parallel.

    Raises:
        ScoringError: ``q`` outside (0, 1), fewer than 2 surrogates or 2 demonstrations, a
            demonstration too short for the test, or ``pairs`` other than 'all' and 'ring'.
    """
    _check_test(q, n_surrogates, len(demos))
    rng = np.random.default_rng(seed)
    names = scores.feature_names
    d = len(names)
    series = _test_series(demos, names, test_rate)
    n = len(series)
    if pairs not in ('all', 'ring'):
        msg = f'pairs must be "all" or "ring", got {pairs!r}'
        raise ScoringError(msg)
    if pairs == 'all' or n == 2:
        pair_list = list(itertools.combinations(range(n), 2))
    else:
        pair_list = [(a, (a + 1) % n) for a in range(n)]
    B = int(n_surrogates)
    # the surrogates' shifts are drawn up front, so the result does not depend on n_jobs
    shifts_of = {pair: rng.integers(max(1, int(0.1 * series[pair[1]].shape[1])),
                                    max(2, int(0.9 * series[pair[1]].shape[1]) + 1),
                                    size=(d, B)) for pair in pair_list}

    def one(pair: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        return _pair_statistics(series[pair[0]], series[pair[1]], shifts_of[pair],
                                band=band, backend=backend)

    if n_jobs > 1 and len(pair_list) > 1:
        with ThreadPoolExecutor(n_jobs) as pool:
            results = list(pool.map(one, pair_list))
    else:
        results = [one(pair) for pair in pair_list]
    observed = np.mean([r for r, _ in results], axis=0)
    null = np.mean([rs for _, rs in results], axis=0)
    p, p_emp = _p_values(observed, null, scores.constant)
    return fdr_selection(scores, Selection(method='permutation', threshold=float(q),
                                           features=(), score=score, p_values=p,
                                           p_empirical=p_emp, statistic=observed))


def fdr_selection(scores: FeatureScores, test: Selection, *,
                  among: Collection[str] | None = None) -> Selection:
    """The features the Benjamini–Hochberg procedure rejects at ``test.threshold`` (q) from
    the permutation test's p-values ``test.p_values`` (scores order), best first; with
    ``among``, the procedure over those features' p-values only.

    Raises:
        ScoringError: ``test`` has no p-values, or no scored feature is ``among`` those given.
    """
    if test.p_values is None:
        msg = f'the {test.method} selection has no p-values: the FDR rule needs them'
        raise ScoringError(msg)
    names = scores.feature_names
    mask = _among(scores, among)
    reject = np.zeros(len(names), dtype=bool)
    reject[mask] = benjamini_hochberg(test.p_values[mask], test.threshold)
    reject &= ~scores.constant
    values = scores.values(test.score)
    chosen = sorted(np.flatnonzero(reject), key=lambda k: (-values[k], names[k]))
    return replace(test, method='permutation', features=tuple(names[k] for k in chosen))


def select_features(scores: FeatureScores, demos: Sequence[Demonstration] | None = None, *,
                    method: str = 'threshold', threshold: float | None = None,
                    seed: int | np.random.Generator | None = 0,
                    score: str = 'weighted', **kwargs: object) -> Selection:
    """Select by ``method`` (a key of :data:`SELECTIONS`); ``threshold`` is T or q (None:
    0.9 or 0.05).

    Raises:
        ChoiceError: an unknown ``method`` (the message lists the valid ones; a ``ValueError``
            too).
        ScoringError: 'permutation' without the demonstrations, or the selection's own checks.
    """
    if method == 'threshold':
        return threshold_selection(scores, threshold=threshold or DEFAULT_T,
                                   score=score)
    if method == 'permutation':
        if demos is None:
            msg = 'the permutation selection needs the demonstrations'
            raise ScoringError(msg)
        return permutation_selection(scores, demos, q=threshold or DEFAULT_Q,
                                     seed=seed, score=score, **kwargs)  # type: ignore[arg-type]
    msg = f'unknown selection method {method!r}; valid: {list(SELECTIONS)}'
    raise ChoiceError(msg)


@dataclass(frozen=True)
class TaskScoring:
    """Scores of a task's features, the selection by the chosen method and by the other one."""

    scores: FeatureScores
    selection: Selection
    other: Selection | None
    warnings: tuple[str, ...]


def score_and_select(demos: Sequence[Demonstration], *, method: str = 'threshold',
                     threshold: float | None = None, band: float | int | None = 0.1,
                     n_jobs: int = 1, both: bool = True, n_surrogates: int = 20,
                     seed: int | np.random.Generator | None = 0,
                     backend: str = 'auto') -> TaskScoring:
    """Score ``demos`` (:class:`~lfd_ros.core.scoring.FeatureScorer`) and select features.

    ``method`` chooses :attr:`TaskScoring.selection`; with ``both`` the other method is run too
    (``threshold`` then means T or q only for ``method``; the other uses its default).

    Raises:
        ChoiceError: an unknown ``method`` (the message lists the valid ones; a ``ValueError``
            too).
        ScoringError: the scoring's or the selection's checks (too few or too short demonstrations,
            a bad threshold).
    """
    from lfd_ros.core.scoring import FeatureScorer
    if method not in SELECTIONS:
        msg = f'unknown selection method {method!r}; valid: {list(SELECTIONS)}'
        raise ChoiceError(msg)
    scorer = FeatureScorer(band=band, n_jobs=n_jobs, backend=backend).fit(demos)
    scores = scorer.scores_

    def run(name: str, value: float | None) -> Selection:
        if name == 'threshold':
            return threshold_selection(scores, threshold=value or DEFAULT_T)
        return permutation_selection(scores, scorer.demos_, q=value or DEFAULT_Q, band=band,
                                     n_surrogates=n_surrogates, seed=seed, backend=backend,
                                     n_jobs=n_jobs)

    selection = run(method, threshold)
    other = None
    if both:
        other = run([m for m in SELECTIONS if m != method][0], None)
    warnings = list(scores.warnings)
    if (method == 'permutation' or both) and len(demos) < 5:
        warnings.append(f'the permutation selection has little power with {len(demos)} '
                        'demonstrations (5 or more advised): features with few long events, '
                        'like the gripper, may be missed')
    return TaskScoring(scores=scores, selection=selection, other=other,
                       warnings=tuple(warnings))


def restrict_scoring(result: TaskScoring, candidates: Collection[str]) -> TaskScoring:
    """``result`` with each selection made again among ``candidates`` only, e.g. the features
    the robot in use streams when the demonstrations scored were recorded on another robot.

    The rule of each selection is applied to the candidates' scores as if the others had not
    been recorded: the threshold rule takes the best candidate and those reaching T times its
    score; the permutation rule runs the Benjamini–Hochberg procedure over the candidates'
    p-values. The scores themselves (the ranking) are kept whole. A warning names the selected
    features that are not candidates, and what was selected instead.

    Raises:
        ScoringError: no scored feature is a candidate.
    """
    wanted = set(candidates)

    def again(sel: Selection) -> Selection:
        if sel.method == 'threshold':
            return threshold_selection(result.scores, threshold=sel.threshold, score=sel.score,
                                       among=wanted)
        return fdr_selection(result.scores, sel, among=wanted)

    selection = again(result.selection)
    other = again(result.other) if result.other is not None else None
    warnings = list(result.warnings)
    absent = [f for f in result.selection.features if f not in wanted]
    if absent:
        warnings.append(f'the {result.selection.method} selection named {len(absent)} '
                        f'feature(s) that are not candidates: {", ".join(absent)}; '
                        'selected among the '
                        f'{int(_among(result.scores, wanted).sum())} candidates scored instead: '
                        f'{", ".join(selection.features) or "none"}')
    return TaskScoring(scores=result.scores, selection=selection, other=other,
                       warnings=tuple(warnings))
