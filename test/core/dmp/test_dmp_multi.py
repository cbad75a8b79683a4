"""DMPs from several demonstrations: weights conditioned on the start, time alignment, DTW."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.dmp import DMP
from lfd_ros.core.dmp.errors import DMPError, NotFittedError
from lfd_ros.core.dmp.multi import (
    ConditionalDMP,
    align_demonstrations,
    dtw_path,
    mean_dtw_distance,
)


def family(a: float, n: int = 250, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0, 1.0 / speed, n)
    s = (lambda u: 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)(t * speed)
    return t, np.column_stack([a * (1 - s) + 0.3 * np.sin(2 * np.pi * s),
                               a * np.sin(np.pi * s) + s])


def test_conditional_weights_follow_the_start_and_reduce_to_the_mean() -> None:
    demos = [family(a) for a in (-1.0, -0.4, 0.2, 0.8, 1.2)]
    ts, ys = [d[0] for d in demos], [d[1] for d in demos]
    cd = ConditionalDMP(40).fit(ts, ys)
    joint = DMP(40).fit(ts, ys)
    t, truth = family(0.5)
    dt = t[1] - t[0]
    ours = cd.rollout(truth[0], truth[-1], dt=dt).y[:len(t)]
    theirs = joint.rollout(truth[0], truth[-1], dt=dt).y[:len(t)]
    assert np.max(np.abs(ours - truth)) < 0.3 * np.max(np.abs(theirs - truth))
    assert np.isfinite(cd.alpha_)
    # at the mean start and goal the prediction is the intercept
    np.testing.assert_allclose(cd.weights_for(), cd.w_mean_.reshape(40, 2))
    # two demonstrations: no regression, the mean of their weights (= the joint fit)
    two = ConditionalDMP(40).fit(ts[:2], ys[:2])
    np.testing.assert_allclose(two.weights_for(truth[0]), DMP(40).fit(ts[:2], ys[:2]).weights_,
                               rtol=1e-6, atol=1e-6)
    assert not np.isfinite(two.alpha_)


def test_errors() -> None:
    with pytest.raises(NotFittedError):
        ConditionalDMP(10).weights_for()
    with pytest.raises(DMPError):
        ConditionalDMP(10, alphas=[])
    cd = ConditionalDMP(10).fit(*family(0.0))
    with pytest.raises(DMPError, match='start has 3 values'):
        cd.rollout([0, 0, 0])


def test_alignment_puts_demonstrations_in_step() -> None:
    demos = [family(0.3, n=300, speed=sp) for sp in (1.0, 1.3, 0.8)]
    t_common, aligned, ref = align_demonstrations([d[0] for d in demos], [d[1] for d in demos])
    assert len(aligned) == 3 and all(a.shape == (300, 2) for a in aligned)
    assert t_common[-1] == pytest.approx(np.mean([d[0][-1] for d in demos]))
    # same path, different timing: after alignment they agree sample by sample
    for a in aligned:
        assert np.max(np.abs(a - aligned[ref])) < 0.05
    cd = ConditionalDMP(30, align=True).fit([d[0] for d in demos], [d[1] for d in demos])
    assert cd.rollout(dt=0.01).y.shape[1] == 2


def test_dtw_distance() -> None:
    a = np.column_stack([np.linspace(0, 1, 50), np.zeros(50)])
    b = np.column_stack([np.linspace(0, 1, 80) ** 2, np.zeros(80)])   # same path, other timing
    assert mean_dtw_distance(a, a) == 0.0
    assert mean_dtw_distance(a, b) < 0.02
    assert mean_dtw_distance(a, a + [0, 1.0]) == pytest.approx(1.0)
    cost, path = dtw_path(a, b)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (49, 79)
    assert np.all(np.diff(path, axis=0) >= 0)
