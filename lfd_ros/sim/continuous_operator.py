r"""A second scripted operator of the stick grasp, in a person's style: one continuous movement.

The first scripted teleoperator (:class:`lfd_ros.sim.demonstrator.StickGraspDemonstrator`) moves
phase by phase and comes to rest at every phase boundary. A person at a teleoperation device
does not: :class:`ContinuousOperator` reaches for the stick in one movement that flows from the
approach into the descent without stopping, overshoots the grasp point and corrects back, closes
the gripper while the hand is still settling, lifts and carries the stick to the goal in one arc,
sets it down by watching it touch the table, lets go and withdraws. Like the scripted one it only
sends hand pose targets and gripper commands, and sees what a vision system gives (the stick's
pose) and what the gripper reports (finger contacts); the goal is where the person sees the
place target.

Each movement is a *stroke*: a cubic B-spline :math:`p(u)` through via points in
:math:`(x, y, z, \psi)` (chord-length parameter :math:`u \in [0, 1]`), followed along the
minimum-jerk progress [1]_ of a warped time :math:`\tau`,

.. math::

    u(t) = s(\tau(t) / T), \quad s(\sigma) = 10\sigma^3 - 15\sigma^4 + 6\sigma^5, \quad
    \dot\tau(t) = \bigl(1 + a\, m(t)\bigr)\,\bigl(1 - h(t)\bigr),

where :math:`m(t) = \tfrac12 \sum_{i=1}^{2} \sin(2\pi f_i t + \phi_i) \in [-1, 1]` is a slow
random modulation (:math:`f_i` 0.3-0.8 Hz) so the speed varies by :math:`\pm a` (30 %) along the
path, and :math:`h(t)` a raised-cosine dip to zero (a hesitation of 0.15-0.4 s) placed in the
middle of a stroke. The correction after the overshoot is a second sub-movement superposed on
the end of the reach (it starts before the reach has ended, as corrections do [2]_):
:math:`p(t) = p_{reach}(u_1(t)) + s(\tau_2(t)/T_2)\,\Delta`, with :math:`\Delta` from the
overshoot point back to the grasp point. On top rides a tremor of three sinusoids of 6-11 Hz,

.. math::

    \delta(t) = \frac{A}{\sqrt{9/2}} \sum_{k=1}^{3} \mathbf{e}_k \sin(2\pi f_k t + \phi_k),

(:math:`\mathbf{e}_k` random unit directions; RMS :math:`A/\sqrt 3`, excursions of about
:math:`A` = 3 mm).
The carry is three such sub-movements of the stick, lift, transport (with a slight arch and the
turn to the goal's face) and lowering, each starting while the previous one is still under way
(at 35-60 % and 55-80 % of it), so that together they make one arc; the hand follows the
stick's path at the offset it holds it with (measured when the grip settled, turned with the
hand's yaw). The lowering aims 12 mm above the table; from 80 % of it on, the hand goes on down
slowly (3 cm/s, a guarded approach) until the person sees the stick standing on the table (its
centre within 1 mm of the resting height), stops there and lets go after a reaction time; the
hand withdraws once the fingers are off it.

Every variation comes from the ``np.random.Generator`` passed in. The ground-truth phases
(:data:`lfd_ros.sim.task.PHASES`) are tracked in :attr:`ContinuousOperator.timeline` for scoring
only: approach until the reach passes the pre-grasp point, pre_grasp (the descent, the overshoot
and most of the correction), grasp from the gripper command until the lift starts, lift until
the transport sub-movement starts, transport until the lowering starts, place until the stick
is let go, release until the hand moves off, retreat.

References
----------
.. [1] T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed
   mathematical model", J. Neuroscience 5(7), 1985.
.. [2] T. Flash and E. Henis, "Arm trajectory modifications during reaching towards visual
   targets", J. Cognitive Neuroscience 3(3), 1991.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_interp_spline

from lfd_ros.sim.demonstrator import (
    Command,
    Geometry,
    Observation,
    _hand_yaw,
    grasp_yaw,
    min_jerk,
    side_grasp_quat,
)
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.scene import quat_yaw
from lfd_ros.sim.task import PHASES, TaskConfig

STYLES = ('scripted', 'continuous')


@dataclass(frozen=True)
class PersonStyle:
    """How the person moves (ranges are drawn per demonstration from the seed)."""

    pace: tuple[float, float] = (0.8, 1.25)           # overall speed factor
    speed_variation: float = 0.3                       # +- fraction along the path
    speed_frequency: tuple[float, float] = (0.3, 0.8)  # Hz of the speed modulation
    hesitations: tuple[int, int] = (1, 2)              # per demonstration (reach, carry)
    hesitation: tuple[float, float] = (0.15, 0.4)      # s
    tremor: float = 0.003                              # m, excursions (about)
    tremor_frequency: tuple[float, float] = (6.0, 11.0)
    jitter: float = 0.008                              # via-point jitter, m (std)
    overshoot: tuple[float, float] = (0.008, 0.016)    # m past the grasp point
    correct_at: tuple[float, float] = (0.75, 0.9)      # fraction of the reach: correction
    close_at: tuple[float, float] = (0.3, 0.75)        # fraction of the correction stroke
    reaction: tuple[float, float] = (0.1, 0.3)         # s from seeing an event to acting
    lift: tuple[float, float] = (0.09, 0.13)           # m
    grip_hold: float = 0.2                             # s of steady contact before lifting
    grasp_timeout: float = 2.5                         # s after the close command: lift anyway
    release_timeout: float = 1.5                       # s after the open command: withdraw

    @classmethod
    def steady(cls) -> PersonStyle:
        """No variation at all (for tests that need the bare movement)."""
        return cls(pace=(1.0, 1.0), speed_variation=0.0, hesitations=(0, 0), tremor=0.0,
                   jitter=0.0, overshoot=(0.012, 0.012), correct_at=(0.85, 0.85),
                   close_at=(0.5, 0.5), reaction=(0.2, 0.2), lift=(0.11, 0.11))


@dataclass
class _Carry:
    """The carry: lift, transport and lowering as superposed sub-movements of the stick."""

    offset: np.ndarray            # hand minus stick centre (world) when the grip settled
    base: np.ndarray              # stick (x, y, z) and hand yaw when the carry began
    lift: np.ndarray              # (dx, dy, dz, dyaw) of each sub-movement
    transport: np.ndarray
    lower: np.ndarray
    transport_at: float           # fraction of the lift at which the transport starts
    lower_at: float               # fraction of the transport at which the lowering starts
    strokes: dict[str, _Stroke] = field(default_factory=dict)
    t_end: float | None = None    # when the slow final descent began
    t_down: float | None = None   # when to let go (the stick was seen standing)


class _Stroke:
    """One movement: a spline through via points, followed in warped time (module docstring)."""

    def __init__(self, points: np.ndarray, duration: float, t0: float, *,
                 modulation: tuple[float, np.ndarray, np.ndarray],
                 hesitation: tuple[float, float] | None = None) -> None:
        pts = np.asarray(points, dtype=float)
        seg = np.linalg.norm(np.diff(pts[:, :3], axis=0), axis=1) + 0.02 * np.abs(
            np.diff(pts[:, 3]))
        u = np.concatenate([[0.0], np.cumsum(np.maximum(seg, 1e-6))])
        u /= u[-1]
        #: the via points' spline parameters (where each via point is passed)
        self.knots = u
        k = min(3, len(pts) - 1)
        self.spline = (make_interp_spline(u, pts, k=3, bc_type='clamped') if k == 3
                       else make_interp_spline(u, pts, k=k))
        self.duration = max(float(duration), 1e-3)
        self.t0 = self.t_last = float(t0)
        self.tau = 0.0
        self.amplitude, self.freqs, self.phases = modulation
        self.hesitation = hesitation          # (at fraction of tau, dwell s)
        self._dip_t0: float | None = None

    def rate(self, t: float) -> float:
        m = 0.5 * float(np.sum(np.sin(2 * np.pi * self.freqs * t + self.phases)))
        r = 1.0 + self.amplitude * m
        if self.hesitation is not None:
            at, dwell = self.hesitation
            if self._dip_t0 is None and self.tau >= at * self.duration:
                self._dip_t0 = t
            if self._dip_t0 is not None and t - self._dip_t0 < 2 * dwell:
                r *= 0.5 * (1 + math.cos(math.pi * (t - self._dip_t0) / dwell))
        return r

    def advance(self, t: float) -> float:
        """Advance the warped time to ``t``; the path parameter ``u`` there."""
        dt = max(0.0, t - self.t_last)
        self.tau += self.rate(t) * dt
        self.t_last = max(self.t_last, t)
        return self.u

    @property
    def u(self) -> float:
        return min_jerk(self.tau / self.duration)

    @property
    def finished(self) -> bool:
        return self.tau >= self.duration

    def __call__(self, u: float) -> np.ndarray:
        return np.asarray(self.spline(min(max(u, 0.0), 1.0)))


class ContinuousOperator:
    """The person-like operator. Same protocol as the scripted FSM: :meth:`start` once, then
    :meth:`update` at the command rate; :attr:`done`, :attr:`phase`, :attr:`timeline`.

    ``config`` gives the goal (where the person sees the place target); the stick's pose is read
    from the observations. ``rest_z`` is the stick centre's height when standing on the table.
    """

    #: nominal stroke durations (s) at pace 1
    durations = {'reach': 3.6, 'correct': 0.55, 'lift': 0.9, 'transport': 2.0, 'lower': 1.3,
                 'withdraw': 1.6}

    def __init__(self, config: TaskConfig, *, rest_z: float, hand: str = 'right',
                 style: PersonStyle | None = None, geometry: Geometry | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.hand = hand
        self.rest_z = float(rest_z)
        self.style = style if style is not None else PersonStyle()
        self.geo = geometry or Geometry()
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        st = self.style
        self.pace = float(self.rng.uniform(*st.pace))
        f_lo, f_hi = st.tremor_frequency
        dirs = self.rng.normal(0, 1, (3, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        self._tremor = (self.rng.uniform(f_lo, f_hi, 3), self.rng.uniform(0, 2 * np.pi, 3), dirs)
        n_lo, n_hi = st.hesitations
        n_hes = int(self.rng.integers(n_lo, n_hi + 1)) if n_hi > 0 else 0
        where = list(self.rng.permutation(['reach', 'carry']))[:n_hes]
        self._hesitate = {w: (float(self.rng.uniform(0.3, 0.6)),
                              float(self.rng.uniform(*st.hesitation))) for w in where}
        self.phase_index = -1
        self.stage = 'idle'
        self._stroke: _Stroke | None = None
        self._reach: _Stroke | None = None
        self._correct_at = float(self.rng.uniform(*self.style.correct_at))
        self._pose = np.zeros(4)          # commanded (x, y, z, yaw), without tremor
        self._gripper = 0.0
        self._t_event: float | None = None
        self._contact_since: float | None = None
        self._carry: _Carry | None = None
        self.done = False
        #: (phase, start time) of every ground-truth phase entered
        self.timeline: list[tuple[str, float]] = []

    # ----------------------------------------------------------------- helpers
    @property
    def phase(self) -> str:
        return PHASES[self.phase_index] if self.phase_index >= 0 else 'idle'

    def _set_phase(self, name: str, t: float) -> bool:
        index = PHASES.index(name)
        if index <= self.phase_index:
            return False
        self.phase_index = index
        self.timeline.append((name, t))
        return True

    def _modulation(self) -> tuple[float, np.ndarray, np.ndarray]:
        return (self.style.speed_variation, self.rng.uniform(*self.style.speed_frequency, 2),
                self.rng.uniform(0, 2 * np.pi, 2))

    def _duration(self, stroke: str) -> float:
        return self.durations[stroke] / self.pace * float(self.rng.uniform(0.9, 1.1))

    def _jit(self, scale: float = 1.0) -> np.ndarray:
        return self.rng.normal(0.0, self.style.jitter * scale, 3)

    def tremor(self, t: float) -> np.ndarray:
        if self.style.tremor <= 0:
            return np.zeros(3)
        freqs, phases, dirs = self._tremor
        s = np.sin(2 * np.pi * freqs * t + phases)
        return self.style.tremor / math.sqrt(4.5) * (s @ dirs)

    def _stroke_to(self, name: str, points: Sequence[Sequence[float] | np.ndarray],
                   t: float) -> _Stroke:
        self._stroke = _Stroke(np.array(points, dtype=float), self._duration(name), t,
                               modulation=self._modulation(),
                               hesitation=self._hesitate.get(name))
        self.stage = name
        return self._stroke

    def _grasp_point(self, obs: Observation) -> tuple[np.ndarray, float, np.ndarray]:
        obj = np.asarray(obs.object_pose, dtype=float)
        yaw = grasp_yaw(quat_yaw(obj[3:7]), 0.0)
        fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        return obj[:3] + np.array([0.0, 0.0, self.geo.grasp_height]), yaw, fwd

    # -------------------------------------------------------------- planning
    def _plan_reach(self, t: float, obs: Observation) -> None:
        g, st = self.geo, self.style
        cur = self._pose.copy()
        grasp, yaw, fwd = self._grasp_point(obs)
        standoff = g.standoff * float(self.rng.uniform(0.8, 1.1))
        height = g.approach_height * float(self.rng.uniform(0.7, 1.2))
        pre = grasp - standoff * fwd + np.array([0, 0, height]) + self._jit()
        mid = 0.5 * (cur[:3] + pre) + np.array([0, 0, 0.03]) + self._jit(2.0)
        near = grasp - 0.35 * standoff * fwd + np.array([0, 0, 0.3 * height]) + self._jit(0.3)
        over = float(self.rng.uniform(*st.overshoot))
        side = float(self.rng.normal(0.0, 0.3))
        left = np.array([-fwd[1], fwd[0], 0.0])
        beyond = grasp + over * (fwd + 0.3 * side * left) - np.array([0, 0, 0.4 * over])
        pts: list[Sequence[float] | np.ndarray] = [
            cur, [*mid, 0.5 * (cur[3] + yaw)], [*pre, yaw], [*near, yaw], [*beyond, yaw]]
        stroke = self._stroke_to('reach', pts, t)
        self._u_pre = float(stroke.knots[2])
        self._yaw = yaw

    def _plan_correct(self, t: float, obs: Observation) -> None:
        """The corrective sub-movement, superposed on the end of the reach [2]_: it moves the
        hand by the overshoot back to the grasp point (seen again now)."""
        grasp, yaw, _ = self._grasp_point(obs)
        reach = self._stroke
        assert reach is not None
        delta = grasp + self._jit(0.25) - reach(1.0)[:3]
        self._reach = reach
        self._stroke_to('correct', [[0.0, 0.0, 0.0, 0.0], [*delta, yaw - reach(1.0)[3]]], t)
        self._close_at = float(self.rng.uniform(*self.style.close_at))

    def _plan_carry(self, t: float, obs: Observation) -> None:
        """Lift, transport and lowering of the stick: three sub-movements, each starting before
        the previous one has ended, so that together they make one arc."""
        cur = self._pose.copy()
        stick = np.asarray(obs.object_pose[:3], dtype=float)
        goal = np.asarray(self.config.goal_pose, dtype=float)
        # the stick is set down aligned with the goal marker (as the scripted operator does;
        # the square stick looks the same turned by 90 deg, but its recorded yaw would not)
        gyaw = grasp_yaw(quat_yaw(goal[3:7]), 0.0)
        lift = float(self.rng.uniform(*self.style.lift))
        down = self.rest_z + 0.012          # a little above the table: then feel for it
        d = np.array([*(goal[:2] - stick[:2]), 0.0]) + self._jit(0.3) * [1, 1, 0]
        arch = float(self.rng.uniform(0.0, 0.03))
        self._carry = _Carry(
            offset=cur[:3] - stick, base=np.array([*stick, cur[3]]),
            lift=np.array([*(0.05 * d[:2] + self._jit(0.3)[:2]), lift, 0.0]),
            transport=np.array([*(0.95 * d[:2]), arch, gyaw - cur[3]]),
            lower=np.array([0.0, 0.0, down - stick[2] - lift - arch, 0.0]),
            transport_at=float(self.rng.uniform(0.35, 0.6)),
            lower_at=float(self.rng.uniform(0.55, 0.8)))
        self._start_sub('lift', t)
        self.stage = 'carry'

    def _start_sub(self, name: str, t: float) -> None:
        c = self._carry
        assert c is not None
        delta = {'lift': c.lift, 'transport': c.transport, 'lower': c.lower}[name]
        pts = [np.zeros(4), delta]
        if name == 'transport':       # a slight arch over the way
            pts = [np.zeros(4), 0.5 * delta + np.array([0, 0, 0.6 * delta[2], 0]), delta]
            pts[2] = delta * [1, 1, 0, 1]
        stroke = _Stroke(np.array(pts), self.durations[name] / self.pace *
                         float(self.rng.uniform(0.9, 1.1)), t, modulation=self._modulation(),
                         hesitation=self._hesitate.get('carry') if name == 'transport'
                         else None)
        c.strokes[name] = stroke
        self._stroke = stroke

    def _stick_target(self) -> np.ndarray:
        c = self._carry
        assert c is not None
        result: np.ndarray = c.base + sum((s(s.u) for s in c.strokes.values()), np.zeros(4))
        return result

    def _hand_from_stick(self, p: np.ndarray) -> np.ndarray:
        """Hand (x, y, z, yaw) that holds the stick at ``p`` (x, y, z, yaw of the hand)."""
        c = self._carry
        assert c is not None
        a = float(p[3]) - float(c.base[3])
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        xy = p[:2] + rot @ c.offset[:2]
        return np.array([xy[0], xy[1], p[2] + c.offset[2], p[3]])

    def _plan_withdraw(self, t: float) -> None:
        g = self.geo
        cur = self._pose.copy()
        back = np.array([math.cos(cur[3]), math.sin(cur[3]), 0.0])
        out = cur[:3] - g.retreat * float(self.rng.uniform(0.8, 1.2)) * back + self._jit(0.5)
        up = out + np.array([0, 0, g.retreat_height]) + self._jit()
        pts: list[Sequence[float] | np.ndarray] = [
            cur, [*(cur[:3] - 0.4 * g.retreat * back + [0, 0, 0.01]), cur[3]], [*up, cur[3]]]
        self._stroke_to('withdraw', pts, t)

    # -------------------------------------------------------------------- run
    def start(self, t: float, hand_position: Sequence[float] | np.ndarray,
              hand_quat: Sequence[float] | np.ndarray,
              obs: Observation) -> Command:
        """Begin at ``t`` from the hand's current pose."""
        pos = np.asarray(hand_position, dtype=float)
        if pos.shape != (3,):
            msg = f'hand position must have 3 values, got {list(hand_position)}'
            raise DemonstrationError(msg)
        if len(obs.object_pose) < 7:
            msg = f'the stick pose must have 7 values, got {list(obs.object_pose)}'
            raise DemonstrationError(msg)
        self._pose = np.array([*pos, _hand_yaw(hand_quat)])
        self._set_phase('approach', t)
        self._plan_reach(t, obs)
        return self._command(t, True)

    def _command(self, t: float, changed: bool) -> Command:
        pos = self._pose[:3] + self.tremor(t)
        return Command(self.phase, self.phase_index, pos, side_grasp_quat(float(self._pose[3])),
                       self._gripper, changed, self.done)

    def update(self, t: float, obs: Observation) -> Command:
        """The command at ``t`` given the current observation."""
        if self.phase_index < 0:
            msg = 'call start() before update()'
            raise DemonstrationError(msg)
        before = self.phase_index
        if not self.done:
            self._step(t, obs)
        return self._command(t, self.phase_index != before)

    def _step(self, t: float, obs: Observation) -> None:
        st = self.style
        stroke = self._stroke
        assert stroke is not None
        if self.stage == 'reach':
            u = stroke.advance(t)
            self._pose = stroke(u)
            if u >= self._u_pre:
                self._set_phase('pre_grasp', t)
            if stroke.tau >= self._correct_at * stroke.duration:
                self._plan_correct(t, obs)
        elif self.stage == 'correct':
            reach = self._reach
            assert reach is not None
            reach.advance(t)
            if reach.u >= self._u_pre:
                self._set_phase('pre_grasp', t)
            stroke.advance(t)
            self._pose = reach(reach.u) + stroke(stroke.u)
            if self._gripper < 1.0 and stroke.tau >= self._close_at * stroke.duration:
                self._gripper = 1.0                   # closing while the hand still settles
                self._t_event = t
                self._set_phase('grasp', t)
            if stroke.finished and reach.finished and self._gripper >= 1.0:
                self.stage = 'hold'
        elif self.stage == 'hold':
            if obs.fingers_touching >= 2 and self._contact_since is None:
                # the grip is seen closed on the stick: lift after a reaction time
                self._contact_since = t + float(self.rng.uniform(*st.reaction))
            held = self._contact_since is not None and t >= self._contact_since + st.grip_hold
            assert self._t_event is not None
            if held or t - self._t_event >= st.grasp_timeout:
                self._set_phase('lift', t)
                self._plan_carry(t, obs)
        elif self.stage == 'carry':
            self._carry_step(t, obs)
        elif self.stage == 'let_go':
            assert self._t_event is not None
            if self._contact_since is None and obs.fingers_touching == 0:
                self._contact_since = t + float(self.rng.uniform(*st.reaction))
            free = self._contact_since is not None and t >= self._contact_since
            if free or t - self._t_event >= st.release_timeout:
                self._set_phase('retreat', t)
                self._plan_withdraw(t)
        elif self.stage == 'withdraw':
            stroke.advance(t)
            self._pose = stroke(stroke.u)
            if stroke.finished:
                self.stage = 'finished'
                self.done = True

    def _carry_step(self, t: float, obs: Observation) -> None:
        c = self._carry
        assert c is not None
        for stroke in c.strokes.values():
            stroke.advance(t)
        lift = c.strokes['lift']
        if 'transport' not in c.strokes and lift.tau >= c.transport_at * lift.duration:
            self._start_sub('transport', t)
            self._set_phase('transport', t)
        trans = c.strokes.get('transport')
        if trans is not None and 'lower' not in c.strokes and \
                trans.tau >= c.lower_at * trans.duration:
            self._start_sub('lower', t)
            self._set_phase('place', t)
        target = self._hand_from_stick(self._stick_target())
        lower = c.strokes.get('lower')
        finished = lower is not None and all(s.finished for s in c.strokes.values())
        # the last centimetre is felt for: from late in the lowering on, the hand goes on down
        # slowly (3 cm/s, at most 4 cm) until the person sees the stick standing on the table
        # (its centre within 1 mm of the resting height); it stops there, and lets go after a
        # reaction time
        if c.t_down is not None:
            self._let_go_when_due(t)
            return
        if lower is not None and lower.tau >= 0.8 * lower.duration:
            if c.t_end is None:
                c.t_end = t
            target[2] -= min(0.04, 0.03 * (t - c.t_end))
        stands = self.phase == 'place' and float(obs.object_pose[2]) <= self.rest_z + 0.001
        if stands or (finished and c.t_end is not None and t - c.t_end > 0.04 / 0.03):
            c.t_down = t + float(self.rng.uniform(*self.style.reaction))
            return
        self._pose = target

    def _let_go_when_due(self, t: float) -> None:
        c = self._carry
        assert c is not None and c.t_down is not None
        if t >= c.t_down:
            self._gripper = 0.0
            self._t_event = t
            self._contact_since = None
            self.stage = 'let_go'
            self._set_phase('release', t)
