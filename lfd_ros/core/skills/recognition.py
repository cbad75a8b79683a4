r"""Task recognition: DTW nearest neighbour over the selected features.

Each known task keeps templates (feature windows of its demonstrations). A query window is
z-scored with the statistics of each template, and its DTW distance (per sample and feature,
:mod:`lfd_ros.core.dtw`, summed over features) to every template is computed. The score of a
task is its best (smallest) distance; the confidence is
:math:`c = \exp(-d_{best} / s)` with scale ``s``, and the query is *unknown* when
:math:`c` is below ``threshold``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Self

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dtw import dtw_batch
from lfd_ros.core.skills.errors import SkillError

FloatArray = NDArray[np.float64]


def resample(x: FloatArray, n: int) -> FloatArray:
    if x.shape[0] == n:
        return x
    src = np.linspace(0, 1, x.shape[0])
    dst = np.linspace(0, 1, n)
    return np.column_stack([np.interp(dst, src, x[:, j]) for j in range(x.shape[1])])


def window_distance(query: FloatArray, template: FloatArray, *, length: int = 100,
                    band: float = 0.2) -> float:
    mean, std = template.mean(axis=0), template.std(axis=0) + 1e-6
    q = resample((query - mean) / std, length)
    t = resample((template - mean) / std, length)
    res = dtw_batch(q.T, t.T, band=band)
    return float(np.sqrt(np.sum(np.asarray(res.distances) ** 2)) / np.sqrt(length * q.shape[1]))


class TaskRecognizer:
    """``TaskRecognizer(threshold=0.5).fit({task: [templates]}).predict(window)``."""

    def __init__(self, *, threshold: float = 0.5, scale: float = 0.5, length: int = 100) -> None:
        if not 0.0 <= threshold <= 1.0:
            msg = f'threshold must be in [0, 1], got {threshold}'
            raise SkillError(msg)
        self.threshold = threshold
        self.scale = scale
        self.length = length

    def fit(self, templates: Mapping[str, Sequence[FloatArray]]) -> Self:
        self.templates_ = {k: [np.asarray(t, dtype=float) for t in v]
                           for k, v in templates.items() if len(v)}
        if not self.templates_:
            msg = 'no task with templates in the library'
            raise SkillError(msg)
        return self

    def predict(self, window: FloatArray) -> tuple[str | None, float, dict[str, float]]:
        """(task or None when unknown, confidence, {task: best distance})."""
        w = np.asarray(window, dtype=float)
        if w.ndim != 2 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            msg = f'the window must be finite samples x features, got shape {w.shape}'
            raise SkillError(msg)
        scores = {}
        for task, temps in self.templates_.items():
            if temps[0].shape[1] != w.shape[1]:
                continue
            scores[task] = min(window_distance(w, t, length=self.length) for t in temps)
        if not scores:
            msg = f'no task has templates with {w.shape[1]} features'
            raise SkillError(msg)
        best = min(scores, key=scores.__getitem__)
        conf = float(np.exp(-scores[best] / self.scale))
        return (best if conf >= self.threshold else None), conf, scores
