r"""Generalization of skills to new task parameters.

Goal: a skill's goal follows its task frame, :math:`g = T_{frame}(\theta) \, g_{rel}` (the grasp
relative to the stick, the place relative to the goal). The task parameters :math:`\theta` are
x, y, yaw of each of the skill's ``parameter_frames``: at learning time the perceived ones
(:mod:`lfd_ros.core.skills.task_parameters`), at planning time the request's.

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
from lfd_ros.core.skills.frames import (check_pose, compose, frame_from_vector, frame_pose,
                                       parameter_vector, relative)
from lfd_ros.core.skills.task import Skill

FloatArray = NDArray[np.float64]
#: the least spread (x m, y m, yaw rad) of a frame's parameters that counts as variation in
#: the regression: about what perception resolves
PARAMETER_FLOOR = np.array([0.01, 0.01, 0.05])


def regress_weights(demo_weights: FloatArray, demo_parameters: FloatArray, theta: FloatArray,
                    *, k: int = 4, bandwidth: float = 1.0, ridge: float = 1e-3,
                    floor: FloatArray | None = None) -> FloatArray:
    """Locally weighted linear regression of weights (n_demos, ...) at parameters ``theta``.

    Each parameter is scaled by its spread over the demonstrations, but by no less than
    ``floor`` (per parameter, e.g. :data:`PARAMETER_FLOOR` per frame): a parameter that varied
    less than that across the demonstrations (a perceived yaw that only jitters) does not
    steer the regression."""
    n = demo_weights.shape[0]
    if n == 1:
        return demo_weights[0].copy()
    scale = demo_parameters.std(axis=0)
    if floor is not None:
        scale = np.maximum(scale, np.asarray(floor, dtype=float))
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


def skill_frame(skill: Skill, parameters: Mapping[str, Sequence[float]] | None) -> FloatArray:
    """World pose of the skill's task frame (the demonstrations' mean frame without
    parameters)."""
    if parameters is None:
        return frame_from_vector(skill.frame, skill.demo_parameters.mean(axis=0),
                                 skill.parameter_frames)
    return frame_pose(skill.frame, parameters)


def parameter_theta(skill: Skill, parameters: Mapping[str, Sequence[float]]) -> FloatArray:
    """The skill's regression vector (x, y, yaw of each of its ``parameter_frames``) for
    ``parameters``; a frame the parameters lack (an object the request does not name) takes
    the demonstrations' mean."""
    mean = skill.demo_parameters.mean(axis=0)
    out = mean.copy()
    for i, f in enumerate(skill.parameter_frames):
        if f'{f}_pose' in parameters:
            out[3 * i:3 * i + 3] = parameter_vector(parameters, (f,))
    return out


def skill_goal(skill: Skill, parameters: Mapping[str, Sequence[float]] | None) -> FloatArray:
    """The skill's goal (world) for task parameters: its frame's pose times its relative goal."""
    if skill.space != 'cartesian':
        return skill.goal.copy()
    return compose(skill_frame(skill, parameters), skill.goal_relative)


def generalized_dmp(skill: Skill, parameters: Mapping[str, Sequence[float]] | None, *,
                    k: int = 4) -> DMP | CartesianDMP:
    if parameters is None:
        return skill.dmp()
    theta = parameter_theta(skill, parameters)
    floor = np.tile(PARAMETER_FLOOR, len(skill.parameter_frames))
    if floor.shape[0] != skill.demo_parameters.shape[1]:
        floor = None
    return skill.dmp(regress_weights(skill.demo_weights, skill.demo_parameters, theta, k=k,
                                     floor=floor))


def plan_cartesian(skill: Skill, *, start: FloatArray | None = None,
                   goal: FloatArray | None = None,
                   parameters: Mapping[str, Sequence[float]] | None = None,
                   duration: float | None = None, dt: float = 0.01) -> CartesianTrajectory:
    """Roll the skill out for new parameters, in world coordinates.

    The DMP runs in the skill's task frame: ``start`` and ``goal`` (world poses; defaults: the
    demonstrated start and the frame-relative goal) are expressed in the frame, and the rolled
    out poses are mapped back to the world.
    """
    if skill.space != 'cartesian':
        msg = f'skill {skill.name!r} is a {skill.space} skill, not Cartesian'
        raise SkillError(msg)
    return rollout_in_frame(skill, start=start, goal=goal, parameters=parameters,
                            duration=duration, dt=dt)


def rollout_in_frame(skill: Skill, *, start: FloatArray | None, goal: FloatArray | None,
                     parameters: Mapping[str, Sequence[float]] | None,
                     duration: float | None, dt: float, t_end: float | None = None
                     ) -> CartesianTrajectory:
    frame = skill_frame(skill, parameters)
    dmp = generalized_dmp(skill, parameters)
    assert isinstance(dmp, CartesianDMP)
    s_rel = None if start is None else relative(frame, check_pose('start', start))
    g_rel = skill.goal_relative if goal is None else relative(frame, check_pose('goal', goal))
    tr = dmp.rollout(s_rel, g_rel, duration=duration, dt=dt, t_end=t_end)
    return to_world(frame, tr)


def to_world(frame: FloatArray, tr: CartesianTrajectory) -> CartesianTrajectory:
    from dataclasses import replace

    from lfd_ros.core.skills.frames import rotate
    poses = compose(frame, tr.poses)
    return replace(tr, position=poses[:, :3], orientation=poses[:, 3:],
                   velocity=rotate(frame[3:], tr.velocity),
                   angular_velocity=rotate(frame[3:], tr.angular_velocity))
