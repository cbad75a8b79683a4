r"""From segmented demonstrations to a :class:`~lfd_ros.core.skills.task.Task`.

Only what a person's recording holds is used: the sensor topics and the recorded object poses.
The task parameters of each demonstration are *perceived*
(:mod:`lfd_ros.core.skills.task_parameters`: each object's pose when it was grasped and when it
was released); the recording request's typed parameters are annotations, compared with the
perceived ones (a warning when more than ``tolerance`` apart). The skills are cut by the
segmenter (BOCPDMS with the sensory filter, ``segmentation='bocpd'``, the default); the
demonstrations' ground-truth phases cut them only when asked (``'ground_truth'``, for
evaluation). Skills are named from what they do (:func:`segment_label`: the gripper, the
grasped object's motion and the perceived grasp and release), never from phase names. The
feature selection (``features``) says which hand the task is about (the prefixes of the
selected features) and which features recognition compares, and is stored with the task; the
segments are cut and matched on what the skills reproduce, that hand's position and gripper.

Each agreed segment gives one Cartesian skill of the grasping hand (position + orientation
quaternion features) fitted over every demonstration (Eqs. (6)-(7) of [1]_ over all samples),
plus one fit per demonstration for the regression of weights on task parameters. The skill's
task frame is the one among the perceived parameters' frames and the world
(:func:`~lfd_ros.core.skills.task_parameters.candidate_frames`) in which the segment's end pose
varies least across demonstrations: the grasp follows the object, the place its goal. The skill
is learned in its task frame (each demonstration's poses expressed in that demonstration's
frame), so the whole motion, not only its goal, turns and moves with the frame. The gripper is
a skill channel: its command (0 open .. 1 closed) at the start and the end of each segment
and, when it opens or closes within the segment, the mean fraction of the segment at which it
does.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Secs. II-B, III-D.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.dmp import CartesianDMP
from lfd_ros.core.dmp import quaternion as quat
from lfd_ros.core.dmp.cartesian import mean_quaternion
from lfd_ros.core.errors import ChoiceError
from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.frames import POSITION_ONLY, frame_pose, parameter_vector, relative
from lfd_ros.core.skills.segments import match_segments
from lfd_ros.core.skills.task import POSE_DIMENSIONS, Skill, Task
from lfd_ros.core.skills.task_parameters import (
    DEFAULT_OBJECT_TOPICS,
    PerceivedParameters,
    candidate_frames,
    object_poses,
    perceive,
    settled,
)

POSE_FEATURES = ('position_x', 'position_y', 'position_z', 'orientation_w', 'orientation_x',
                 'orientation_y', 'orientation_z')


#: the skills' DMPs carry the start term (Eq. (2) of Pastor et al. 2009, see
#: lfd_ros.core.dmp.discrete): their forcing terms hold each movement's shape, not the
#: demonstrated distance, so a skill started much nearer its goal than in the demonstrations
#: (an object close to the hand) does not first move away from it
START_TERM = True

#: the least change of the gripper opening (m) that is a gripper opening or closing; less is
#: the fingers giving under a contact (a push with the open hand)
GRIPPER_TRAVEL = 0.015

#: skill words of a task whose interaction is contact without a grip (the gripper never
#: closes): the held segment between contact onset and release pushes rather than transports
CONTACT_WORDS = {'grasp': 'contact', 'transport': 'push', 'hold': 'press'}


def hand_poses(demo: Demonstration, hand: str) -> np.ndarray:
    """The ``hand``'s poses in ``demo``, an (n, 7) array ``x y z qw qx qy qz``.

    Raises:
        SkillError: the demonstration lacks hand pose features.
    """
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
    if hi - lo < GRIPPER_TRAVEL:   # it never opened or closed: open throughout (a push)
        return [np.zeros(d.n_samples) for d in demos]
    span = hi - lo
    return [np.clip((hi - c) / span, 0.0, 1.0) for c in cols]


def ground_truth_changepoints(demos: Sequence[Demonstration], features: Sequence[str]
                              ) -> list[list[int]]:
    """The ground-truth phase changes of each demonstration (for evaluation only: a person's
    recording has none).

    Raises:
        SkillError: the demonstration has no ground-truth phases (use segmentation='bocpd').
    """
    missing = [d.name for d in demos if d.phases is None]
    if missing:
        msg = (f'the demonstrations {missing[:5]} have no ground-truth phases '
               "(segmentation='ground_truth' is for evaluating on scripted demonstrations; "
               "use segmentation='bocpd')")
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


#: how the skills are cut: the segmenter (default) or, for evaluation, the ground truth
SEGMENTATIONS = {'bocpd': bocpd_changepoints, 'ground_truth': ground_truth_changepoints,
                 'phases': ground_truth_changepoints}
#: the canonical name of each segmentation key (``'phases'`` is an alias)
SEGMENTATION_NAMES = {'bocpd': 'bocpd', 'ground_truth': 'ground_truth',
                      'phases': 'ground_truth'}


def merge_short_segments(bounds: list[list[int]], lengths: Sequence[int],
                         min_samples: int) -> list[list[int]]:
    """Drop, in every demonstration at once, the boundary of any segment shorter than
    ``min_samples`` in some demonstration (the shorter neighbour absorbs it), so the skills
    stay matched across demonstrations and each has enough samples to fit a DMP."""
    bounds = [list(b) for b in bounds]
    while bounds and bounds[0]:
        worst, where = None, None
        for j, (b, n) in enumerate(zip(bounds, lengths, strict=False)):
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


def feature_hand(features: Sequence[str]) -> str | None:
    """The hand the selected features are mostly about (``right_hand/...``,
    ``wrench/right_hand/...`` -> ``right``), or None when none names a hand."""
    counts: dict[str, int] = {}
    for f in features:
        for part in f.split('/')[:2]:
            if part.endswith('_hand') and len(part) > 5:
                counts[part[:-5]] = counts.get(part[:-5], 0) + 1
                break
    if not counts:
        return None
    return max(sorted(counts), key=counts.__getitem__)


def segment_label(closed: np.ndarray, obj: np.ndarray | None, a: int, b: int,
                  grasp: int, release: int, *, move: float = 0.01) -> str:
    """What a segment ``[a, b)`` does, from signals: the gripper (``closed`` per sample), the
    grasped object's positions ``obj`` (n, 3) and the perceived grasp and release samples.

    Open then closed: ``grasp``; closed then open: ``release``; closed throughout: ``lift`` /
    ``place`` when the object mostly rises / descends by more than 2 cm, ``transport`` when it
    moves otherwise, ``hold`` when it stays (within ``move``); open throughout: ``reach``
    before the grasp, ``retreat`` after the release.
    """
    n = b - a
    edge = max(1, n // 10)
    c0 = bool(np.mean(closed[a:a + edge]) >= 0.5)
    c1 = bool(np.mean(closed[b - edge:b]) >= 0.5)
    if not c0 and c1:
        return 'grasp'
    if c0 and not c1:
        return 'release'
    if c0 and c1:
        if obj is None:
            return 'transport'
        seg = obj[a:b]
        if float(np.max(np.linalg.norm(seg - seg[0], axis=1))) < move:
            return 'hold'
        dz = float(seg[-1, 2] - seg[0, 2])
        dxy = float(np.linalg.norm(seg[-1, :2] - seg[0, :2]))
        if dz > 0.02 and dz > dxy:
            return 'lift'
        if dz < -0.02 and -dz > dxy:
            return 'place'
        return 'transport'
    return 'reach' if (a + b) / 2 < (grasp + release) / 2 else 'retreat'


def segment_labels(demos: Sequence[Demonstration], bounds: Sequence[Sequence[int]],
                   grips: Sequence[np.ndarray], perceived: Sequence[PerceivedParameters],
                   has_gripper: bool, contact_only: bool = False) -> list[str]:
    """One label per agreed segment: the most frequent :func:`segment_label` over the
    demonstrations (ties: the first demonstration's); with ``contact_only`` (the gripper never
    closed: the object was touched, not grasped) in the words of :data:`CONTACT_WORDS`."""
    per_demo = []
    for d, b, g, p in zip(demos, bounds, grips, perceived, strict=False):
        tr = p.primary_track
        obj = object_poses(d, tr.prefix)
        if has_gripper:
            closed = g >= 0.5
        else:                      # no gripper signal: held between the perceived events
            closed = np.zeros(d.n_samples, dtype=bool)
            closed[tr.grasp_index:tr.release_index] = True
        edges = [0, *b, d.n_samples]
        per_demo.append([segment_label(closed, None if obj is None else obj[:, :3],
                                       edges[s], edges[s + 1], tr.grasp_index,
                                       tr.release_index) for s in range(len(edges) - 1)])
    out = []
    for s in range(len(per_demo[0])):
        votes = [lab[s] for lab in per_demo]
        label = max(dict.fromkeys(votes), key=votes.count)
        out.append(CONTACT_WORDS.get(label, label) if contact_only else label)
    return out


def learn_task(demos: Sequence[Demonstration], *, task: str | None = None,
               changepoints: Sequence[Sequence[int]] | None = None,
               features: Sequence[str] = (), hand: str | None = None, n_basis: int = 30,
               n_segments: int | None = None, min_samples: int = 10,
               segmentation: str = 'bocpd',
               object_topics: Sequence[str] = DEFAULT_OBJECT_TOPICS,
               tolerance: float = 0.01, max_drift: float = 0.03) -> Task:
    """Learn a task from demonstrations (module docstring).

    Args:
        demos: the demonstrations of one task.
        task: its name (default: the demonstrations').
        changepoints: per demonstration (sample indices); None: from ``segmentation``.
        features: the feature selection (e.g. the feature scorer's); empty: the hand position.
        hand: the hand the skills drive; None: the selection's, else the hand that grasped the
            object.
        segmentation: a key of :data:`SEGMENTATIONS`: ``'bocpd'`` (the segmenter, default) or
            ``'ground_truth'`` (alias ``'phases'``: the recorded phases, for evaluation).
        object_topics: the PoseStamped topics of the objects (perception).
        tolerance: distance (m) beyond which an annotated parameter gets a warning.
        max_drift: a demonstration whose object moved farther (m) after it was released (it
            fell or slid away) is left out, with a warning
            (:func:`~lfd_ros.core.skills.task_parameters.settled`).

    Raises:
        SkillError: no demonstrations, no hand pose, no object pose stream or no object moved
            (:class:`~lfd_ros.core.skills.task_parameters.TaskParameterError`, naming the bag),
            unusable segments.
    """
    selected = _selected_features(demos, features, segmentation)
    name = task or demos[0].task
    hand = hand or feature_hand(selected)
    perceived = perceive(demos, object_topics=object_topics,
                         hands=[hand] if hand else None, tolerance=tolerance)
    demos, perceived, changepoints, left_out = _settled_only(demos, perceived, changepoints,
                                                             max_drift)
    hand = _grasping_hand(perceived) if hand is None else hand
    params = [p.parameters() for p in perceived]
    warnings = [*left_out, *(w for p in perceived for w in p.warnings)]
    frames = candidate_frames(params[0])
    parameter_frames = tuple(f for f in frames if f != 'world')
    poses = [hand_poses(d, hand) for d in demos]
    position = [f'{hand}_hand/{f}' for f in POSE_FEATURES[:3]]
    feats = selected or position
    method, bounds, grips, labels, has_gripper = _cut(
        demos, perceived, changepoints, position, hand=hand, segmentation=segmentation,
        n_segments=n_segments, min_samples=min_samples)
    theta = np.array([parameter_vector(p, parameter_frames) for p in params])
    signals = tuple(f'{hand}_hand/{f}' for f in POSE_FEATURES) + (
        (f'{hand}_hand/gripper_opening',) if has_gripper else ())
    skills = [_fit_skill(_segment_samples(demos, bounds, poses, grips, s, min_samples), params,
                         frames, name=f'{name}/{s:02d}_{labels[s]}', task=name, index=s,
                         n_basis=n_basis, hand=hand, theta=theta,
                         parameter_frames=parameter_frames, signals=signals,
                         segmentation=method)
              for s in range(len(bounds[0]) + 1)]
    return Task(name=name, robot=demos[0].robot, skills=skills, features=tuple(feats),
                n_demonstrations=len(demos), learned_at=time.time(),
                templates=[np.column_stack([d.column(f) for f in feats]) for d in demos],
                warnings=warnings, parameters=params)


def _selected_features(demos: Sequence[Demonstration], features: Sequence[str],
                       segmentation: str) -> list[str]:
    """The features of the selection that every demonstration has (refused: an unknown
    segmentation, no demonstrations, none of a non-empty selection)."""
    if segmentation not in SEGMENTATIONS:
        msg = f'unknown segmentation {segmentation!r}; valid: {sorted(SEGMENTATIONS)}'
        raise ChoiceError(msg)
    if not demos:
        msg = 'no demonstrations given'
        raise SkillError(msg)
    selected = [f for f in features if all(d.has(f) for d in demos)]
    if features and not selected:
        msg = (f'none of the selected features {list(features)[:6]} is in every '
               'demonstration')
        raise SkillError(msg)
    return selected


def _settled_only(demos: Sequence[Demonstration], perceived: list[PerceivedParameters],
                  changepoints: Sequence[Sequence[int]] | None, max_drift: float,
                  ) -> tuple[Sequence[Demonstration], list[PerceivedParameters],
                             Sequence[Sequence[int]] | None, list[str]]:
    """The demonstrations (their perception, their changepoints) whose object stayed where it
    was released, and the warnings about those left out
    (:func:`~lfd_ros.core.skills.task_parameters.settled`)."""
    keep, left_out = settled(perceived, max_drift=max_drift)
    if left_out:        # the object fell or slid away after the release: not learned from
        demos = [demos[j] for j in keep]
        perceived = [perceived[j] for j in keep]
        if changepoints is not None:
            changepoints = [changepoints[j] for j in keep]
    return demos, perceived, changepoints, left_out


def _grasping_hand(perceived: Sequence[PerceivedParameters]) -> str:
    """The hand that grasped the object in most demonstrations (ties: the first's; none:
    'right')."""
    votes = [p.primary_track.hand for p in perceived if p.primary_track.hand]
    return max(dict.fromkeys(votes), key=votes.count) if votes else 'right'


class _Cut(NamedTuple):
    """The demonstrations cut into matched segments: how (``method``), the segment bounds of
    each, its gripper command, each segment's label, whether the hand has a gripper signal."""

    method: str
    bounds: list[list[int]]
    grips: list[np.ndarray]
    labels: list[str]
    has_gripper: bool


def _cut(demos: Sequence[Demonstration], perceived: Sequence[PerceivedParameters],
         changepoints: Sequence[Sequence[int]] | None, position: Sequence[str], *, hand: str,
         segmentation: str, n_segments: int | None, min_samples: int) -> _Cut:
    """Cut the demonstrations at ``changepoints`` (None: from ``segmentation``), match and
    merge their segments, label them."""
    # the skills are cut and matched on what they reproduce, the hand's position and its
    # gripper (the selection decides which hand, and what recognition compares): cut on a
    # selection of velocities (the feature scorer's on a loaded machine's demonstrations),
    # the grasp and the release were lost and no execution succeeded (0 of 6; 6 of 6 so)
    has_gripper = all(d.has(f'{hand}_hand/gripper_opening') for d in demos)
    cutting = [*position, *([f'{hand}_hand/gripper_opening'] if has_gripper else [])]
    method = 'given' if changepoints is not None else SEGMENTATION_NAMES[segmentation]
    if changepoints is None:
        changepoints = SEGMENTATIONS[segmentation](demos, cutting)
    arrays = [np.column_stack([d.column(f) for f in cutting]) for d in demos]
    bounds = merge_short_segments(match_segments(arrays, changepoints, n_segments=n_segments),
                                  [d.n_samples for d in demos], min_samples)
    grips = gripper_command(demos, hand)
    gripped = any(float(g.max()) >= 0.5 for g in grips)
    labels = segment_labels(demos, bounds, grips, perceived, has_gripper and gripped,
                            contact_only=has_gripper and not gripped)
    return _Cut(method, bounds, grips, labels, has_gripper)


class _SegmentSamples(NamedTuple):
    """Segment ``s`` of every demonstration: times from its start, hand poses, the gripper
    command at its start and end, where in it (0..1) the gripper switches (when it does)."""

    ts: list[np.ndarray]
    ys: list[np.ndarray]
    grip0: list[float]
    grip1: list[float]
    switches: list[float]


def _segment_samples(demos: Sequence[Demonstration], bounds: Sequence[Sequence[int]],
                     poses: Sequence[np.ndarray], grips: Sequence[np.ndarray], s: int,
                     min_samples: int) -> _SegmentSamples:
    """The samples of segment ``s`` of each demonstration (refused: one has fewer than
    ``min_samples``)."""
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
    return _SegmentSamples(ts, ys, grip0, grip1, switches)


def _fit_skill(seg: _SegmentSamples, params: Sequence[Mapping[str, Any]],
               frames: Sequence[str], *, name: str, task: str, index: int, n_basis: int,
               hand: str, theta: np.ndarray, parameter_frames: tuple[str, ...],
               signals: tuple[str, ...], segmentation: str) -> Skill:
    """The skill of one segment: its frame (:func:`choose_frame`), the Cartesian DMP of all
    its demonstrations in that frame and each one's weights, the gripper at its ends."""
    frame, goal_rel = choose_frame([y[-1] for y in seg.ys], params, frames)
    ys = [relative(frame_pose(frame, p), y) for p, y in zip(params, seg.ys, strict=False)]
    dmp = CartesianDMP(n_basis, start_term=START_TERM).fit(seg.ts, ys)
    demo_w = np.array([CartesianDMP(n_basis, start_term=START_TERM).fit(t, y).weights_
                       for t, y in zip(seg.ts, ys, strict=False)])
    return Skill(
        name=name, task=task, index=index, space='cartesian',
        dimensions=POSE_DIMENSIONS, frame=frame, n_basis=n_basis, duration=dmp.tau_,
        gripper_start=float(np.mean(seg.grip0)), gripper_end=float(np.mean(seg.grip1)),
        gripper_switch=float(np.mean(seg.switches)) if 2 * len(seg.switches) >= len(seg.ts)
        else -1.0, weights=dmp.weights_, start=dmp.y0_, goal=dmp.g_, goal_relative=goal_rel,
        demo_weights=demo_w, demo_parameters=theta, hand=hand,
        parameter_frames=parameter_frames, signals=signals, segmentation=segmentation,
        start_term=START_TERM)


def choose_frame(ends: Sequence[np.ndarray], parameters: Sequence[Mapping[str, Any]],
                 frames: Sequence[str] | None = None) -> tuple[str, np.ndarray]:
    """Task frame in which the end poses vary least, and the mean end pose in it.

    The candidates are ``frames`` (default: the frames the first demonstration's parameters
    define, then ``world``) and the position-only variant ``<f>:xy`` of each task frame; the
    spread is the mean variance of the end positions expressed in each demonstration's frame
    (ties go to a task frame rather than the world). A position-only frame that wins gives way
    to its turned frame when that one's spread plus ``TURN_SCALE^2`` times its mean squared
    end-orientation angle is no larger (the hand turns with the object: a grasp).
    """
    cands = tuple(frames) if frames is not None else candidate_frames(parameters[0])
    cands += tuple(f + POSITION_ONLY for f in cands
                   if f != 'world' and not f.endswith(POSITION_ONLY))
    found: dict[str, tuple[float, float, np.ndarray]] = {}
    best: tuple[float, str, np.ndarray] | None = None
    for frame in cands:
        rel = np.array([relative(frame_pose(frame, p), e)
                        for p, e in zip(parameters, ends, strict=False)])
        spread = float(np.mean(np.var(rel[:, :3], axis=0)))
        if frame == 'world':
            spread *= 1.0 + 1e-6  # ties go to a task frame
        mean = np.concatenate([rel[:, :3].mean(axis=0), mean_quaternion(rel[:, 3:])])
        found[frame] = (spread, _turn_spread(rel[:, 3:], mean[3:]), mean)
        if best is None or spread < best[0]:
            best = (spread, frame, mean)
    assert best is not None
    if best[1].endswith(POSITION_ONLY):
        # the turned frame instead when the end orientation follows it: compare position
        # spread + (TURN_SCALE * angle)^2 spread
        base = best[1][:-len(POSITION_ONLY)]
        cost = {f: found[f][0] + TURN_SCALE ** 2 * found[f][1] for f in (base, best[1])}
        if cost[base] <= cost[best[1]]:
            best = (found[base][0], base, found[base][2])
    return best[1], np.concatenate([best[2][:3], quat.normalize(best[2][3:])])


#: length (m) that turns an orientation spread (rad^2) into a position spread (m^2) in
#: :func:`choose_frame`: a turn of the hand by 1 rad counts as a 10 cm displacement
TURN_SCALE = 0.1


def _turn_spread(quats: np.ndarray, mean: np.ndarray) -> float:
    """Mean squared angle (rad^2) of ``quats`` from ``mean``."""
    m = quat.normalize(np.asarray(mean, dtype=float))
    dots = np.clip(np.abs(np.asarray(quats, dtype=float) @ m), 0.0, 1.0)
    return float(np.mean((2.0 * np.arccos(dots)) ** 2))
