"""Planning a task's skills as joint trajectories for a robot, with goal switching.

A :class:`TaskPlanner` chains the skills of a task: each Cartesian skill starts at the hand pose
of the previous skill's last configuration (or the robot's current one), gets its goal from its
task frame and its weights from the locally weighted regression
(:mod:`lfd_ros.core.skills.generalize`), is rolled out by its DMP and converted to joint space
by IK within limits (:mod:`lfd_ros.core.skills.joint_plan`). :meth:`TaskPlanner.switch_goal`
re-plans the rest of a running skill when the task parameters change, with the goal moving by
Eq. (10) of the paper (no velocity jump at the switch). Within a task, a skill whose end is
only a way point (its gripper does nothing) and cannot be reached has its goal moved towards the
next skill's goal, or, for the last skill, towards its start (:meth:`TaskPlanner.plan_in_task`).
Every joint plan (re-plans and goal switches too) is checked for self-collision when the planner
has a :class:`~lfd_ros.core.self_collision.SelfCollision` model: a plan whose arm comes within
``self_collision_margin`` of the robot's body raises
:class:`~lfd_ros.core.skills.errors.SelfCollisionError`, an ``UnreachableError``, so the same
fallbacks (a flatter shape, a moved way-point goal) are tried before the plan is refused.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp import CartesianDMP, GoalSwitching
from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills.errors import SelfCollisionError, SkillError, UnreachableError
from lfd_ros.core.skills.frames import check_pose, relative
from lfd_ros.core.skills.generalize import (
    SHAPES,
    generalized_dmp,
    rollout_in_frame,
    skill_frame,
    skill_goal,
    to_world,
)
from lfd_ros.core.skills.joint_plan import JointPlan, cartesian_to_joint
from lfd_ros.core.skills.task import Skill, Task

FloatArray = NDArray[np.float64]
Parameters = Mapping[str, Sequence[float]]

VIA_FRACTIONS = (0.25, 0.5, 0.75)
"""How far (fractions of the way) an unreachable way-point goal is moved, in this order."""


def blend_pose(a: Any, b: Any, f: float) -> FloatArray:
    r"""The pose (x, y, z, qw, qx, qy, qz) a fraction ``f`` of the way from ``a`` to ``b``:
    the position linearly, the orientation along the geodesic (slerp), written with the
    quaternion error of :mod:`lfd_ros.core.dmp.quaternion`:
    :math:`q = \overline{\operatorname{Exp}^q((1-f) e/2)} * q_b`,
    :math:`e = 2 \operatorname{Log}^q(q_b * \bar q_a)`."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    e = quat.error(b[3:], a[3:])
    return np.concatenate([a[:3] + f * (b[:3] - a[:3]), quat.from_error(b[3:], (1.0 - f) * e)])


def is_way_point(skill: Skill) -> bool:
    """Whether the skill's end is only a way point: its gripper neither switches nor differs
    between the skill's ends, so the end is not where an object is taken or left."""
    return skill.gripper_switch < 0 and abs(skill.gripper_end - skill.gripper_start) < 0.5


@dataclass(frozen=True)
class SkillPlan:
    """One planned skill: Cartesian path (poses (n, 7)) and its joint trajectory."""

    skill: Skill
    t: FloatArray
    poses: FloatArray
    joints: JointPlan
    q_end: FloatArray              # full configuration (Kinematics.joint_names order)
    gripper: FloatArray            # (n,) command 0 open .. 1 closed
    duration: float                # tau used
    goal: FloatArray
    parameters: Parameters | None = None   # the task parameters it was planned for
    shape: float = 1.0             # the fraction of the learned shape kept (generalize.SHAPES)
    moved: float = 0.0             # how far the goal was moved (plan_in_task); 0: not moved
    moved_towards: str = ''        # towards what: "the next skill's goal" or "its start"
    moved_because: str = ''        # why: the unmoved goal's error (unreachable, self-collision)

    def phase(self, t: float) -> float:
        """DMP phase at time ``t`` (s) of the skill, Eq. (3): exp(-alpha_x t / tau)."""
        return float(np.exp(-self.skill.alpha_x * max(t, 0.0) / self.duration))


