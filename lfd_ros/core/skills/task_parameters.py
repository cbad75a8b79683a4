r"""Task parameters from perception: where each object was grasped and where it was released.

A person's recording has no typed task parameters: the object poses come from perception (the
recorded ``PoseStamped`` topics of the objects, ``/lfd/object/pose`` by default; on a real robot
the vision system publishes them). For each object stream ``<prefix>/position_x..orientation_z``
(:func:`lfd_ros.core.features.topic_prefix` of its topic) of a demonstration:

1. the object *moved* when its position left its initial one (the median of the first
   ``still_s`` seconds) by more than ``move_threshold``; the *motion onset* :math:`k_m` is the
   first sample farther than ``onset`` from it;
2. the grasping hand is the hand nearest the object at :math:`k_m`;
3. the *grasp* instant :math:`k_g` is the last start of a gripper closure
   (:func:`~lfd_ros.core.sensory.gripper_events`) or contact onset
   (:func:`~lfd_ros.core.sensory.contact_events` of its grip force, a break shorter than
   0.3 s not counted: :func:`debounce`) of that hand at or before :math:`k_m` (the
   object's pose before the fingers touch it; for a push with the open hand, the contact
   onset); without either, the last sample before
   :math:`k_m` within ``onset / 2`` of the initial position;
4. the *release* instant :math:`k_r` is the first start of a gripper opening or contact
   release after :math:`k_g` that comes at most ``still_s`` before the object's last motion
   :math:`k_l` (the last sample farther than ``onset`` from its final position): a contact
   that breaks and is made again while the object goes on moving (a push's contact chatter, a
   regrasp) is not the release; when no opening is that late, the first one after
   :math:`k_g`; without any, :math:`k_l`;
5. the *release pose* is the object's pose once it comes to rest after :math:`k_r` (the median
   over the first window of ``still_s`` seconds in which it moves less than ``rest_tolerance``;
   the last sample when it never rests); its *drift* is how far the object's position moved
   from :math:`k_r` to that rest (it fell, tipped over or slid away after it was let go).

An object that never moves is a fixture: its pose (median over the demonstration) is both its
grasp and its release pose. The *primary* object is the first configured one that moved in
every demonstration: its poses are the task parameters ``object_pose`` and ``goal_pose`` (the
ExecuteTask / PlanSkill interface); every other object ``p`` gives ``p_pose`` and
``p_goal_pose``. The candidate task frames are then ``object``, ``goal``, ``p``, ``p_goal``
and ``world`` (:func:`candidate_frames`). Poses are ``[x, y, z, qw, qx, qy, qz]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.features import topic_prefix
from lfd_ros.core.sensory import SensoryEvent, contact_events, gripper_events
from lfd_ros.core.skills.errors import SkillError

FloatArray = NDArray[np.float64]
DEFAULT_OBJECT_TOPICS = ('/lfd/object/pose',)
POSE_FIELDS = ('position_x', 'position_y', 'position_z', 'orientation_w', 'orientation_x',
               'orientation_y', 'orientation_z')
PRIMARY_KEYS = ('object_pose', 'goal_pose')
PRIMARY_FRAMES = ('object', 'goal')


class TaskParameterError(SkillError):
    """A demonstration's task parameters cannot be perceived (no object stream, nothing moved)."""


@dataclass(frozen=True)
class ObjectTrack:
    """What one object did in one demonstration (sample indices into the demonstration)."""

    prefix: str
    moved: bool
    displacement: float            # largest distance from its initial position (m)
    hand: str                      # the hand that grasped it ('' when it did not move)
    grasp_index: int
    release_index: int
    grasp_pose: FloatArray
    release_pose: FloatArray
    drift: float = 0.0             # distance (m) it moved after the release, to its rest


