"""lfd_ros.core.scoring on synthetic features with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from synthetic_demos import known_answer_demos

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dtw import c_available, dtw_batch
from lfd_ros.core.errors import DemoError
from lfd_ros.core.scoring import FeatureScorer, aligned_correlation, score_features


@pytest.fixture(scope='module')
def scored() -> FeatureScorer:
    return FeatureScorer(band=0.1).fit(known_answer_demos(5, seed=1))


def test_known_answers(scored: FeatureScorer) -> None:
    s = scored.scores_
    ranked = s.ranked_names()
    # the template under time warps and under a time offset score high, and top the ranking
    assert set(ranked[:3]) == {'warped', 'warped_noisy', 'offset'}
    for name in ['warped', 'warped_noisy', 'offset']:
        k = s.feature_names.index(name)
        assert s.correlation[k] > 0.95 and s.weighted[k] > 0.85, name
        assert s.p_value[k] < 1e-6
    # noise and independent random walks score far lower; the still joint scores 0
    for name in ['noise', 'walk']:
        k = s.feature_names.index(name)
        assert s.weighted[k] < 0.6, name
    k = s.feature_names.index('still')
    assert s.constant[k] and not s.constant[s.feature_names.index('noise')]
    assert s.weighted[k] == 0.0 and s.correlation[k] == 0.0
    assert ranked[-1] in {'still', 'walk'}
    # formula: S = C (1 - d~), d~ min-max over the non-constant features
    var = ~s.constant
    dn = (s.distance - s.distance[var].min()) / np.ptp(s.distance[var])
    np.testing.assert_allclose(s.distance_normalized[var], dn[var])
    np.testing.assert_allclose(s.weighted[var], (s.correlation * (1 - dn))[var])
    np.testing.assert_allclose(s.correlation[var], s.pair_correlation.mean(axis=0)[var])


def test_offset_needs_the_alignment() -> None:
    demos = known_answer_demos(5, seed=2)
    aligned = FeatureScorer(band=0.1).fit(demos).scores_
    rigid = FeatureScorer(band=0).fit([d.select(['offset', 'noise']) for d in demos]).scores_
    k = aligned.feature_names.index('offset')
    assert aligned.correlation[k] > rigid.correlation[rigid.feature_names.index('offset')]
    assert aligned.correlation[k] > 0.95


def test_correlation_matrix_and_table(scored: FeatureScorer) -> None:
    s = scored.scores_
    mat = s.correlation_matrix('warped')
    assert mat.shape == (5, 5)
    np.testing.assert_allclose(mat, mat.T)
    np.testing.assert_allclose(np.diag(mat), 1.0)
    off = mat[~np.eye(5, dtype=bool)]
    assert off.mean() == pytest.approx(s.correlation[s.feature_names.index('warped')])
    table = s.table(selected=['warped'])
    assert 'warped' in table and 'selected' in table and 'constant' in table
    assert len(table.splitlines()) == 1 + len(s.feature_names)


@pytest.mark.parametrize('backend', ['numpy', 'c', 'dtaidistance'])
def test_aligned_correlation_matches_scipy(backend: str) -> None:
    if backend == 'c' and not c_available():
        pytest.skip('no C compiler')
    rng = np.random.default_rng(0)
    X, Y = rng.standard_normal((4, 60)) + 5.0, rng.standard_normal((4, 50))
    X[3] = 2.0 + 1e-3 * np.sin(np.arange(60))  # small variance on a large offset
    res = dtw_batch(X, Y, band=0.2, backend=backend)
    assert (res.moments is not None) == (backend == 'c')
    r, p = aligned_correlation(X, Y, res)
    for f in range(4):
        path = res.path(f)
        ref = stats.pearsonr(X[f, path[:, 0]], Y[f, path[:, 1]])
        assert r[f] == pytest.approx(ref.statistic, abs=1e-10)
        assert p[f] == pytest.approx(ref.pvalue, rel=1e-6, abs=1e-300)


def test_backends_agree(scored: FeatureScorer) -> None:
    pytest.importorskip('dtaidistance')
    demos = known_answer_demos(3, seed=4)
    a = score_features(demos, backend='numpy')
    b = score_features(demos, backend='dtaidistance', n_jobs=2)
    np.testing.assert_allclose(a.distance, b.distance, rtol=1e-9)
    np.testing.assert_allclose(a.correlation, b.correlation, atol=0.02)  # ties may differ
    c = score_features(demos, backend='auto', n_jobs=2)  # c (if compiled) or numpy: same paths
    np.testing.assert_allclose(a.distance, c.distance, rtol=1e-12)
    np.testing.assert_allclose(a.correlation, c.correlation, rtol=1e-12)


def test_short_demos_warn() -> None:
    rng = np.random.default_rng(1)
    demos = [Demonstration(name=f'd{k}', task='t', robot='r', t=np.arange(8) / 10.0,
                           features=rng.standard_normal((8, 2)), feature_names=('a', 'b'))
             for k in range(3)]
    s = score_features(demos)
    assert any('shorter than' in w for w in s.warnings)
    assert any('p-value above 0.05' in w for w in s.warnings)


def test_bad_input_errors() -> None:
    demos = known_answer_demos(2, seed=0)
    with pytest.raises(DemoError, match='at least 2'):
        score_features(demos[:1])
    other = Demonstration(name='x', task='synthetic', robot='other', t=demos[1].t,
                          features=demos[1].features, feature_names=demos[1].feature_names)
    with pytest.raises(DemoError, match='different robots'):
        score_features([demos[0], other])
    bad = demos[1].features.copy()
    bad[3, 2] = np.nan
    nan = Demonstration(name='n', task='synthetic', robot='synthetic', t=demos[1].t,
                        features=bad, feature_names=demos[1].feature_names)
    with pytest.raises(DemoError, match="NaN.*'offset'"):
        score_features([demos[0], nan])
    with pytest.raises(DemoError, match='lacks'):
        score_features([demos[0], demos[1].select(['warped', 'noise'])])
    with pytest.raises(ValueError, match='valid'):
        FeatureScorer(backend='cuda')


def test_constant_features_skipped_exactly() -> None:
    demos = known_answer_demos(3, seed=5)
    a = FeatureScorer(band=0.1).fit(demos).scores_
    aligned = [x.features for x in FeatureScorer().fit(demos).demos_]
    b = FeatureScorer(band=0.1, normalize=False).fit(
        [d.with_features(f) for d, f in zip(demos, aligned, strict=False)]
    ).scores_  # same normalized data, every feature aligned
    np.testing.assert_allclose(a.distance, b.distance, atol=1e-12)
    np.testing.assert_allclose(a.correlation, b.correlation, atol=1e-12)
    np.testing.assert_allclose(a.weighted, b.weighted, atol=1e-12)
    k = a.feature_names.index('still')
    assert a.constant[k] and (a.pair_p_value[:, k] == 1.0).all()
