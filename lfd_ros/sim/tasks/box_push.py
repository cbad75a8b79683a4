r"""The box-push task: push a box across the table to a goal line with the side of the hand.

No grasp: the gripper stays open, the outer face of a finger presses on the box's side and
contact force and friction carry it. The scene is the stick scene with the object a cube (7 cm,
0.8 kg: the push presses with about 5 N, clear of the contact threshold) whose own friction
(0.5, contact priority 1) is the one of its contacts, so it slides on
the table; the place target is drawn as a line through the goal pose along its x axis.

**Configurations**: the box at ``x`` 0.30-0.36 m, ``y`` -0.28 to -0.20 m (yaw +-0.25 rad), the
goal 10-13 cm further along +y (towards the robot's midline), its line across the push.

**Success** (:class:`PushMonitor`, from the box's own state and the fingers' contact only):
with :math:`\mathbf{d}` the unit push direction (box start to goal, in the table plane) and
:math:`\mathbf{e} = \mathbf{p} - \mathbf{g}` the box's final offset from the goal,

.. math::

    |\mathbf{e}\cdot\mathbf{d}| \le 2\ \mathrm{cm} \ \text{(on the line)}, \qquad
    |\mathbf{e}\times\mathbf{d}| \le 3\ \mathrm{cm} \ \text{(not pushed aside)},

the box was never lifted more than 1.5 cm (it slid, it was not carried), it ends upright (its
z axis within 15 deg of the world's, centre within 1 cm of the resting height) and no finger
touches it at the end.

**The scripted teleoperator** (:class:`BoxPushDemonstrator`), with the human-like variation of
:mod:`lfd_ros.sim.demonstrator` (jittered B-spline via points, minimum-jerk progress, per-demo
speed, hesitations, tremor): phases ``approach`` (beside the box, ``standoff`` behind its face),
``contact`` (a guarded move towards the box until a finger touches it), ``push`` (the hand keeps
its offset to the box, measured at contact, and carries it to the goal line), ``withdraw``
(backs off the face) and ``retreat`` (up and back). The phases are for scoring only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfd_ros.sim.demonstrator import (
    Command,
    Observation,
    Variation,
    _hand_yaw,
    _Motion,
    side_grasp_quat,
)
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.task import ConfigRanges, Outcome, TaskConfig

NAME = 'box_push'
PHASES = ('approach', 'contact', 'push', 'withdraw', 'retreat')

#: the scene changes of the task (lfd_ros.sim.scene.SceneConfig fields)
SCENE: dict[str, Any] = {'stick_half_size': (0.035, 0.035, 0.035), 'stick_mass': 0.8,
                         'stick_friction': (0.5, 0.005, 0.0001), 'object_priority': 1,
                         'goal_marker': 'line'}

#: where configurations are drawn (the demonstrated range)
RANGES = ConfigRanges(x=(0.30, 0.36), y=(-0.28, -0.20), yaw=(-0.25, 0.25),
                      goal_dx=(-0.01, 0.01), goal_dy=(0.10, 0.13), goal_yaw=(0.0, 0.0))

#: distance (m) from the hand's end-effector site to the outer face of a finger, open gripper
FINGER_FACE = 0.056
#: the hand's yaw while pushing: the fingers point forward, a finger's outer face on the box
PUSH_YAW = 0.0


@dataclass
class PushMonitor:
    """Judges a push from the box's own state (module docstring for the criterion)."""

    object_start: Sequence[float]
    goal: Sequence[float]
    rest_z: float
    line_tolerance: float = 0.02
    lateral_tolerance: float = 0.03
    lift_limit: float = 0.015
    tilt_limit: float = math.radians(15.0)
    max_lift_: float = 0.0
    touched_: bool = False
    _moved: float = field(default=0.0, repr=False)

    def observe(self, object_pose: Sequence[float], fingers_touching: int) -> None:
        lift = float(object_pose[2]) - float(self.object_start[2])
        self.max_lift_ = max(self.max_lift_, lift)
        self.touched_ = self.touched_ or fingers_touching > 0
        self._moved = max(self._moved, math.dist(object_pose[:2], self.object_start[:2]))

    def update(self, phase: str, object_pose: Sequence[float], fingers_touching: int) -> None:
        """:meth:`observe` with the old signature: ``phase`` is ignored."""
        del phase
        self.observe(object_pose, fingers_touching)

    def errors(self, object_pose: Sequence[float]) -> tuple[float, float]:
        """(along, lateral) offset (m) of the box from the goal, along the push direction."""
        s = np.asarray(self.object_start[:2], dtype=float)
        g = np.asarray(self.goal[:2], dtype=float)
        d = g - s
        n = float(np.linalg.norm(d))
        d = d / n if n > 1e-9 else np.array([0.0, 1.0])
        e = np.asarray(object_pose[:2], dtype=float) - g
        return float(e @ d), float(d[0] * e[1] - d[1] * e[0])

    def result(self, object_pose: Sequence[float], fingers_touching: int) -> Outcome:
        pose = tuple(float(v) for v in object_pose)
        along, lateral = self.errors(pose)
        w, x, y, _ = pose[3:7]
        up_z = 1.0 - 2.0 * (x * x + y * y)       # z component of the box's z axis
        tilt = math.acos(max(-1.0, min(1.0, up_z)))
        if self.max_lift_ > self.lift_limit:
            ok, msg = False, (f'the box was lifted {self.max_lift_ * 100:.1f} cm (a push slides '
                              f'it; limit {self.lift_limit * 100:.1f} cm)')
        elif tilt > self.tilt_limit or abs(pose[2] - self.rest_z) > 0.01:
            ok, msg = False, (f'the box is not upright on the table at the end (tilted '
                              f'{math.degrees(tilt):.0f} deg, centre at {pose[2]:.3f} m)')
        elif not self.touched_:
            ok, msg = False, 'the box was never touched'
        elif abs(along) > self.line_tolerance:
            where = 'short of' if along < 0 else 'beyond'
            ok, msg = False, (f'the box stopped {abs(along) * 100:.1f} cm {where} the goal line '
                              f'(tolerance {self.line_tolerance * 100:.0f} cm)')
        elif abs(lateral) > self.lateral_tolerance:
            ok, msg = False, (f'the box reached the line {abs(lateral) * 100:.1f} cm aside of '
                              f'the goal (tolerance {self.lateral_tolerance * 100:.0f} cm)')
        elif fingers_touching > 0:
            ok, msg = False, 'the hand still touches the box at the end'
        else:
            ok, msg = True, (f'pushed {self._moved * 100:.1f} cm, {along * 100:+.1f} cm from '
                             f'the goal line, {lateral * 100:+.1f} cm aside')
        return Outcome(ok, msg, self.max_lift_, abs(along), False, pose)