@dataclass(frozen=True)
class PerceivedParameters:
    """The perceived task parameters of one demonstration."""

    demo: str
    source: str
    objects: tuple[ObjectTrack, ...]
    primary: str                   # prefix of the primary object
    warnings: tuple[str, ...] = field(default=())

    @property
    def primary_track(self) -> ObjectTrack:
        return next(o for o in self.objects if o.prefix == self.primary)

    def parameters(self) -> dict[str, list[float]]:
        """``object_pose`` / ``goal_pose`` of the primary object, ``<p>_pose`` /
        ``<p>_goal_pose`` of every other one."""
        out: dict[str, list[float]] = {}
        for o in self.objects:
            k_obj, k_goal = parameter_keys(o.prefix, self.primary)
            out[k_obj] = o.grasp_pose.tolist()
            out[k_goal] = o.release_pose.tolist()
        return out

    def frames(self) -> tuple[str, ...]:
        return tuple(f for o in self.objects for f in frame_names(o.prefix, self.primary))


def parameter_keys(prefix: str, primary: str) -> tuple[str, str]:
    """Parameter keys (grasp pose, release pose) of object ``prefix``."""
    if prefix == primary:
        return PRIMARY_KEYS
    return f'{prefix}_pose', f'{prefix}_goal_pose'


def frame_names(prefix: str, primary: str) -> tuple[str, str]:
    """Frame names (the object at grasp, its release pose) of object ``prefix``."""
    if prefix == primary:
        return PRIMARY_FRAMES
    return prefix, f'{prefix}_goal'


def candidate_frames(parameters: Mapping[str, Any]) -> tuple[str, ...]:
    """The task frames the parameters define (``<f>_pose`` -> ``f``), then ``world``."""
    frames = [k[:-5] for k in parameters if k.endswith('_pose')]
    return (*frames, 'world')


def object_prefixes(topics: Sequence[str]) -> list[str]:
    """Feature prefixes of object pose topics: ``/lfd/object/pose`` -> ``object``.

    Raises:
        TaskParameterError: a topic not of the form /lfd/<name>/pose, or no topic.
    """
    out = []
    for t in topics:
        p = topic_prefix(t)
        if p is None or not t.rstrip('/').endswith('/pose'):
            msg = (f'object topic {t!r} is not of the form /lfd/<name>/pose (its poses would not '
                   'become features)')
            raise TaskParameterError(msg)
        if p not in out:
            out.append(p)
    if not out:
        msg = 'no object pose topics configured (e.g. /lfd/object/pose)'
        raise TaskParameterError(msg)
    return out


def where(demo: Demonstration | PerceivedParameters) -> str:
    """'demonstration NAME (bag PATH)', for messages."""
    name, source = (demo.demo, demo.source) if isinstance(demo, PerceivedParameters) \
        else (demo.name, demo.source)
    return f'demonstration {name!r}' + (f' (bag {source})' if source else '')


def object_poses(demo: Demonstration, prefix: str) -> FloatArray | None:
    names = [f'{prefix}/{f}' for f in POSE_FIELDS]
    if not all(demo.has(n) for n in names):
        return None
    x = np.column_stack([demo.column(n) for n in names])
    x[:, 3:] /= np.maximum(np.linalg.norm(x[:, 3:], axis=1, keepdims=True), 1e-12)
    return x


def hands_of(demo: Demonstration) -> list[str]:
    """Hands with a recorded position (``<h>_hand/position_x..z``), by name."""
    return sorted(n[:-len('_hand/position_x')] for n in demo.feature_names
                  if n.endswith('_hand/position_x')
                  and demo.has(n[:-1] + 'y') and demo.has(n[:-1] + 'z'))