class TaskPlanner:
    """Plans skills for the ``hand`` of a robot (``kin``: lfd_ros.core.kinematics.Kinematics).

    ``self_collision`` (a :class:`~lfd_ros.core.self_collision.SelfCollision` of the same arm
    joints, or None: not checked, as :attr:`self_collision_note` says) checks every plan against
    ``self_collision_margin`` (m).

    Raises:
        SkillError: a self-collision model of other joints, or a negative margin.
    """

    def __init__(self, kin: Any, *, hand: str, joints: Sequence[str], dt: float = 0.01,
                 settle: float = 0.2, goal_switching: GoalSwitching | None = None,
                 gripper_ramp: float = 0.3, self_collision: Any = None,
                 self_collision_margin: float = 0.0) -> None:
        self.kin = kin
        self.hand = hand
        self.joints = list(joints)
        if self_collision is not None and list(self_collision.joints) != self.joints:
            msg = (f'the self-collision model is of the joints {list(self_collision.joints)}, '
                   f'the planner drives {self.joints}')
            raise SkillError(msg)
        if not (np.isfinite(self_collision_margin) and self_collision_margin >= 0):
            msg = f'self_collision_margin must be >= 0 m, got {self_collision_margin}'
            raise SkillError(msg)
        self.self_collision = self_collision
        self.self_collision_margin = float(self_collision_margin)
        #: what the planner checks of self-collision (logged once by whoever builds it)
        self.self_collision_note = (
            f'self-collision checked on every plan ({self_collision.source}, '
            f'{self_collision.n_pairs} geometry pairs, margin '
            f'{self_collision_margin * 1000:.0f} mm)' if self_collision is not None else
            'no collision geometry: plans are not checked for self-collision')
        self.dt = dt
        self.settle = settle
        self.gripper_ramp = gripper_ramp
        self.goal_switching = goal_switching or GoalSwitching(alpha_g=8.0, tau_g=1.0)

    def check_q(self, q: Any) -> FloatArray:
        """``q`` as one finite position per joint of the robot.

        Raises:
            SkillError: not one position per joint of the robot, or non-finite positions.
        """
        q_arr: FloatArray = np.asarray(q, dtype=float).reshape(-1)
        if q_arr.shape[0] != len(self.kin.joint_names):
            msg = f'start state has {q_arr.shape[0]} joints, the robot has ' \
                  f'{len(self.kin.joint_names)}'
            raise SkillError(msg)
        if not np.all(np.isfinite(q_arr)):
            msg = 'start state has non-finite joint positions'
            raise SkillError(msg)
        return q_arr

    def plan_skill(self, skill: Skill, q_start: Any, *, parameters: Parameters | None = None,
                   goal: Any = None, duration: float | None = None,
                   dt: float | None = None, max_samples: int = 0) -> SkillPlan:
        """Plan ``skill`` from the joint state ``q_start`` to ``goal`` (default: from the task
        ``parameters``): its generalized Cartesian path and the joint trajectory that follows it.

        When the path with the skill's learned shape is unreachable and the skill's DMP has the
        start term, the shape is flattened (:data:`~lfd_ros.core.skills.generalize.SHAPES`):
        the same start, goal and duration on a straighter path; the plan's ``shape`` says how
        much of it was kept.

        Raises:
            SkillError: a skill that is not Cartesian or is for the other hand, a non-finite
                duration, a bad start state or goal, or parameters that lack the skill's frame.
            UnreachableError: a pose of the plan the hand cannot reach with any of the shapes
                (the error of the learned shape; a ``SkillError`` too).
        """
        if skill.space != 'cartesian':
            msg = f'skill {skill.name!r}: only Cartesian skills are planned, got {skill.space}'
            raise SkillError(msg)
        if skill.hand != self.hand:
            msg = f'skill {skill.name!r} is for the {skill.hand} hand, the planner drives ' \
                  f'the {self.hand} hand'
            raise SkillError(msg)
        q0 = self.check_q(q_start)
        step = self.dt if dt is None or dt <= 0 else float(dt)
        tau = skill.duration if duration is None or duration <= 0 else float(duration)
        if not np.isfinite(tau):
            msg = f'duration must be finite, got {duration}'
            raise SkillError(msg)
        g = check_pose('goal', goal) if goal is not None else skill_goal(skill, parameters)
        pos, quat = self.kin.fk(q0, self.hand)
        start = np.concatenate([pos, quat])
        first: UnreachableError | None = None
        for shape in SHAPES if skill.start_term else SHAPES[:1]:
            tr = rollout_in_frame(skill, start=start, goal=g, parameters=parameters,
                                  duration=tau, dt=step, t_end=tau + self.settle, shape=shape)
            try:
                return self._finish(skill, tr.t, tr.poses, q0, tau, g, max_samples, parameters,
                                    shape=shape)
            except UnreachableError as err:
                first = first or err
        assert first is not None
        raise first

    def _finish(self, skill: Skill, t: FloatArray, poses: FloatArray, q0: FloatArray,
                tau: float, goal: FloatArray, max_samples: int = 0,
                parameters: Parameters | None = None, min_factor: float = 1.0,
                shape: float = 1.0) -> SkillPlan:
        if max_samples and len(t) > max_samples:
            t, poses = t[:max_samples], poses[:max_samples]
        jp = cartesian_to_joint(self.kin, self.hand, t, poses, q0, joints=self.joints,
                                min_factor=min_factor)
        self._check_self_collision(skill, jp, q0)
        q_end = q0.copy()
        q_end[self.kin.joint_indices(self.joints)] = jp.q[-1]
        g0, g1 = skill.gripper_start, skill.gripper_end
        if skill.gripper_switch < 0:      # no switch in the skill: linear between its ends
            s = np.clip(t / max(tau, 1e-9), 0.0, 1.0)
        else:                              # a ramp of ``gripper_ramp`` s at the switch
            t_switch = skill.gripper_switch * tau
            s = np.clip((t - t_switch) / self.gripper_ramp + 0.5, 0.0, 1.0)
        grip = g0 + (g1 - g0) * s
        return SkillPlan(skill=skill, t=jp.t, poses=poses, joints=jp, q_end=q_end,
                         gripper=grip, duration=tau * jp.retime_factor, goal=goal,
                         parameters=parameters, shape=shape)

    def _check_self_collision(self, skill: Skill, jp: JointPlan, q0: FloatArray) -> None:
        """Refuse a joint plan whose arm comes within the margin of the body.

        Raises:
            SelfCollisionError: the two links, the time (of the plan as sent) and the distance.
        """
        if self.self_collision is None:
            return
        hit = self.self_collision.check_path(jp.q, q_start=q0, t=jp.t,
                                             margin=self.self_collision_margin)
        if hit is not None:
            msg = f'skill {skill.name!r}: self-collision: {hit.describe()}'
            raise SelfCollisionError(msg)

    def plan_task(self, task: Task, q_start: Any, *, parameters: Parameters | None = None,
                  duration_scale: float = 1.0) -> list[SkillPlan]:
        """Plan every skill of ``task`` in order, each from where the previous one ends, durations
        scaled by ``duration_scale``.

        Raises:
            SkillError: a task without skills, a negative ``duration_scale``, or a skill's own
                planning errors (:meth:`plan_skill`).
        """
        if not task.skills:
            msg = f'task {task.name!r} has no skills'
            raise SkillError(msg)
        if not (np.isfinite(duration_scale) and duration_scale >= 0):
            msg = f'duration_scale must be >= 0, got {duration_scale}'
            raise SkillError(msg)
        scale = duration_scale if duration_scale > 0 else 1.0
        q = self.check_q(q_start)
        plans = []
        for i, skill in enumerate(task.skills):
            plan = self.plan_in_task(task, i, q, parameters=parameters,
                                     duration=skill.duration * scale)
            plans.append(plan)
            q = plan.q_end
        return plans

    def plan_in_task(self, task: Task, index: int, q_start: Any, *,
                     parameters: Parameters | None = None,
                     duration: float | None = None) -> SkillPlan:
        """Plan skill ``index`` of ``task`` (:meth:`plan_skill`); when its goal is unreachable
        and only a way point (:func:`is_way_point`), the goal is moved by :data:`VIA_FRACTIONS`
        of the way towards the next skill's goal (the last skill: towards its start, which the
        hand has reached) until the plan is reachable. The plan's ``moved`` says how far.

        Raises:
            SkillError: as :meth:`plan_skill`; an ``UnreachableError`` (the unmoved goal's)
                when no moved goal helps either.
        """
        skill = task.skills[index]
        try:
            return self.plan_skill(skill, q_start, parameters=parameters, duration=duration)
        except UnreachableError as err:
            if not is_way_point(skill):
                raise
            first = err
        goal = skill_goal(skill, parameters)
        nxt = task.skills[index + 1] if index + 1 < len(task.skills) else None
        if nxt is not None and nxt.space == 'cartesian' and nxt.hand == skill.hand:
            towards, what = skill_goal(nxt, parameters), "the next skill's goal"
        elif nxt is None:
            pos, q_w = self.kin.fk(self.check_q(q_start), self.hand)
            towards, what = np.concatenate([pos, q_w]), 'its start'
        else:
            raise first
        for f in VIA_FRACTIONS:
            try:
                plan = self.plan_skill(skill, q_start, parameters=parameters,
                                       goal=blend_pose(goal, towards, f), duration=duration)
            except UnreachableError:
                continue
            return replace(plan, moved=f, moved_towards=what, moved_because=str(first))
        raise first

    def switch_goal(self, plan: SkillPlan, q_start: Any, t_switch: float,
                    parameters: Parameters) -> SkillPlan:
        """Re-plan ``plan`` (started from ``q_start``) with a goal change at ``t_switch`` (s).

        The returned plan holds only the samples from ``t_switch`` on (times from the switch).
        The weights stay those of the running plan; only the goal moves (Eq. (10)).
        """
        skill = plan.skill
        new_goal = skill_goal(skill, parameters)
        frame = skill_frame(skill, plan.parameters)     # the running plan's frame
        dmp = generalized_dmp(skill, plan.parameters, shape=plan.shape)
        assert isinstance(dmp, CartesianDMP)
        q0 = self.check_q(q_start)
        factor = plan.joints.retime_factor
        tau = plan.duration / factor
        ts = t_switch / factor
        tr = to_world(frame, dmp.rollout(
            relative(frame, plan.poses[0]), relative(frame, plan.goal), duration=tau,
            dt=self.dt, t_end=max(tau, ts) + self.settle,
            goal_changes=[(ts, relative(frame, new_goal))],
            goal_switching=self.goal_switching))
        k = int(np.searchsorted(tr.t, ts - 1e-9))
        q_seed = q0.copy()
        idx = self.kin.joint_indices(self.joints)
        k_old = min(int(np.searchsorted(plan.t, t_switch - 1e-9)), len(plan.t) - 1)
        q_seed[idx] = plan.joints.q[k_old]
        return self._finish(skill, tr.t[k:] - tr.t[k], tr.poses[k:], q_seed, tau, new_goal,
                            parameters=plan.parameters, min_factor=factor, shape=plan.shape)