@dataclass(frozen=True)
class PushGeometry:
    """Distances of the push (m)."""

    standoff: float = 0.05        # approach point behind the box's face, along -push
    push_height: float = -0.008   # hand site above the box's centre (below it: no tipping)
    approach_lift: float = 0.06   # the approach arrives from above by this much
    overtravel: float = 0.015     # the guarded contact move goes this far past the face
    withdraw: float = 0.04
    retreat_back: float = 0.06
    retreat_up: float = 0.08


class BoxPushDemonstrator:
    """The scripted teleoperator of the push (module docstring). Same protocol as
    :class:`~lfd_ros.sim.demonstrator.StickGraspDemonstrator`: :meth:`start`, then
    :meth:`update` at the command rate; only hand pose targets and an open gripper are sent."""

    durations = {'approach': 2.4, 'contact': 1.2, 'push': 2.4, 'withdraw': 0.8,
                 'retreat': 1.4}

    def __init__(self, config: TaskConfig, *, rest_z: float, hand: str = 'right',
                 variation: Variation | None = None, geometry: PushGeometry | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.hand = hand
        self.rest_z = float(rest_z)
        self.var = variation if variation is not None else Variation()
        self.geo = geometry or PushGeometry()
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        self.speed = float(self.rng.uniform(*self.var.speed))
        f_lo, f_hi = self.var.tremor_frequency
        self._tremor = [(self.rng.uniform(f_lo, f_hi), self.rng.uniform(0, 2 * np.pi, 3),
                         self.rng.normal(0, 1, 3)) for _ in range(2)]
        self.phase_index = -1
        self._motion: _Motion | None = None
        self._phase_t0 = 0.0
        self._pose = np.zeros(4)
        self.done = False
        self.timeline: list[tuple[str, float]] = []
        s = np.asarray(config.object_pose[:2], dtype=float)
        g = np.asarray(config.goal_pose[:2], dtype=float)
        d = g - s
        n = float(np.linalg.norm(d))
        if n < 1e-6:
            msg = f'{config.demo_id}: the goal is where the box is; nothing to push'
            raise DemonstrationError(msg)
        self._dir = np.array([d[0] / n, d[1] / n, 0.0])
        self._offset = np.zeros(3)

    @property
    def phase(self) -> str:
        return PHASES[self.phase_index] if self.phase_index >= 0 else 'idle'

    def _duration(self, phase: str) -> float:
        return self.durations[phase] / self.speed * float(self.rng.uniform(0.9, 1.1))

    def _jit(self, scale: float = 1.0) -> np.ndarray:
        return self.rng.normal(0.0, self.var.jitter * scale, 3)

    def _hesitate(self) -> tuple[float, float] | None:
        if self.rng.random() < self.var.hesitation_probability:
            at = float(self.rng.uniform(0.35, 0.7))
            return (at, float(self.rng.uniform(*self.var.hesitation)))
        return None

    def tremor(self, t: float) -> np.ndarray:
        if self.var.tremor <= 0:
            return np.zeros(3)
        out = np.zeros(3)
        for f, phase, amp in self._tremor:
            out += amp * np.sin(2 * np.pi * f * t + phase)
        return self.var.tremor * out / len(self._tremor)

    def _plan(self, phase: str, t: float, obs: Observation) -> None:
        g = self.geo
        cur = self._pose.copy()
        yaw = PUSH_YAW
        box = np.asarray(obs.object_pose[:3], dtype=float)
        half = FINGER_FACE + _half_extent(obs.object_pose, self._dir)
        face = box - half * self._dir + np.array([0.0, 0.0, g.push_height])
        if phase == 'approach':
            pre = face - g.standoff * self._dir + self._jit() * np.array([1, 0.5, 0.5])
            above = pre + np.array([0, 0, g.approach_lift]) + self._jit(1.5)
            mid = 0.5 * (cur[:3] + above) + np.array([0, 0, 0.02]) + self._jit(2.0)
            pts = [cur, [*mid, yaw], [*above, yaw], [*pre, yaw]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t, self._hesitate())
        elif phase == 'contact':
            end = cur[:3] + (g.standoff + g.overtravel) * self._dir
            end[2] = cur[2]
            self._motion = _Motion(np.array([cur, [*end, yaw]]), self._duration(phase), t)
        elif phase == 'push':
            # keep the offset to the box the hand has now (the person watches the box)
            self._offset = cur[:3] - box
            goal = np.asarray(self.config.goal_pose[:3], dtype=float)
            end = goal + self._offset + self._jit(0.25) * np.array([1, 0.3, 0.3])
            end[2] = cur[2]
            mid = 0.5 * (cur[:3] + end) + self._jit(0.4) * np.array([1, 0, 0.5])
            pts = [cur, [*mid, yaw], [*end, yaw]]
            # a steady push: hesitations are for free-space movements (Variation)
            self._motion = _Motion(np.array(pts), self._duration(phase), t)
        elif phase == 'withdraw':
            back = cur[:3] - g.withdraw * self._dir + self._jit(0.3)
            self._motion = _Motion(np.array([cur, [*back, yaw]]), self._duration(phase), t)
        elif phase == 'retreat':
            up = cur[:3] + np.array([-g.retreat_back, 0.0, g.retreat_up]) + self._jit()
            mid = 0.5 * (cur[:3] + up) + np.array([0, 0, 0.02])
            pts = [cur, [*mid, yaw], [*up, yaw]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t)

    def start(self, t: float, hand_position: Sequence[float], hand_quat: Sequence[float],
              obs: Observation) -> Command:
        pos = np.asarray(hand_position, dtype=float)
        if pos.shape != (3,):
            msg = f'hand position must have 3 values, got {list(hand_position)}'
            raise DemonstrationError(msg)
        self._pose = np.array([*pos, _hand_yaw(hand_quat)])
        return self._enter(0, t, obs)

    def _enter(self, index: int, t: float, obs: Observation) -> Command:
        self.phase_index = index
        self._phase_t0 = t
        self.timeline.append((PHASES[index], t))
        self._plan(PHASES[index], t, obs)
        return self._command(t, True)

    def _command(self, t: float, changed: bool) -> Command:
        assert self._motion is not None
        p = self._motion(t)
        self._pose = p
        return Command(self.phase, self.phase_index, p[:3] + self.tremor(t),
                       side_grasp_quat(float(p[3])), 0.0, changed, self.done)

    def update(self, t: float, obs: Observation) -> Command:
        if self.phase_index < 0:
            msg = 'call start() before update()'
            raise DemonstrationError(msg)
        motion = self._motion
        assert motion is not None
        finished = t >= motion.end
        if self.phase == 'contact':
            # guarded move: the person stops when they see (or feel) the finger on the box
            finished = finished or (obs.fingers_touching > 0 and t - self._phase_t0 > 0.1)
        if finished and not self.done:
            if self.phase_index == len(PHASES) - 1:
                self.done = True
                return self._command(motion.end, False)
            return self._enter(self.phase_index + 1, t, obs)
        return self._command(min(t, motion.end) if self.done else t, False)


def _half_extent(object_pose: Sequence[float], direction: np.ndarray) -> float:
    """Half the box's extent along ``direction`` (its support in the table plane)."""
    w, x, y, z = (float(v) for v in object_pose[3:7])
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    hx, hy = SCENE['stick_half_size'][:2]
    c, s = math.cos(yaw), math.sin(yaw)
    ax, ay = np.array([c, s]), np.array([-s, c])
    return float(hx * abs(ax @ direction[:2]) + hy * abs(ay @ direction[:2]))


Demonstrator = BoxPushDemonstrator
Monitor = PushMonitor
