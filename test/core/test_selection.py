"""lfd_ros.core.selection: the paper's T x best rule and the surrogate test with BH FDR, and
both made among candidate features."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_demos import known_answer_demos

from lfd_ros.core.errors import ScoringError
from lfd_ros.core.scoring import FeatureScorer
from lfd_ros.core.selection import (
    SELECTIONS,
    benjamini_hochberg,
    fdr_selection,
    permutation_selection,
    restrict_scoring,
    score_and_select,
    select_features,
    threshold_selection,
)


@pytest.fixture(scope='module')
def scorer() -> FeatureScorer:
    return FeatureScorer(band=0.1).fit(known_answer_demos(6, seed=3))


def test_threshold_rule(scorer: FeatureScorer) -> None:
    s = scorer.scores_
    sel = threshold_selection(s, threshold=0.9)
    best = s.weighted.max()
    expected = {n for n, v in zip(s.feature_names, s.weighted, strict=False) if v >= 0.9 * best}
    assert set(sel.features) == expected
    assert sel.features[0] == s.ranked_names()[0]
    assert 'noise' not in sel and 'still' not in sel
    assert len(threshold_selection(s, threshold=1.0).features) >= 1
    with pytest.raises(ScoringError, match='threshold'):
        threshold_selection(s, threshold=1.5)


def test_permutation_selects_template_not_noise(scorer: FeatureScorer) -> None:
    s = scorer.scores_
    sel = permutation_selection(s, scorer.demos_, q=0.05, n_surrogates=20, seed=0)
    assert {'warped', 'offset'} <= set(sel.features)
    assert not {'noise', 'walk', 'still'} & set(sel.features)
    k_noise = s.feature_names.index('noise')
    # alignment alone makes noise look correlated; the surrogates go through it too
    assert s.correlation[k_noise] > 0.5 and sel.p_values[k_noise] > 0.05
    assert sel.p_values[s.feature_names.index('still')] == 1.0
    again = permutation_selection(s, scorer.demos_, q=0.05, n_surrogates=20, seed=0, n_jobs=2)
    np.testing.assert_array_equal(again.p_values, sel.p_values)  # seeded, thread-independent
    ring = permutation_selection(s, scorer.demos_, q=0.05, n_surrogates=20, seed=0,
                                 pairs='ring')
    assert {'warped', 'offset'} <= set(ring.features) and 'noise' not in ring


def test_benjamini_hochberg_known_case() -> None:
    p = np.array([0.01, 0.04, 0.03, 0.005, 0.5])
    # sorted 0.005 0.01 0.03 0.04 0.5 vs 0.01 0.02 0.03 0.04 0.05 at q = 0.05: first four
    np.testing.assert_array_equal(benjamini_hochberg(p, 0.05), [True, True, True, True, False])
    np.testing.assert_array_equal(benjamini_hochberg(np.array([0.2, 0.3]), 0.05),
                                  [False, False])


def test_dispatch(scorer: FeatureScorer) -> None:
    assert SELECTIONS == ('threshold', 'permutation')
    a = select_features(scorer.scores_, method='threshold', threshold=0.0)
    assert a.threshold == 0.9
    with pytest.raises(ValueError, match='valid'):
        select_features(scorer.scores_, method='magic')
    with pytest.raises(ScoringError, match='needs the demonstrations'):
        select_features(scorer.scores_, method='permutation')


# -- a selection made among candidates (the features the robot in use streams) ----------------

def test_threshold_among_candidates_against_the_rule_by_hand(scorer: FeatureScorer) -> None:
    s = scorer.scores_
    assert threshold_selection(s, among=s.feature_names) == threshold_selection(s)
    among = {'offset', 'noise', 'walk', 'still'}            # the two warped ones absent
    sel = threshold_selection(s, threshold=0.9, among=among)
    values = dict(zip(s.feature_names, s.weighted, strict=True))
    best = max(among, key=lambda n: values[n])
    assert sel.features[0] == best == 'offset'
    assert set(sel.features) == {n for n in among if values[n] >= 0.9 * values[best]}
    assert set(sel.features) <= among
    with pytest.raises(ScoringError, match='none of the 6 scored features'):
        threshold_selection(s, among={'joint/R_GRIPPER/position'})


def test_fdr_among_candidates_is_bh_over_their_p_values(scorer: FeatureScorer) -> None:
    s = scorer.scores_
    full = permutation_selection(s, scorer.demos_, q=0.05, n_surrogates=20, seed=0)
    assert fdr_selection(s, full) == full                   # the same rule, no restriction
    among = ('warped_noisy', 'offset', 'noise', 'still')
    sel = fdr_selection(s, full, among=among)
    k = [s.feature_names.index(n) for n in among]
    reject = benjamini_hochberg(full.p_values[k], 0.05) & ~s.constant[k]
    assert set(sel.features) == {n for n, r in zip(among, reject, strict=True) if r}
    assert {'warped_noisy', 'offset'} <= set(sel.features) and 'warped' not in sel
    np.testing.assert_array_equal(sel.p_values, full.p_values)
    with pytest.raises(ScoringError, match='no p-values'):
        fdr_selection(s, threshold_selection(s))


def test_restrict_scoring_warns_and_reselects_both_methods() -> None:
    result = score_and_select(known_answer_demos(6, seed=3), n_surrogates=20, seed=0)
    assert result.selection.features[0] in ('warped', 'warped_noisy')
    assert restrict_scoring(result, result.scores.feature_names).warnings == result.warnings
    among = ('offset', 'noise', 'walk', 'still', 'joint/NOT_RECORDED/position')
    got = restrict_scoring(result, among)
    assert got.scores is result.scores                      # the ranking is kept whole
    assert got.selection.features[0] == 'offset' and set(got.selection.features) <= set(among)
    assert got.other is not None and got.other.method == 'permutation'
    assert set(got.other.features) <= set(among) and 'offset' in got.other
    warning = got.warnings[-1]
    absent = [f for f in result.selection.features if f not in among]
    assert warning.startswith(f'the threshold selection named {len(absent)} feature(s)')
    assert all(f in warning for f in absent)
    assert warning.endswith('selected among the 4 candidates scored instead: '
                            + ', '.join(got.selection.features))
    with pytest.raises(ScoringError, match='candidates'):
        restrict_scoring(result, ('joint/R_GRIPPER/position',))
