r"""From segmented demonstrations to a :class:`~lfd_ros.core.skills.task.Task`.

Each agreed segment gives one Cartesian skill of the grasping hand (position + orientation
quaternion features) fitted over every demonstration (Eqs. (6)-(7) of [1]_ over all samples),
plus one fit per demonstration for the regression of weights on task parameters. The skill's
task frame is the one (world, object, goal) in which the segment's end pose varies least across
demonstrations: the grasp follows the object, the place follows the goal. The skill is learned
in its task frame (each demonstration's poses expressed in that demonstration's frame), so the
whole motion, not only its goal, turns and moves with the frame. The gripper is a skill
channel: its command (0 open .. 1 closed) at the start and the end of each segment and, when
it opens or closes within the segment, the mean fraction of the segment at which it does.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Secs. II-B, III-D.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dmp import CartesianDMP
from lfd_ros.core.dmp.cartesian import mean_quaternion
from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.frames import FRAMES, frame_pose, parameter_vector, relative
from lfd_ros.core.skills.segments import match_segments
from lfd_ros.core.skills.task import POSE_DIMENSIONS, Skill, Task

POSE_FEATURES = ('position_x', 'position_y', 'position_z', 'orientation_w', 'orientation_x',
                 'orientation_y', 'orientation_z')


def hand_poses(demo: Demonstration, hand: str) -> np.ndarray:
    names = [f'{hand}_hand/{f}' for f in POSE_FEATURES]
    missing = [n for n in names if not demo.has(n)]
    if missing:
        msg = f'demonstration {demo.name!r} lacks hand pose features {missing}'
        raise SkillError(msg)
    return np.column_stack([demo.column(n) for n in names])


def gripper_command(demos: Sequence[Demonstration], hand: str) -> list[np.ndarray]:
    """Gripper command 0 (open) .. 1 (closed) per sample, from the opening feature."""
    name = f'{hand}_hand/gripper_opening'
    if not all(d.has(name) for d in demos):
        return [np.zeros(d.n_samples) for d in demos]
    cols = [d.column(name) for d in demos]
    lo = min(float(c.min()) for c in cols)
    hi = max(float(c.max()) for c in cols)
    span = hi - lo if hi - lo > 1e-9 else 1.0
    return [np.clip((hi - c) / span, 0.0, 1.0) for c in cols]


def phase_changepoints(demos: Sequence[Demonstration], features: Sequence[str]
                       ) -> list[list[int]]:
    """The ground-truth phase changes of each demonstration."""
    if any(d.phases is None for d in demos):
        msg = 'no changepoints given and the demonstrations have no ground-truth phases ' \
              "(use segmentation='bocpd')"
        raise SkillError(msg)
    return [d.phase_boundaries() for d in demos]


def bocpd_changepoints(demos: Sequence[Demonstration], features: Sequence[str]
                       ) -> list[list[int]]:
    """Changepoints found by the segmenter (lfd_ros.core.bocpd, MAP segmentation with sensory
    filtering) on the selected features plus the gripper channel."""
    from lfd_ros.core.bocpd.segmentation import segment_demonstration
    out = []
    for d in demos:
        names = [f for f in features if d.has(f)]
        names += [f for f in d.feature_names if f.endswith('gripper_opening') and
                  f not in names]
        out.append(list(segment_demonstration(d, features=names).changepoints))
    return out


def auto_changepoints(demos: Sequence[Demonstration], features: Sequence[str]
                      ) -> list[list[int]]:
    """The ground-truth phases when every demonstration has them (the skills get the phase
    names), else the segmenter's changepoints (bags of a person teleoperating, say)."""
    if all(d.phases is not None for d in demos):
        return phase_changepoints(demos, features)
    return bocpd_changepoints(demos, features)


SEGMENTATIONS = {'phases': phase_changepoints, 'bocpd': bocpd_changepoints,
                 'auto': auto_changepoints}


def merge_short_segments(bounds: list[list[int]], lengths: Sequence[int],
                         min_samples: int) -> list[list[int]]:
    """Drop, in every demonstration at once, the boundary of any segment shorter than
    ``min_samples`` in some demonstration (the shorter neighbour absorbs it), so the skills
    stay matched across demonstrations and each has enough samples to fit a DMP."""
    bounds = [list(b) for b in bounds]
    while bounds and bounds[0]:
        worst, where = None, None
        for j, (b, n) in enumerate(zip(bounds, lengths)):
            edges = [0, *b, n]
            for s in range(len(edges) - 1):
                size = edges[s + 1] - edges[s]
                if size < min_samples and (worst is None or size < worst):
                    worst, where = size, (j, s, edges)
        if where is None:
            break
        j, s, edges = where
        n_b = len(bounds[0])
        if s == 0:
            k = 0                               # first segment: drop its end
        elif s == n_b:
            k = n_b - 1                         # last segment: drop its start
        else:                                   # merge into the shorter neighbour
            left = edges[s] - edges[s - 1]
            right = edges[s + 2] - edges[s + 1]
            k = s - 1 if left <= right else s
        for b in bounds:
            del b[k]
    return bounds


