"""Plots of feature scoring (figures of sec. III-B of the paper), written to files.

- :func:`plot_skill_map`: normalized features x time of one demonstration, as a heatmap (the
  paper's skill maps), ground-truth phase boundaries drawn as vertical lines;
- :func:`plot_correlation_matrices`: the trial x trial correlation matrix of each chosen feature;
- :func:`plot_score_histograms`: histograms of the plain (correlation) and weighted scores.

Only the Agg back end is used; no window opens.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from lfd_ros.core.demo import Demonstration  # noqa: E402
from lfd_ros.core.scoring import FeatureScores  # noqa: E402


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches='tight')
    plt.close(fig)
    return path


def plot_skill_map(demo: Demonstration, path: str | Path, *,
                   features: Sequence[str] | None = None, max_features: int = 60) -> Path:
    """Heatmap of ``demo``'s (normalized) features over time; rows in ``features`` order."""
    names = list(features) if features is not None else list(demo.feature_names)
    names = names[:max_features]
    x = demo.select(names).features.T
    fig, ax = plt.subplots(figsize=(10, 0.18 * len(names) + 1.5))
    extent = (float(demo.t[0]), float(demo.t[-1]), len(names) - 0.5, -0.5)
    im = ax.imshow(x, aspect='auto', cmap='viridis', vmin=0.0, vmax=1.0, extent=extent,
                   interpolation='nearest')
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=6)
    ax.set_xlabel('time (s)')
    ax.set_title(f'skill map: {demo.name}')
    for b in demo.phase_boundaries():
        ax.axvline(float(demo.t[b]), color='white', lw=0.8, ls='--')
    fig.colorbar(im, ax=ax, label='normalized value')
    return _save(fig, path)


def plot_correlation_matrices(scores: FeatureScores, features: Sequence[str],
                              path: str | Path) -> Path:
    """One trial x trial aligned-correlation matrix per feature in ``features``."""
    feats = list(features)[:16] or scores.ranked_names()[:1]
    cols = min(4, len(feats))
    rows = math.ceil(len(feats) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.ravel()[len(feats):]:
        ax.axis('off')
    im = None
    for ax, name in zip(axes.ravel(), feats, strict=False):
        im = ax.imshow(scores.correlation_matrix(name), vmin=-1.0, vmax=1.0, cmap='coolwarm')
        ax.set_title(name, fontsize=7)
        n = len(scores.demo_names)
        ax.set_xticks(range(n))
        ax.set_yticks(range(n))
        ax.tick_params(labelsize=5)
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label='Pearson r (aligned)')
    fig.suptitle('correlation matrices of the chosen features')
    return _save(fig, path)


def plot_score_histograms(scores: FeatureScores, path: str | Path, *, bins: int = 30) -> Path:
    """Histograms of the plain and the weighted scores over every non-constant feature."""
    keep = ~scores.constant
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for ax, values, title in ((axes[0], scores.correlation[keep], 'correlation (plain)'),
                              (axes[1], scores.weighted[keep], 'weighted by DTW distance')):
        ax.hist(values, bins=bins, range=(min(-0.1, float(np.min(values, initial=0))), 1.0),
                color='tab:blue', edgecolor='black')
        ax.set_title(title)
        ax.set_xlabel('score')
    axes[0].set_ylabel('features')
    return _save(fig, path)


def write_scoring_plots(scores: FeatureScores, demos: Sequence[Demonstration],
                        selected: Sequence[str], out_dir: str | Path) -> list[Path]:
    """Every scoring plot into ``out_dir``: skill maps, correlation matrices, histograms."""
    out = Path(out_dir)
    ranked = scores.ranked_names()
    written = [plot_score_histograms(scores, out / 'score_histograms.png'),
               plot_correlation_matrices(scores, selected, out / 'correlation_matrices.png')]
    for demo in demos:
        written.append(plot_skill_map(demo, out / f'skill_map_{demo.name}.png', features=ranked))
    return written
