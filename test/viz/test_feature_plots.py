"""lfd_ros.viz.feature_plots: every plot is written as a PNG of the expected size."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
from synthetic_demos import known_answer_demos

from lfd_ros.core.scoring import FeatureScorer
from lfd_ros.viz.feature_plots import (
    plot_correlation_matrices,
    plot_score_histograms,
    plot_skill_map,
    write_scoring_plots,
)


def test_plots_written(tmp_path: Path) -> None:
    scorer = FeatureScorer(band=0.1).fit(known_answer_demos(3, seed=0, duration=(2.0, 3.0)))
    s = scorer.scores_
    a = plot_skill_map(scorer.demos_[0], tmp_path / 'map.png', features=s.ranked_names())
    b = plot_correlation_matrices(s, ['warped', 'noise'], tmp_path / 'sub' / 'corr.png')
    c = plot_score_histograms(s, tmp_path / 'hist.png')
    for p in (a, b, c):
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 200
    files = write_scoring_plots(s, scorer.demos_, ['warped'], tmp_path / 'all')
    assert len(files) == 2 + 3 and all(f.exists() for f in files)
