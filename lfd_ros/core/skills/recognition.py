r"""Task recognition: DTW nearest neighbour over the selected features.

Each known task keeps templates (windows of its demonstrations over the task's own features:
its feature selection, stored with the task). A query window (with its feature names: the
columns each task compares are picked from it by name) is
z-scored with the statistics of each template, and its DTW distance (per sample and feature,
:mod:`lfd_ros.core.dtw`, summed over features) to every template is computed. The score of a
task is its best (smallest) distance; the confidence is
:math:`c = \exp(-d_{best} / s)` with scale ``s``, and the query is *unknown* when
:math:`c` is below ``threshold``.

Open-set calibration (``radius_factor``): with at least two templates a task gets an acceptance
radius from its own demonstrations, the farthest any template lies from its nearest other
template (leave-one-out),

.. math::

    r_k = f \max_i \min_{j \ne i} d(T_i, T_j),

and a query whose best task is :math:`k` is also *unknown* when :math:`d_{best} > r_k`: a
motion farther from every demonstration of the task than its demonstrations are from each
other is none of them. A task with one template keeps the confidence rule alone.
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
    """``TaskRecognizer(threshold=0.5).fit({task: [templates]}).predict(window)``.

    Raises:
        SkillError: ``threshold`` outside [0, 1], or ``radius_factor`` not a finite number > 0.
    """

    def __init__(self, *, threshold: float = 0.5, scale: float = 0.5, length: int = 100,
                 radius_factor: float | None = None) -> None:
        if not 0.0 <= threshold <= 1.0:
            msg = f'threshold must be in [0, 1], got {threshold}'
            raise SkillError(msg)
        if radius_factor is not None and not (np.isfinite(radius_factor) and radius_factor > 0):
            msg = f'radius_factor must be a finite number > 0 (or None), got {radius_factor}'
            raise SkillError(msg)
        self.radius_factor = radius_factor
        self.threshold = threshold
        self.scale = scale
        self.length = length

    def fit(self, templates: Mapping[str, Sequence[FloatArray]],
            features: Mapping[str, Sequence[str]] | None = None) -> Self:
        """``templates[task]``: windows (samples x features); ``features[task]``: the names of
        their columns (needed to predict with named windows).

        Raises:
            SkillError: no task of the library has templates.
        """
        self.templates_ = {k: [np.asarray(t, dtype=float) for t in v]
                           for k, v in templates.items() if len(v)}
        if not self.templates_:
            msg = 'no task with templates in the library'
            raise SkillError(msg)
        self.features_ = {k: tuple(features[k]) for k in self.templates_
                          if features is not None and k in features}
        self.radius_: dict[str, float] = {}
        if self.radius_factor is not None:
            for task, temps in self.templates_.items():
                if len(temps) < 2:
                    continue
                nearest = [min(window_distance(t, u, length=self.length)
                               for j, u in enumerate(temps) if j != i)
                           for i, t in enumerate(temps)]
                self.radius_[task] = self.radius_factor * max(nearest)
        return self

    def predict(self, window: FloatArray, feature_names: Sequence[str] | None = None
                ) -> tuple[str | None, float, dict[str, float]]:
        """(task or None when unknown, confidence, {task: best distance}).

        With ``feature_names`` (the window's columns), each task is compared on its own
        features, picked from the window; a task whose features the window lacks is skipped.
        Without, every task whose templates have the window's number of columns is compared.

        Raises:
            SkillError: a window that is not at least 2 finite samples x features, feature names
                not one per column, or no task comparing the window's features.
        """
        w = np.asarray(window, dtype=float)
        if w.ndim != 2 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            msg = f'the window must be finite samples x features, got shape {w.shape}'
            raise SkillError(msg)
        names = None if feature_names is None else list(feature_names)
        if names is not None and len(names) != w.shape[1]:
            msg = f'the window has {w.shape[1]} columns but {len(names)} feature names'
            raise SkillError(msg)
        scores = {}
        for task, temps in self.templates_.items():
            own = self.features_.get(task)
            if names is not None and own is not None:
                if not all(f in names for f in own):
                    continue
                q = w[:, [names.index(f) for f in own]]
            else:
                q = w
            if temps[0].shape[1] != q.shape[1]:
                continue
            scores[task] = min(window_distance(q, t, length=self.length) for t in temps)
        if not scores:
            wanted = sorted({f for v in self.features_.values() for f in v})[:8]
            msg = (f"no task compares the window's {w.shape[1]} features "
                   f'{(names or [])[:6]}' + (f'; the tasks compare {wanted}' if wanted else ''))
            raise SkillError(msg)
        best = min(scores, key=scores.__getitem__)
        conf = float(np.exp(-scores[best] / self.scale))
        known = conf >= self.threshold and scores[best] <= self.radius_.get(best, np.inf)
        return (best if known else None), conf, scores
