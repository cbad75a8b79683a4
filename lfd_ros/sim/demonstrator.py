r"""A scripted teleoperator for the stick-grasp task: a finite-state machine with B-spline paths.

It stands in for a non-expert human at a Cartesian teleoperation device (section III-A of [1]_):
it only sends hand pose targets and gripper commands. Phases: approach, pre_grasp, grasp, lift,
transport, place, release, retreat. On entering a phase the FSM plans that phase from what it
sees (the commanded hand pose, the stick pose as a vision system gives it): a cubic B-spline
through jittered via points (``scipy.interpolate.make_interp_spline``) in
:math:`(x, y, z, \psi)`, followed along a minimum-jerk progress law [2]_

.. math::

    s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5, \qquad \tau = t / T,

with the duration :math:`T` scaled by a per-demonstration speed factor in [0.7, 1.3]; a hesitation
splits a movement into two minimum-jerk sub-movements with a dwell between them; a slight tremor
(two sinusoids of 6-10 Hz, sub-millimetre) rides on top. All variation comes from the seeded
``np.random.Generator``.

The grasp is a side grasp of the upright stick: the fingers point forward (the hand's -z axis
along the horizontal approach direction), close along the hand's y axis on two faces of the
stick, so that holding it relies on contact and friction only.

References
----------
.. [1] Task learning through teleoperation (the paper in ../shared/paper), section III-A.
.. [2] T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed
   mathematical model", J. Neuroscience 5(7), 1985.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfd_ros.core.kinematics import Kinematics, matrix_to_quat_wxyz
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.scene import quat_yaw
from lfd_ros.sim.task import PHASES, TaskConfig


def min_jerk(tau: float) -> float:
    """Minimum-jerk progress :math:`s(\\tau)` on [0, 1] (module docstring)."""
    t = min(max(tau, 0.0), 1.0)
    return t * t * t * (10 - 15 * t + 6 * t * t)


def side_grasp_quat(yaw: float) -> np.ndarray:
    """Hand orientation ``[w, x, y, z]``: fingers horizontal along ``yaw``, closing sideways.

    :math:`R = R_z(\\psi) R_y(-\\pi/2)` maps the hand's -z (finger direction) to the world's
    horizontal direction :math:`\\psi` and keeps its y (closing direction) horizontal.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    return matrix_to_quat_wxyz(rz @ ry)


def grasp_yaw(object_yaw: float, reference: float = 0.0) -> float:
    """Hand yaw facing a face of the square stick, the one closest to ``reference``."""
    k = round((reference - object_yaw) / (math.pi / 2))
    return object_yaw + k * math.pi / 2


@dataclass(frozen=True)
class Variation:
    """Human-like variation of the scripted teleoperator (all drawn from the seed)."""

    jitter: float = 0.006                 # via-point jitter, m (std)
    speed: tuple[float, float] = (0.7, 1.3)
    hesitation_probability: float = 0.3  # per free-space movement
    hesitation: tuple[float, float] = (0.2, 0.6)   # dwell, s
    tremor: float = 0.0006                # tremor amplitude, m
    tremor_frequency: tuple[float, float] = (6.0, 10.0)

    @classmethod
    def none(cls) -> Variation:
        return cls(jitter=0.0, speed=(1.0, 1.0), hesitation_probability=0.0, tremor=0.0)


@dataclass(frozen=True)
class Geometry:
    """Distances of the task (m): where the hand waits, grasps, lifts, places."""

    standoff: float = 0.12        # pre-grasp distance behind the stick, along the approach
    approach_height: float = 0.05  # pre-grasp height above the grasp height
    grasp_height: float = 0.03    # grasp point above the stick's centre
    lift: float = 0.11            # lift height
    place_clearance: float = 0.002  # stick bottom above the table when released
    retreat: float = 0.12
    retreat_height: float = 0.06


@dataclass(frozen=True)
class Command:
    """What the teleoperator sends at one instant."""

    phase: str
    phase_index: int
    position: np.ndarray
    quat_wxyz: np.ndarray
    gripper: float
    phase_changed: bool
    done: bool


@dataclass(frozen=True)
class Observation:
    """What the teleoperator sees: the stick's pose and the gripper's contacts."""

    object_pose: Sequence[float]
    fingers_touching: int = 0
    opening: float = 0.0


