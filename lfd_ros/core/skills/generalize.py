r"""Generalization of skills to new task parameters.

Goal: a skill's goal follows its task frame, :math:`g = T_{frame}(\theta) \, g_{rel}` (the grasp
relative to the stick, the place relative to the goal). The task parameters :math:`\theta` are
x, y, yaw of each of the skill's ``parameter_frames``: at learning time the perceived ones
(:mod:`lfd_ros.core.skills.task_parameters`), at planning time the request's.

Weights: the forcing weights of the demonstrations (one fit each, in the skill's frame) are
regressed on the task parameters (the paper's "take the closest demonstrations and extrapolate
the weights", Sec. III-D of [1]_) by :func:`regress_weights`, with only what the demonstrations
support:

- *local linear* (``'local'``): over standardized parameters :math:`d_j = (\theta_j - \theta)
  / \sigma`, Gaussian kernel weights :math:`k_j \propto \exp(-\|d_j\|^2 / (2 h^2))` (``h``: the
  bandwidth times the median distance), the kernel-weighted mean :math:`\bar w, \bar d` and a
  weighted ridge regression of :math:`w_j - \bar w` on :math:`d_j - \bar d` *along the
  principal directions the demonstrations span*: the weighted SVD
  :math:`\sqrt{k_j}(d_j - \bar d) = U S V^T` keeps a direction only when the demonstrations
  spread along it (:math:`s_i \ge` ``min_spread`` standard deviations) and at most
  :math:`n_{eff} - 2` of them (:math:`n_{eff} = 1 / \sum k_j^2`), so a layout whose
  parameters are collinear (the goal always at the same offset from the object) or too few
  gives no slope along what never varied; the query's coordinate along each kept direction is
  clamped to the demonstrated span (the weights are not extrapolated past the demonstrations:
  the goal, carried by the frame, is). The prediction is
  :math:`\hat w = \bar w + (c - \bar d V_k^T)\,\beta` with :math:`c` the clamped coordinates;
- *local constant* (``'kernel'``): :math:`\bar w` alone;
- *the mean* (``'mean'``): the unweighted mean of the demonstrations' weights;
- *full local linear* (``'lwr'``, the earlier default): the kernel-weighted ridge regression on
  every parameter over the 4 nearest demonstrations;
- ``'auto'`` (default): the one of these with the smallest leave-one-out error over the
  demonstrations (each predicted from the others at its own parameters, squared weight error),
  so the data decides whether the weights depend on the parameters at all; with fewer
  demonstrations than parameters plus 2, leaving one out cannot judge (each fit has fewer
  demonstrations than unknowns) and ``'lwr'`` is taken.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. III-D.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp import DMP, CartesianDMP
from lfd_ros.core.dmp.cartesian import CartesianTrajectory
from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.frames import (
    check_pose,
    compose,
    frame_from_vector,
    frame_pose,
    parameter_vector,
    relative,
)
from lfd_ros.core.skills.task import Skill

FloatArray = NDArray[np.float64]

#: how much of a skill's learned shape (its forcing term) a plan keeps, tried in this order
#: when a path is unreachable: with the DMPs' start term (``Skill.start_term``) a smaller
#: forcing term keeps the start, the goal and the timing and only flattens the path towards
#: the straight, critically damped one from the start to the goal -- a via-movement (a reach
#: that rose above the table) whose learned detour leaves the arm's workspace when the object
#: lies much nearer the hand than in the demonstrations
SHAPES = (1.0, 0.5, 0.0)
#: the least spread (x m, y m, yaw rad) of a frame's parameters that counts as variation in
#: the regression: about what perception resolves (a perceived yaw that only jitters does not
#: steer it)
PARAMETER_FLOOR = np.array([0.01, 0.01, 0.05])

MODELS = ('auto', 'local', 'lwr', 'kernel', 'mean')
_CHOICES: dict[bytes, str] = {}


def regress_weights(demo_weights: FloatArray, demo_parameters: FloatArray, theta: FloatArray,
                    *, k: int | None = None, bandwidth: float = 1.0, ridge: float = 1e-3,
                    min_spread: float = 0.25, extrapolate: float = 0.0,
                    model: str = 'auto', floor: FloatArray | None = None) -> FloatArray:
    """The forcing weights at task parameters ``theta`` (module docstring): ``demo_weights``
    (n_demos, ...) regressed on ``demo_parameters`` (n_demos, p) with ``model``; ``k`` nearest
    demonstrations (None: all, kernel-weighted), ``extrapolate``: how far past the
    demonstrated span (a fraction of it) the local slopes may carry the query.

    Raises:
        SkillError: an unknown ``model`` (the message lists the valid ones).
    """
    if model not in MODELS:
        msg = f'unknown weight regression model {model!r}; valid: {list(MODELS)}'
        raise SkillError(msg)
    w = np.asarray(demo_weights, dtype=float)
    p = np.asarray(demo_parameters, dtype=float).reshape(w.shape[0], -1)
    n = w.shape[0]
    if n == 1:
        result: FloatArray = w[0].copy()
        return result
    opts: dict[str, Any] = {
        'k': k, 'bandwidth': bandwidth, 'ridge': ridge, 'min_spread': min_spread,
        'extrapolate': extrapolate, 'floor': None if floor is None else tuple(floor)}
    if model == 'auto':
        model = choose_model(w, p, **opts)
    y = w.reshape(n, -1)
    if model == 'mean':
        mean: FloatArray = y.mean(axis=0).reshape(w.shape[1:])
        return mean
    if model == 'lwr':
        return _lwr(y, p, np.asarray(theta, dtype=float).reshape(-1), ridge=ridge,
                    floor=opts['floor']).reshape(w.shape[1:])
    out = _local(y, p, np.asarray(theta, dtype=float).reshape(-1), linear=model == 'local',
                 **opts)
    return out.reshape(w.shape[1:])


def choose_model(demo_weights: FloatArray, demo_parameters: FloatArray, **opts: Any) -> str:
    """The regression model (``'local'``, ``'lwr'``, ``'kernel'`` or ``'mean'``) with the
    smallest leave-one-out squared weight error over the demonstrations (ties: the simpler);
    with fewer than 3 demonstrations ``'mean'``, and ``'lwr'`` with fewer than the number of
    parameters plus 2 (too few to judge by leaving one out). Cached per data set."""
    w = np.asarray(demo_weights, dtype=float)
    n = w.shape[0]
    if n < 3:
        return 'mean'
    p = np.asarray(demo_parameters, dtype=float).reshape(n, -1)
    if n < p.shape[1] + 2:
        # too few demonstrations for a leave-one-out judgement: each fit would have fewer
        # demonstrations than unknowns (a slope per parameter and the mean), and the held-out
        # one lies outside the others' span; the full local regression is what worked there
        return 'lwr'
    key = hashlib.sha1(w.tobytes() + p.tobytes() + repr(sorted(opts.items())).encode()
                       + repr(w.shape).encode()).digest()
    if key in _CHOICES:
        return _CHOICES[key]
    y = w.reshape(n, -1)
    errors = {'mean': 0.0, 'kernel': 0.0, 'local': 0.0, 'lwr': 0.0}
    for j in range(n):
        rest = np.arange(n) != j
        errors['mean'] += float(np.sum((y[rest].mean(axis=0) - y[j]) ** 2))
        for m in ('kernel', 'local'):
            pred = _local(y[rest], p[rest], p[j], linear=m == 'local', **opts)
            errors[m] += float(np.sum((pred - y[j]) ** 2))
        pred = _lwr(y[rest], p[rest], p[j], ridge=opts.get('ridge', 1e-3),
                    floor=opts.get('floor'))
        errors['lwr'] += float(np.sum((pred - y[j]) ** 2))
    best = min(('mean', 'kernel', 'local', 'lwr'), key=lambda m: errors[m] * (1.0 + 1e-9 * (
        m != 'mean')))
    if len(_CHOICES) > 256:
        _CHOICES.clear()
    _CHOICES[key] = best
    return best


def _lwr(y: FloatArray, p: FloatArray, theta: FloatArray, *, k: int = 4, ridge: float = 1e-3,
         floor: Sequence[float] | None = None) -> FloatArray:
    r"""Locally weighted linear regression over the ``k`` nearest demonstrations, every
    parameter direction (the earlier default): :math:`\hat w = \beta_0` of the kernel-weighted
    ridge fit of :math:`w_j` on :math:`[1, d_j]`, :math:`d_j = (\theta_j - \theta)/\sigma`."""
    n = y.shape[0]
    scale = p.std(axis=0)
    if floor is not None:
        scale = np.maximum(scale, np.asarray(floor, dtype=float))
    scale[scale < 1e-9] = 1.0
    d = (p - theta) / scale
    dist = np.linalg.norm(d, axis=1)
    near = np.argsort(dist, kind='stable')[:min(k, n)]
    kern = np.exp(-0.5 * dist[near] ** 2) + 1e-12
    x = np.hstack([np.ones((near.size, 1)), d[near]])
    sw = np.sqrt(kern)[:, None]
    a = (x * sw).T @ (x * sw) + ridge * np.diag([0.0] + [1.0] * d.shape[1])
    beta = np.linalg.lstsq(a, (x * sw).T @ (y[near] * sw), rcond=None)[0]
    result: FloatArray = beta[0]
    return result


def _local(y: FloatArray, p: FloatArray, theta: FloatArray, *, linear: bool,
           k: int | None = None, bandwidth: float = 1.0, ridge: float = 1e-3,
           min_spread: float = 0.25, extrapolate: float = 0.0,
           floor: Sequence[float] | None = None) -> FloatArray:
    """Kernel-weighted mean of ``y`` (n, m) at ``theta``, plus (``linear``) the slopes along
    the principal directions the parameters ``p`` (n, q) span (module docstring). Each
    parameter is standardized by its spread, but by no less than ``floor`` (per parameter)."""
    n = y.shape[0]
    scale = p.std(axis=0)
    if floor is not None:
        scale = np.maximum(scale, np.asarray(floor, dtype=float))
    scale[scale < 1e-9] = 1.0
    d = (p - theta) / scale
    dist = np.linalg.norm(d, axis=1)
    near = np.argsort(dist, kind='stable')[:n if k is None else max(1, min(int(k), n))]
    d, y, dist = d[near], y[near], dist[near]
    h = max(float(bandwidth) * float(np.median(dist)), 1e-9)
    kern = np.exp(-0.5 * (dist / h) ** 2) + 1e-12
    kern /= kern.sum()
    ybar: FloatArray = kern @ y
    if not linear or len(near) < 3:
        return ybar
    dbar = kern @ d
    xc = d - dbar
    _, sv, vt = np.linalg.svd(np.sqrt(kern)[:, None] * xc, full_matrices=False)
    n_eff = 1.0 / float(np.sum(kern ** 2))
    keep = np.flatnonzero(sv >= min_spread)[:max(0, int(np.floor(n_eff)) - 2)]
    if keep.size == 0:
        return ybar
    v = vt[keep]
    z = xc @ v.T
    lo, hi = z.min(axis=0), z.max(axis=0)
    c = np.clip(-dbar @ v.T, lo - extrapolate * (hi - lo), hi + extrapolate * (hi - lo))
    a = (z * kern[:, None]).T @ z + ridge * np.eye(keep.size)
    beta = np.linalg.solve(a, (z * kern[:, None]).T @ (y - ybar))
    result: FloatArray = ybar + c @ beta
    return result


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
    out: FloatArray = mean.copy()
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
                    k: int | None = None, shape: float = 1.0) -> DMP | CartesianDMP:
    """The skill's DMP for task ``parameters``: its forcing weights regressed on them
    (:func:`regress_weights`), times ``shape`` (1: the learned shape; 0: none, the DMP's
    critically damped spring from start to goal, see :data:`SHAPES`)."""
    if parameters is None:
        w = skill.weights
    else:
        theta = parameter_theta(skill, parameters)
        floor: FloatArray | None = np.tile(PARAMETER_FLOOR, len(skill.parameter_frames))
        if floor is not None and floor.shape[0] != skill.demo_parameters.shape[1]:
            floor = None
        w = regress_weights(skill.demo_weights, skill.demo_parameters, theta, k=k, floor=floor)
    return skill.dmp(w if shape == 1.0 else shape * w)


def plan_cartesian(skill: Skill, *, start: FloatArray | None = None,
                   goal: FloatArray | None = None,
                   parameters: Mapping[str, Sequence[float]] | None = None,
                   duration: float | None = None, dt: float = 0.01) -> CartesianTrajectory:
    """Roll the skill out for new parameters, in world coordinates.

    The DMP runs in the skill's task frame: ``start`` and ``goal`` (world poses; defaults: the
    demonstrated start and the frame-relative goal) are expressed in the frame, and the rolled
    out poses are mapped back to the world.

    Raises:
        SkillError: the skill is not Cartesian, or the task parameters lack its frame.
    """
    if skill.space != 'cartesian':
        msg = f'skill {skill.name!r} is a {skill.space} skill, not Cartesian'
        raise SkillError(msg)
    return rollout_in_frame(skill, start=start, goal=goal, parameters=parameters,
                            duration=duration, dt=dt)


def rollout_in_frame(skill: Skill, *, start: FloatArray | None, goal: FloatArray | None,
                     parameters: Mapping[str, Sequence[float]] | None,
                     duration: float | None, dt: float, t_end: float | None = None,
                     shape: float = 1.0) -> CartesianTrajectory:
    frame = skill_frame(skill, parameters)
    dmp = generalized_dmp(skill, parameters, shape=shape)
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