def _mean_pose(x: FloatArray) -> FloatArray:
    pos = np.median(x[:, :3], axis=0)
    q = x[:, 3:].copy()
    q[np.einsum('ij,j->i', q, q[len(q) // 2]) < 0] *= -1     # one hemisphere
    qm = q.mean(axis=0)
    qm /= max(float(np.linalg.norm(qm)), 1e-12)
    return np.concatenate([pos, qm])


def debounce(events: Sequence[SensoryEvent], gap: int) -> list[SensoryEvent]:
    """Contact events with every release that is followed by an onset within ``gap`` samples
    dropped, with that onset: a contact that breaks for less than ``gap`` (a pushing finger's
    chatter) is one contact."""
    out: list[SensoryEvent] = []
    for e in events:
        if (e.kind == 'contact_onset' and out and out[-1].kind == 'contact_release'
                and e.index - out[-1].index < gap):
            out.pop()
            continue
        out.append(e)
    return out


def _events(demo: Demonstration, hand: str, kinds: tuple[str, ...],
            gap_s: float = 0.3) -> list[int]:
    out: list[int] = []
    opening, force = f'{hand}_hand/gripper_opening', f'{hand}_hand/grip_force'
    if demo.has(opening):
        out += [e.index for e in gripper_events(demo.column(opening)) if e.kind in kinds]
    if demo.has(force):
        gap = max(1, int(round(gap_s * (demo.rate or 100.0))))
        out += [e.index for e in debounce(contact_events(demo.column(force)), gap)
                if e.kind in kinds]
    return sorted(out)


def track_object(demo: Demonstration, prefix: str, *, move_threshold: float = 0.02,
                 onset: float = 0.005, still_s: float = 0.2, rest_tolerance: float = 0.002,
                 hands: Sequence[str] | None = None) -> ObjectTrack | None:
    """What object ``prefix`` did in ``demo`` (None when the demonstration has no such stream);
    the module docstring gives the rules."""
    x = object_poses(demo, prefix)
    if x is None:
        return None
    n = len(x)
    rate = demo.rate or 100.0
    w = max(1, int(round(still_s * rate)))
    p0 = np.median(x[:w, :3], axis=0)
    d0 = np.linalg.norm(x[:, :3] - p0, axis=1)
    disp = float(d0.max())
    if disp <= move_threshold:
        pose = _mean_pose(x)
        return ObjectTrack(prefix, False, disp, '', 0, n - 1, pose, pose.copy())
    k_move = int(np.argmax(d0 > onset))
    candidates = [h for h in (hands or hands_of(demo)) if h in hands_of(demo)]
    hand = ''
    if candidates:
        dist = [np.linalg.norm(np.array([demo.column(f'{h}_hand/position_{c}')[k_move]
                                         for c in 'xyz']) - x[k_move, :3]) for h in candidates]
        hand = candidates[int(np.argmin(dist))]
    closes = [k for k in _events(demo, hand, ('gripper_close', 'contact_onset'))
              if k <= k_move] if hand else []
    if closes:
        k_grasp = closes[-1]
    else:
        still = np.flatnonzero(d0[:k_move + 1] <= onset / 2)
        k_grasp = int(still[-1]) if still.size else 0
    opens = [k for k in _events(demo, hand, ('gripper_open', 'contact_release'))
             if k > k_grasp] if hand else []
    p_end = x[-1, :3]
    far = np.flatnonzero(np.linalg.norm(x[:, :3] - p_end, axis=1) > onset)
    k_last = min(int(far[-1]) + 1 if far.size else n - 1, n - 1)
    # a release after which the object still moves was not the release (contact chatter of
    # a push, a regrasp): the first one at most ``still_s`` before the object's last motion
    final = [k for k in opens if k >= k_last - w]
    if final:
        k_release = final[0]
    elif opens:
        k_release = opens[0]
    else:
        k_release = k_last
    a = max(0, k_grasp - w + 1)
    grasp_pose = _mean_pose(x[a:k_grasp + 1])
    release_pose = x[-1].copy()
    for k in range(k_release, n - w + 1):
        win = x[k:k + w, :3]
        if float(np.max(np.linalg.norm(win - win[0], axis=1))) < rest_tolerance:
            release_pose = _mean_pose(x[k:k + w])
            break
    drift = float(np.linalg.norm(release_pose[:3] - x[k_release, :3]))
    return ObjectTrack(prefix, True, disp, hand, int(k_grasp), int(k_release), grasp_pose,
                       release_pose, drift)


def _is_given(pose: Any) -> bool:
    """An annotation counts as given unless it is the default pose (origin, identity)."""
    try:
        p = np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return False
    if p.shape[0] != 7 or not np.all(np.isfinite(p)):
        return False
    return not (np.allclose(p[:3], 0.0) and np.allclose(np.abs(p[3:]), [1, 0, 0, 0]))


def annotation_warnings(demo: Demonstration, parameters: Mapping[str, Sequence[float]], *,
                        tolerance: float = 0.01) -> list[str]:
    """Warnings for the demonstration's typed parameters (``demo.parameters``: the recording
    request's annotations) farther than ``tolerance`` (m) from the perceived ones."""
    out = []
    for key, given in sorted(demo.parameters.items()):
        if key not in parameters or not _is_given(given):
            continue
        d = float(np.linalg.norm(np.asarray(given, dtype=float)[:3]
                                 - np.asarray(parameters[key], dtype=float)[:3]))
        if d > tolerance:
            msg = (f'{where(demo)}: the annotated {key} is {d * 100:.1f} cm from the perceived '
                   f'one ({np.round(parameters[key][:3], 3).tolist()}; tolerance '
                   f'{tolerance * 100:.0f} cm); the perceived pose is used')
            out.append(msg)
    return out


def perceive(demos: Sequence[Demonstration], *,
             object_topics: Sequence[str] = DEFAULT_OBJECT_TOPICS,
             hands: Sequence[str] | None = None, tolerance: float = 0.01,
             move_threshold: float = 0.02) -> list[PerceivedParameters]:
    """Perceived task parameters of every demonstration (module docstring).

    Raises :class:`TaskParameterError`, naming the bag, when a demonstration has none of the
    object streams or none of its objects moved, or when no object moved in every
    demonstration.
    """
    prefixes = object_prefixes(object_topics)
    tracks: list[dict[str, ObjectTrack]] = []
    for d in demos:
        found = {p: t for p in prefixes
                 if (t := track_object(d, p, hands=hands, move_threshold=move_threshold))
                 is not None}
        if not found:
            msg = (f'{where(d)} has no object pose ({", ".join(object_topics)} not recorded: '
                   f'expected features {prefixes[0]}/position_x..orientation_z); the task '
                   'parameters come from the recorded object poses')
            raise TaskParameterError(msg)
        if not any(t.moved for t in found.values()):
            far = max(t.displacement for t in found.values())
            msg = (f'{where(d)}: no object moved (at most {far * 100:.1f} cm from where it '
                   f'started, a grasp moves it more than {move_threshold * 100:.0f} cm): '
                   'nothing was grasped to learn from')
            raise TaskParameterError(msg)
        tracks.append(found)
    common = [p for p in prefixes if all(p in t for t in tracks)]
    moving = [p for p in common if all(t[p].moved for t in tracks)]
    if not moving:
        first = prefixes[0]
        still = [demos[j].source or demos[j].name for j, t in enumerate(tracks)
                 if first not in t or not t[first].moved]
        msg = (f'no object moved in every demonstration (object {first!r} did not in '
               f'{still[:5]}); learn from demonstrations of one task')
        raise TaskParameterError(msg)
    primary = moving[0]
    out = []
    for d, found in zip(demos, tracks, strict=False):
        p = PerceivedParameters(d.name, d.source, tuple(found[k] for k in common), primary)
        warn = annotation_warnings(d, p.parameters(), tolerance=tolerance)
        out.append(PerceivedParameters(p.demo, p.source, p.objects, primary, tuple(warn)))
    return out


def settled(perceived: Sequence[PerceivedParameters], *,
            max_drift: float = 0.03) -> tuple[list[int], list[str]]:
    """The demonstrations whose primary object stayed where it was let go (its drift after
    the release at most ``max_drift`` m), and a warning for each of the others (the object
    fell, tipped over or slid away: what was demonstrated is not where the object ended up).

    Raises:
        TaskParameterError: demonstrations were left out and fewer than two (of two or more;
            of one: none) are left.
    """
    keep, warnings = [], []
    for j, p in enumerate(perceived):
        track = p.primary_track
        if track.drift <= max_drift:
            keep.append(j)
            continue
        warnings.append(f'{where(p)} left out: the {track.prefix} moved '
                        f'{track.drift * 100:.1f} cm after it was released (more than '
                        f'{max_drift * 100:.0f} cm: it fell or slid away)')
    if warnings and len(keep) < min(2, len(perceived)):
        msg = (f'only {len(keep)} of {len(perceived)} demonstrations left the object where it '
               f'was released: ' + '; '.join(warnings[:3]))
        raise TaskParameterError(msg)
    return keep, warnings
