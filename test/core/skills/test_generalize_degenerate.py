"""Generalization from a degenerate demonstration layout (lfd_ros.core.skills.generalize).

The main job's grid puts the goal at the same offset from the stick in every demonstration, up to
the perception's millimetres: the task parameters (x, y, yaw of the object and of the goal) are
collinear. A weight regression that fits slopes along every parameter then extrapolates the
perception noise along the direction that never varied, and the generalized motion of a new
layout (another offset) leaves the demonstrated ones by decimetres. These tests hold the planned
motion of a held-out layout to the true one (the synthetic generator's) for every skill.
"""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_task import demo

from lfd_ros.core.skills import SkillError
from lfd_ros.core.skills.generalize import choose_model, plan_cartesian, regress_weights
from lfd_ros.core.skills.learning import learn_task

OFFSET = np.array([0.0, 0.30])        # the goal from the object, the same in every demo


def collinear_demos(noise: float = 0.002, seed: int = 7) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(9):
        i, j = divmod(k, 3)
        obj = np.array([0.42 + 0.04 * i, -0.25 + 0.07 * j])
        goal = obj + OFFSET + rng.normal(0.0, noise, 2)     # perceived: millimetres of noise
        out.append(demo(tuple(obj), 0.25 * ((i + j) % 3 - 1), tuple(goal), seed=k,
                        name=f'demo_{k}'))
    return out


def path_error(planned: np.ndarray, truth: np.ndarray) -> float:
    """Largest distance between two paths sampled at the same normalized times."""
    s = np.linspace(0, 1, 40)
    a = np.array([np.interp(s, np.linspace(0, 1, len(planned)), planned[:, k])
                  for k in range(3)]).T
    b = np.array([np.interp(s, np.linspace(0, 1, len(truth)), truth[:, k])
                  for k in range(3)]).T
    return float(np.max(np.linalg.norm(a - b, axis=1)))


@pytest.mark.parametrize('goal_offset', [(0.03, 0.27)])
def test_collinear_layout_generalizes_to_a_new_offset(goal_offset: tuple[float, float]) -> None:
    task = learn_task(collinear_demos(), n_basis=20, segmentation='ground_truth')
    obj = (0.45, -0.21)
    goal = (obj[0] + goal_offset[0], obj[1] + goal_offset[1])
    held_out = demo(obj, 0.1, goal, seed=99, name='held_out')
    params = held_out.parameters
    hand = held_out.features[:, :7]
    for s, skill in enumerate(task.skills):
        true_path = hand[held_out.phases == s, :3]
        tr = plan_cartesian(skill, start=hand[held_out.phases == s][0], parameters=params,
                            dt=0.01)
        err = path_error(tr.position, true_path)
        assert err < 0.04, f'{skill.name}: {1000 * err:.1f} mm from the true motion'


def test_no_slope_along_a_parameter_that_never_varied() -> None:
    """The main job's layout: a 3 x 3 grid of objects, the goal at one offset (+-2 mm of
    perception), yaws drawn; each demonstration's weights are a smooth function of the object's
    position plus its own scatter (a person never moves twice alike). At new layouts (other
    offsets, as the executions draw them) the regressed weights stay near the smooth function:
    no slope is fitted along the offset that never varied, nor through the scatter of 4
    neighbours (the old k = 4 regression's worst error over these seeds: 12.5)."""
    worst = 0.0
    for seed in range(12):
        rng = np.random.default_rng(seed)
        obj = np.array([(x, y) for x in (-1, 0, 1) for y in (-1, 0, 1)], float) * 0.04 + \
            [0.35, -0.25]
        goal = obj + [0.0, 0.145] + rng.normal(0, 0.002, (9, 2))
        theta = np.column_stack([obj, rng.uniform(-0.5, 0.5, 9), goal,
                                 rng.uniform(-0.4, 0.4, 9)])

        def smooth(th: np.ndarray) -> np.ndarray:
            return np.outer(np.ones(30), [th[0] - 0.35, th[1] + 0.25, 0.0]) * 100

        w = np.array([smooth(t) for t in theta]) + rng.normal(0, 1.0, (9, 30, 3))
        for _ in range(10):
            o = np.array([rng.uniform(0.31, 0.39), rng.uniform(-0.29, -0.21)])
            th = np.concatenate([o, [rng.uniform(-0.5, 0.5)],
                                 o + [rng.uniform(-0.04, 0.04), rng.uniform(0.12, 0.17)],
                                 [rng.uniform(-0.4, 0.4)]])
            worst = max(worst, float(np.abs(regress_weights(w, theta, th) - smooth(th)).max()))
    assert worst < 6.0
    far = theta[4] + [0, 0, 0, 0, 0.5, 0]
    with pytest.raises(SkillError, match='unknown weight regression model'):
        regress_weights(w, theta, far, model='cubic')


def test_the_data_chooses_the_model() -> None:
    rng = np.random.default_rng(2)
    theta = rng.uniform(-1, 1, (9, 2))
    linear = (theta @ np.array([[1.0, 2.0], [-0.5, 0.3]])).reshape(9, 1, 2)
    assert choose_model(linear, theta) in ('local', 'lwr')  # the weights follow the parameters
    noise = rng.normal(0, 1.0, (9, 1, 2))
    assert choose_model(noise, theta) in ('mean', 'kernel')  # they do not
