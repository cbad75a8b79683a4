"""Skill plans chained into one (the skill server's PlanSkill answer for a whole task)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.planner import SkillPlan


def chain_plans(plans: Sequence[SkillPlan]) -> SkillPlan:
    """One plan of several planned one after the other: each plan's times offset by the end
    times of those before it, the duplicated first sample of each later plan dropped (it is the
    previous plan's last). The first plan's skill and metadata stand for all; ``q_end`` is the
    last plan's.

    Raises:
        SkillError: no plans.
    """
    if not plans:
        msg = 'no plans to chain: expected at least one'
        raise SkillError(msg)
    if len(plans) == 1:
        return plans[0]
    ts, qs, qds, grips, poses, offset = [], [], [], [], [], 0.0
    for i, pl in enumerate(plans):
        k = 0 if i == 0 else 1      # drop the duplicated joint sample
        ts.append(pl.joints.t[k:] + offset)
        qs.append(pl.joints.q[k:])
        qds.append(pl.joints.qd[k:])
        grips.append(pl.gripper[k:])
        poses.append(pl.poses[k:])
        offset += float(pl.joints.t[-1])
    joints = replace(plans[0].joints, t=np.concatenate(ts), q=np.vstack(qs),
                     qd=np.vstack(qds))
    return replace(plans[0], t=joints.t, poses=np.vstack(poses), joints=joints,
                   gripper=np.concatenate(grips), q_end=plans[-1].q_end)


def chain_poses(plans: Sequence[SkillPlan]) -> tuple[np.ndarray, np.ndarray]:
    """The Cartesian paths of plans executed one after the other: all their poses ``(n, 7)``
    and their times (s from the first plan's start, each plan's offset by the end times of
    those before it; no sample dropped)."""
    poses, times, offset = [], [], 0.0
    for pl in plans:
        poses.append(pl.poses)
        times.append(pl.joints.t + offset)
        offset += float(pl.joints.t[-1])
    return np.vstack(poses), np.concatenate(times)