class _Motion:
    """A path (B-spline in x, y, z, yaw over arc parameter u) followed in time."""

    def __init__(self, points: np.ndarray, duration: float, t0: float,
                 hesitation: tuple[float, float] | None = None) -> None:
        # here, not at import: sim_bridge imports this module for ready_configuration only,
        # and scipy.interpolate is 0.3 s of its start
        from scipy.interpolate import make_interp_spline

        pts = np.asarray(points, dtype=float)
        seg = np.linalg.norm(np.diff(pts[:, :3], axis=0), axis=1) + 0.02 * np.abs(
            np.diff(pts[:, 3]))
        u = np.concatenate([[0.0], np.cumsum(np.maximum(seg, 1e-6))])
        u /= u[-1]
        k = min(3, len(pts) - 1)
        if k == 3:
            self.spline = make_interp_spline(u, pts, k=3, bc_type='clamped')
        else:
            self.spline = make_interp_spline(u, pts, k=k)
        self.t0 = t0
        self.duration = max(duration, 1e-3)
        self.hesitation = hesitation     # (at progress s_h, dwell d)

    @property
    def end(self) -> float:
        return self.t0 + self.duration + (self.hesitation[1] if self.hesitation else 0.0)

    def progress(self, t: float) -> float:
        tau = t - self.t0
        if self.hesitation is None:
            return min_jerk(tau / self.duration)
        s_h, dwell = self.hesitation
        t1 = self.duration * s_h
        if tau < t1:
            return s_h * min_jerk(tau / t1)
        if tau < t1 + dwell:
            return s_h
        return s_h + (1 - s_h) * min_jerk((tau - t1 - dwell) / (self.duration - t1))

    def __call__(self, t: float) -> np.ndarray:
        return np.asarray(self.spline(self.progress(t)))


