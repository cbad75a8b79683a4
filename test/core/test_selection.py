"""lfd_ros.core.selection: the paper's T x best rule and the surrogate test with BH FDR."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_demos import known_answer_demos

from lfd_ros.core.errors import ScoringError
from lfd_ros.core.scoring import FeatureScorer
from lfd_ros.core.selection import (
    SELECTIONS,
    benjamini_hochberg,
    permutation_selection,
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
