r"""Generalization of skills to new task parameters.

Goal: a skill's goal follows its task frame, :math:`g = T_{frame}(\theta) \, g_{rel}` (the grasp
relative to the stick, the place relative to the goal).

Weights: locally weighted regression of the per-demonstration forcing weights on the task
parameters from the ``k`` nearest demonstrations (the paper's "take the closest demonstrations
and extrapolate the weights", Sec. III-D of [1]_): with Gaussian kernel weights
:math:`k_j = \exp(-\|\theta_j - \theta\|^2 / (2 b^2))` over standardized parameters, solve the
weighted ridge regression of :math:`w_j` on :math:`[1, \theta_j - \theta]`; the intercept is the
prediction at :math:`\theta`.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. III-D.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp import CartesianDMP, DMP
from lfd_ros.core.dmp.cartesian import CartesianTrajectory
from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.frames import compose, frame_pose, parameter_vector
from lfd_ros.core.skills.task import Skill

FloatArray = NDArray[np.float64]


def regress_weights(demo_weights: FloatArray, demo_parameters: FloatArray, theta: FloatArray,
                    *, k: int = 4, bandwidth: float = 1.0, ridge: float = 1e-3) -> FloatArray:
    """Locally weighted linear regression of weights (n_demos, ...) at parameters ``theta``."""
    n = demo_weights.shape[0]
    if n == 1:
        return demo_weights[0].copy()
    scale = demo_parameters.std(axis=0)
    scale[scale < 1e-9] = 1.0
    d = (demo_parameters - theta) / scale
    dist = np.linalg.norm(d, axis=1)
    near = np.argsort(dist)[:min(k, n)]
    kern = np.exp(-0.5 * (dist[near] / bandwidth) ** 2) + 1e-12
    x = np.hstack([np.ones((near.size, 1)), d[near]])
    y = demo_weights[near].reshape(near.size, -1)
    sw = np.sqrt(kern)[:, None]
    a = (x * sw).T @ (x * sw) + ridge * np.diag([0.0] + [1.0] * d.shape[1])
    beta = np.linalg.lstsq(a, (x * sw).T @ (y * sw), rcond=None)[0]
    return beta[0].reshape(demo_weights.shape[1:])


def skill_goal(skill: Skill, parameters: Mapping[str, Sequence[float]]) -> FloatArray:
    """The skill's goal for new task parameters (its frame's pose times its relative goal)."""
    if skill.space != 'cartesian':
        return skill.goal.copy()
    return compose(frame_pose(skill.frame, parameters), skill.goal_relative)


def generalized_dmp(skill: Skill, parameters: Mapping[str, Sequence[float]] | None, *,
                    k: int = 4) -> DMP | CartesianDMP:
    if parameters is None:
        return skill.dmp()
    theta = parameter_vector(parameters)
    return skill.dmp(regress_weights(skill.demo_weights, skill.demo_parameters, theta, k=k))


def plan_cartesian(skill: Skill, *, start: FloatArray | None = None,
                   goal: FloatArray | None = None,
                   parameters: Mapping[str, Sequence[float]] | None = None,
                   duration: float | None = None, dt: float = 0.01) -> CartesianTrajectory:
    """Roll the skill out for new parameters (goal from the task frame unless ``goal``)."""
    if skill.space != 'cartesian':
        msg = f'skill {skill.name!r} is a {skill.space} skill, not Cartesian'
        raise SkillError(msg)
    dmp = generalized_dmp(skill, parameters)
    if goal is None and parameters is not None:
        goal = skill_goal(skill, parameters)
    assert isinstance(dmp, CartesianDMP)
    return dmp.rollout(start, goal, duration=duration, dt=dt)