def learn_task(demos: Sequence[Demonstration], *, task: str | None = None,
               changepoints: Sequence[Sequence[int]] | None = None,
               features: Sequence[str] = (), hand: str = 'right', n_basis: int = 30,
               n_segments: int | None = None, phase_names: Sequence[str] | None = None,
               min_samples: int = 10, segmentation: str = 'phases') -> Task:
    """Learn a task from demonstrations and their changepoints.

    Without ``changepoints`` they come from ``segmentation`` (a key of :data:`SEGMENTATIONS`:
    the ground-truth ``'phases'``, the ``'bocpd'`` segmenter, or ``'auto'``: the phases when
    every demonstration has them, else the segmenter). Segments are matched with
    :func:`~lfd_ros.core.skills.segments.match_segments` (DTW over ``features``, default the
    hand position).
    """
    if segmentation not in SEGMENTATIONS:
        msg = f'unknown segmentation {segmentation!r}; valid: {sorted(SEGMENTATIONS)}'
        raise ValueError(msg)
    if not demos:
        msg = 'no demonstrations given'
        raise SkillError(msg)
    name = task or demos[0].task
    poses = [hand_poses(d, hand) for d in demos]
    for d in demos:
        for key in ('object_pose', 'goal_pose'):
            if key not in d.parameters:
                msg = f'demonstration {d.name!r} has no {key!r} in its parameters'
                raise SkillError(msg)
    feats = list(features) or [f'{hand}_hand/{f}' for f in POSE_FEATURES[:3]]
    if changepoints is None:
        changepoints = SEGMENTATIONS[segmentation](demos, feats)
        if phase_names is None and (segmentation == 'phases' or (
                segmentation == 'auto' and all(d.phases is not None for d in demos))):
            phase_names = list(demos[0].phase_names)
    arrays = [np.column_stack([d.column(f) for f in feats]) for d in demos]
    bounds = merge_short_segments(match_segments(arrays, changepoints, n_segments=n_segments),
                                  [d.n_samples for d in demos], min_samples)
    n_seg = len(bounds[0]) + 1
    grips = gripper_command(demos, hand)
    params = np.array([parameter_vector(d.parameters) for d in demos])
    skills = []
    for s in range(n_seg):
        ts, ys, grip0, grip1, switches = [], [], [], [], []
        for j, d in enumerate(demos):
            edges = [0, *bounds[j], d.n_samples]
            a, b = edges[s], edges[s + 1]
            if b - a < min_samples:
                msg = f'segment {s} of demonstration {d.name!r} has {b - a} samples, ' \
                      f'need {min_samples}'
                raise SkillError(msg)
            ts.append(d.t[a:b] - d.t[a])
            ys.append(poses[j][a:b])
            grip0.append(grips[j][a])
            grip1.append(grips[j][b - 1])
            g = grips[j][a:b] >= 0.5
            if g[0] != g[-1]:           # the gripper opens or closes in this segment
                switches.append(float(np.argmax(g != g[0])) / (b - a - 1))
        frame, goal_rel = choose_frame([y[-1] for y in ys], [d.parameters for d in demos])
        ys = [relative(frame_pose(frame, d.parameters), y) for d, y in zip(demos, ys)]
        dmp = CartesianDMP(n_basis).fit(ts, ys)
        demo_w = np.array([CartesianDMP(n_basis).fit(t, y).weights_ for t, y in zip(ts, ys)])
        label = (phase_names[s] if phase_names is not None and len(phase_names) == n_seg
                 else f'segment_{s}')
        skills.append(Skill(
            name=f'{name}/{s:02d}_{label}', task=name, index=s, space='cartesian',
            dimensions=POSE_DIMENSIONS, frame=frame, n_basis=n_basis, duration=dmp.tau_,
            gripper_start=float(np.mean(grip0)), gripper_end=float(np.mean(grip1)),
            gripper_switch=float(np.mean(switches)) if 2 * len(switches) >= len(demos)
            else -1.0, weights=dmp.weights_, start=dmp.y0_, goal=dmp.g_, goal_relative=goal_rel,
            demo_weights=demo_w, demo_parameters=params, hand=hand))
    return Task(name=name, robot=demos[0].robot, skills=skills, features=tuple(features),
                n_demonstrations=len(demos), learned_at=time.time(),
                templates=[np.column_stack([d.column(f) for f in feats]) for d in demos])


def choose_frame(ends: Sequence[np.ndarray], parameters: Sequence[dict]
                 ) -> tuple[str, np.ndarray]:
    """Task frame in which the end poses vary least, and the mean end pose in it."""
    best: tuple[float, str, np.ndarray] | None = None
    for frame in FRAMES:
        rel = np.array([relative(frame_pose(frame, p), e) for p, e in zip(parameters, ends)])
        spread = float(np.mean(np.var(rel[:, :3], axis=0)))
        if frame == 'world':
            spread *= 1.0 + 1e-6  # ties go to a task frame
        mean = np.concatenate([rel[:, :3].mean(axis=0), mean_quaternion(rel[:, 3:])])
        if best is None or spread < best[0]:
            best = (spread, frame, mean)
    assert best is not None
    return best[1], np.concatenate([best[2][:3], quat.normalize(best[2][3:])])