class StickGraspDemonstrator:
    """The FSM. Call :meth:`start` once, then :meth:`update` at the command rate.

    ``hand`` is the grasping hand, ``home`` the hand's starting ``(position, quat)``, ``rest_z``
    the height of the stick's centre when it stands on the table, ``rng`` the source of all
    human-like variation.
    """

    durations = {'approach': 2.4, 'pre_grasp': 1.4, 'grasp': 0.8, 'lift': 1.1,
                 'transport': 2.4, 'place': 1.4, 'release': 0.7, 'retreat': 1.6}
    grasp_timeout = 2.5

    def __init__(self, config: TaskConfig, *, rest_z: float, hand: str = 'right',
                 variation: Variation | None = None, geometry: Geometry | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.hand = hand
        self.rest_z = float(rest_z)
        self.var = variation if variation is not None else Variation()
        self.geo = geometry or Geometry()
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        lo, hi = self.var.speed
        self.speed = float(self.rng.uniform(lo, hi))
        f_lo, f_hi = self.var.tremor_frequency
        self._tremor = [(self.rng.uniform(f_lo, f_hi), self.rng.uniform(0, 2 * np.pi, 3),
                         self.rng.normal(0, 1, 3)) for _ in range(2)]
        self.phase_index = -1
        self._motion: _Motion | None = None
        self._phase_t0 = 0.0
        self._gripper = 0.0
        self._pose = np.zeros(4)
        self._hand_to_stick_z = 0.0
        self.done = False
        #: (phase, start time) of every phase entered
        self.timeline: list[tuple[str, float]] = []

    # ----------------------------------------------------------------- helpers
    @property
    def phase(self) -> str:
        return PHASES[self.phase_index] if self.phase_index >= 0 else 'idle'

    def _duration(self, phase: str) -> float:
        d = self.durations[phase] / self.speed
        return d * float(self.rng.uniform(0.9, 1.1))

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

    def _grasp_frame(self) -> tuple[np.ndarray, float]:
        obj = self.config.object_pose
        yaw = grasp_yaw(quat_yaw(obj[3:]), 0.0)
        return np.asarray(obj[:3], dtype=float), yaw

    # --------------------------------------------------------------- planning
    def _plan(self, phase: str, t: float, obs: Observation) -> None:
        g = self.geo
        cur = self._pose.copy()
        center, yaw = self._grasp_frame()
        fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        grasp = center + np.array([0.0, 0.0, g.grasp_height])
        if phase == 'approach':
            pre = grasp - g.standoff * fwd + np.array([0, 0, g.approach_height]) + self._jit()
            mid = 0.5 * (cur[:3] + pre) + np.array([0, 0, 0.04]) + self._jit(2.0)
            pts = [cur, [*mid, 0.5 * (cur[3] + yaw)], [*pre, yaw]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t, self._hesitate())
        elif phase == 'pre_grasp':
            close = grasp + self._jit(0.4)
            mid = grasp - 0.5 * g.standoff * fwd + np.array([0, 0, 0.3 * g.approach_height])
            pts = [cur, [*(0.5 * (cur[:3] + mid)), yaw], [*mid, yaw], [*close, yaw]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t)
        elif phase in ('grasp', 'release'):
            self._motion = _Motion(np.array([cur, cur]), self._duration(phase), t)
        elif phase == 'lift':
            up = cur[:3] + np.array([0, 0, g.lift]) + self._jit(0.5)
            self._motion = _Motion(np.array([cur, [*up, cur[3]]]), self._duration(phase), t)
        elif phase == 'transport':
            goal = np.asarray(self.config.goal_pose, dtype=float)
            gyaw = grasp_yaw(quat_yaw(goal[3:]), 0.0)
            self._transport_yaw = gyaw
            # the stick keeps its place in the hand: carry the hand-to-stick offset
            offset = cur[:3] - np.asarray(obs.object_pose[:3])
            end = np.array([goal[0] + offset[0], goal[1] + offset[1], cur[2]])
            end[:2] = goal[:2] + _rot2(gyaw - cur[3]) @ offset[:2]
            end += self._jit(0.3) * np.array([1, 1, 0.5])
            mid = 0.5 * (cur[:3] + end) + np.array([0, 0, 0.03]) + self._jit(1.5)
            pts = [cur, [*mid, 0.5 * (cur[3] + gyaw)], [*end, gyaw]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t, self._hesitate())
        elif phase == 'place':
            # lower until the stick's bottom is just above the table (vision of the stick)
            self._hand_to_stick_z = cur[2] - float(obs.object_pose[2])
            goal = np.asarray(self.config.goal_pose, dtype=float)
            offset = cur[:2] - np.asarray(obs.object_pose[:2])
            z = self.rest_z + g.place_clearance + self._hand_to_stick_z
            end = np.array([goal[0] + offset[0], goal[1] + offset[1], z])
            above = np.array([end[0], end[1], 0.5 * (cur[2] + z) + 0.01])
            pts = [cur, [*above, cur[3]], [*end, cur[3]]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t)
        elif phase == 'retreat':
            back = np.array([math.cos(cur[3]), math.sin(cur[3]), 0.0])
            out = cur[:3] - g.retreat * back + self._jit(0.5)
            up = out + np.array([0, 0, g.retreat_height]) + self._jit()
            pts = [cur, [*(cur[:3] - 0.5 * g.retreat * back), cur[3]], [*out, cur[3]],
                   [*up, cur[3]]]
            self._motion = _Motion(np.array(pts), self._duration(phase), t)
        if phase in ('grasp',):
            self._gripper = 1.0
        elif phase in ('release',):
            self._gripper = 0.0

    # -------------------------------------------------------------------- run
    def start(self, t: float, hand_position: Sequence[float] | np.ndarray,
              hand_quat: Sequence[float] | np.ndarray,
              obs: Observation) -> Command:
        """Begin at ``t`` from the hand's current pose."""
        pos = np.asarray(hand_position, dtype=float)
        if pos.shape != (3,):
            msg = f'hand position must have 3 values, got {list(hand_position)}'
            raise DemonstrationError(msg)
        yaw = _hand_yaw(hand_quat)
        self._pose = np.array([*pos, yaw])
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
        pos = p[:3] + self.tremor(t)
        return Command(self.phase, self.phase_index, pos, side_grasp_quat(float(p[3])),
                       self._gripper, changed, self.done)

    def update(self, t: float, obs: Observation) -> Command:
        """The command at ``t`` given the current observation (phase transitions happen here)."""
        if self.phase_index < 0:
            msg = 'call start() before update()'
            raise DemonstrationError(msg)
        motion = self._motion
        assert motion is not None
        finished = t >= motion.end
        phase = self.phase
        if phase == 'grasp':
            settled = obs.fingers_touching >= 2 and t >= motion.end
            finished = settled or t - self._phase_t0 >= self.grasp_timeout
        if finished and not self.done:
            if self.phase_index == len(PHASES) - 1:
                self.done = True
                return self._command(motion.end, False)
            return self._enter(self.phase_index + 1, t, obs)
        return self._command(min(t, motion.end) if self.done else t, False)


def _rot2(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _hand_yaw(quat: Sequence[float] | np.ndarray) -> float:
    """Yaw of the hand's finger direction (its -z axis) projected on the floor."""
    w, x, y, z = (float(v) for v in quat)
    # third column of the rotation matrix = hand z axis in the world
    zx = 2 * (x * z + w * y)
    zy = 2 * (y * z - w * x)
    if math.hypot(zx, zy) < 1e-6:
        return 0.0
    return math.atan2(-zy, -zx)


#: where the grasping hand waits before a demonstration (world frame, right hand; y mirrored
#: for the left), in side-grasp orientation
READY_POSITION = (0.20, -0.26, 1.17)


def ready_configuration(kin: Kinematics, q_home: np.ndarray, hand: str,
                        arm: Sequence[str]) -> np.ndarray:
    """Home configuration with ``hand`` at :data:`READY_POSITION` in side-grasp orientation."""
    pos = np.array(READY_POSITION)
    if hand == 'left':
        pos[1] = -pos[1]
    q = np.asarray(q_home, dtype=float).copy()
    result = kin.ik(hand, pos, side_grasp_quat(0.0), q, joints=list(arm), max_iterations=300)
    if not result.success:
        msg = (f'the ready pose of the {hand} hand is unreachable (error '
               f'{result.pos_error * 100:.1f} cm, {math.degrees(result.rot_error):.0f} deg)')
        raise DemonstrationError(msg)
    return result.q
