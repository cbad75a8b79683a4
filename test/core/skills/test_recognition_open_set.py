"""Recognition across tasks with the open-set radius: a motion of neither task is unknown."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.recognition import TaskRecognizer

NAMES = ('x', 'y', 'z')


def motion(kind: str, rng: np.random.Generator, n: int = 300) -> np.ndarray:
    t = np.linspace(0, 1, n)
    s = 1 / (1 + np.exp(-(t - rng.uniform(0.4, 0.6)) * 20))        # a reach
    bump = np.exp(-((t - rng.uniform(0.45, 0.55)) / 0.12) ** 2)    # up and down again
    if kind == 'grasp':
        x = np.column_stack([0.1 * s, 0.15 * s, 0.1 * bump])
    elif kind == 'push':
        x = np.column_stack([0.02 * bump, 0.12 * s, -0.05 * s])
    else:                                                          # neither: wandering
        x = np.column_stack([0.1 * np.sin(2 * np.pi * rng.uniform(2, 3) * t),
                             0.1 * np.cos(2 * np.pi * rng.uniform(1, 2) * t),
                             0.05 * np.sin(2 * np.pi * rng.uniform(3, 4) * t)])
    return x + rng.normal(0, 0.002, x.shape)


def recognizer(rng: np.random.Generator, **kw: float) -> TaskRecognizer:
    temps = {k: [motion(k, rng) for _ in range(6)] for k in ('grasp', 'push')}
    return TaskRecognizer(**kw).fit(temps, dict.fromkeys(temps, NAMES))


def test_held_out_motions_are_recognized_and_others_rejected() -> None:
    rng = np.random.default_rng(4)
    rec = recognizer(rng, radius_factor=1.5)
    assert set(rec.radius_) == {'grasp', 'push'}
    for kind in ('grasp', 'push'):
        got = [rec.predict(motion(kind, rng), NAMES)[0] for _ in range(8)]
        assert got.count(kind) == len(got), got
    rejected = [rec.predict(motion('neither', rng), NAMES)[0] is None for _ in range(10)]
    assert all(rejected)


def test_radius_is_calibrated_per_task_and_validated() -> None:
    rng = np.random.default_rng(5)
    plain = recognizer(rng)
    assert plain.radius_ == {}                  # no radius: the confidence rule alone
    one = TaskRecognizer(radius_factor=1.5).fit({'grasp': [motion('grasp', rng)]})
    assert one.radius_ == {}                    # one template: no leave-one-out radius
    with pytest.raises(SkillError, match='radius_factor'):
        TaskRecognizer(radius_factor=0.0)
