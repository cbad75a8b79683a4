r"""Teleoperation devices -> hand targets: velocity mapping, integration, clamping, deadman.

ROS-free. A device (gamepad ``Joy``, SpaceMouse ``Twist``, keyboard) gives a Cartesian velocity
command :math:`v` (m/s, world frame), a yaw rate :math:`\omega` (rad/s about world z) and buttons.
:class:`TargetIntegrator` integrates them into a hand target on each device sample and at the
command rate while a command is live (each sample held until the next: explicit Euler over the
elapsed time, :math:`p_{k+1} = \Pi_W(p_k + v\,\Delta t)`,
:math:`\psi_{k+1} = \psi_k + \omega\,\Delta t`), where
:math:`\Pi_W` is the projection onto the reachable workspace :class:`Workspace` (a box
intersected with a ball of radius :math:`r` about the shoulder). The target orientation is the
hand's orientation when the motion started, turned by :math:`\psi` about world z:
:math:`q = q_z(\psi) \otimes q_0`.

No run-away: the velocity is applied only while the deadman is held (when the mapping requires
one) and the device has spoken within ``timeout`` seconds; otherwise the integrator is idle and
publishes nothing, so the hand holds its last target. When motion starts again the target goes on
from the last one if the hand is within ``resume_distance`` of it, else from the measured hand
pose (no wind-up against the workspace or the joint limits).

:class:`JoyMapping` reads a teleop_twist_joy-like YAML mapping::

    require_enable_button: true
    enable_button: 4            # deadman (held)
    axis_linear: {x: 1, y: 0, z: 4}
    scale_linear: {x: 0.1, y: 0.1, z: 0.1}      # m/s at full deflection
    axis_angular: {yaw: 3}
    scale_angular: {yaw: 0.8}                   # rad/s
    deadzone: 0.05
    gripper_button: 0           # toggles open/closed on press
    record_button: 7            # toggles recording on press
    discard_button: 6           # discards the last recording on press
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lfd_ros.core.errors import CoreError


class TeleopError(CoreError):
    """Bad teleoperation mapping, workspace or command."""


AXES = ('x', 'y', 'z')


@dataclass(frozen=True)
class Workspace:
    """Reachable set of hand targets: ``lower <= p <= upper``, ``|p - center| <= radius``, and
    outside the solid ``keep_out`` box (the table: ``(lower, upper)`` corners), if any."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    center: tuple[float, float, float] | None = None
    radius: float = float('inf')
    keep_out: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
            msg = f'workspace bounds must be 3 values with lower < upper, got {self.lower} / ' \
                  f'{self.upper}'
            raise TeleopError(msg)
        if not self.radius > 0:
            msg = f'workspace radius must be > 0, got {self.radius}'
            raise TeleopError(msg)

    def clamp(self, p: Sequence[float] | np.ndarray) -> np.ndarray:
        """Alternating projections onto the box and the ball (convex sets: converges to a point
        of their intersection when it is not empty)."""
        q = np.clip(np.asarray(p, float), self.lower, self.upper)
        if self.center is not None and np.isfinite(self.radius):
            c = np.asarray(self.center, float)
            for _ in range(100):
                d = q - c
                n = float(np.linalg.norm(d))
                if n <= self.radius + 1e-9:
                    break
                q = np.clip(c + d * (self.radius / n), self.lower, self.upper)
        return self._out_of_keep_out(q)

    def _out_of_keep_out(self, q: np.ndarray) -> np.ndarray:
        """Nearest point outside the keep-out box (the face nearest to ``q``), when inside it:
        the hand stops at the table's edge or top instead of entering it."""
        if self.keep_out is None:
            return q
        lo, hi = np.asarray(self.keep_out[0], float), np.asarray(self.keep_out[1], float)
        if not (np.all(q > lo) and np.all(q < hi)):
            return q
        best, moved = q, np.inf
        for axis in range(3):
            for bound in (lo[axis], hi[axis]):
                if not self.lower[axis] <= bound <= self.upper[axis]:
                    continue              # that face is outside the workspace box
                dist = abs(q[axis] - bound)
                if dist < moved:
                    best, moved = q.copy(), dist
                    best[axis] = bound
        return best

    def contains(self, p: Sequence[float], tol: float = 1e-9) -> bool:
        q = np.asarray(p, float)
        inside = bool(np.all(q >= np.asarray(self.lower) - tol)
                      and np.all(q <= np.asarray(self.upper) + tol))
        if self.center is not None:
            inside = inside and float(np.linalg.norm(q - self.center)) <= self.radius + tol
        if self.keep_out is not None:
            lo, hi = np.asarray(self.keep_out[0]), np.asarray(self.keep_out[1])
            inside = inside and not (np.all(q > lo + tol) and np.all(q < hi - tol))
        return inside


@dataclass(frozen=True)
class VelocityCommand:
    """One device sample: world-frame velocity (m/s), yaw rate (rad/s), deadman held."""

    linear: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rate: float = 0.0
    enabled: bool = True


@dataclass(frozen=True)
class Buttons:
    """Button events of one sample (rising edges)."""

    gripper_toggle: bool = False
    record_toggle: bool = False
    discard: bool = False


def _axis(axes: Sequence[float], index: int | None, deadzone: float) -> float:
    if index is None or index < 0 or index >= len(axes):
        return 0.0
    v = float(axes[index])
    if not np.isfinite(v) or abs(v) < deadzone:
        return 0.0
    return float(np.clip(v, -1.0, 1.0))


@dataclass
class JoyMapping:
    """Joy axes/buttons -> :class:`VelocityCommand` and :class:`Buttons` (teleop_twist_joy
    style)."""

    axis_linear: dict[str, int] = field(default_factory=lambda: {'x': 1, 'y': 0, 'z': 4})
    scale_linear: dict[str, float] = field(default_factory=lambda: {'x': 0.1, 'y': 0.1,
                                                                     'z': 0.1})
    axis_angular: dict[str, int] = field(default_factory=lambda: {'yaw': 3})
    scale_angular: dict[str, float] = field(default_factory=lambda: {'yaw': 0.8})
    require_enable_button: bool = True
    enable_button: int = 4
    deadzone: float = 0.05
    gripper_button: int | None = 0
    record_button: int | None = 7
    discard_button: int | None = 6
    _previous: tuple[int, ...] = field(default=(), repr=False)

    KEYS = ('axis_linear', 'scale_linear', 'axis_angular', 'scale_angular',
            'require_enable_button', 'enable_button', 'deadzone', 'gripper_button',
            'record_button', 'discard_button')

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = 'mapping') -> JoyMapping:
        """A mapping from the keys of a teleop_twist_joy-style dictionary (:data:`KEYS`); missing
        keys keep the defaults.

        Raises:
            TeleopError: an unknown key, a deadzone outside [0, 1), or scale keys other than the
                axes (the message names the source).
        """
        unknown = sorted(set(data) - set(cls.KEYS))
        if unknown:
            msg = f'{source}: unknown keys {unknown}; valid: {list(cls.KEYS)}'
            raise TeleopError(msg)
        m = cls()
        for key in ('axis_linear', 'scale_linear'):
            if key in data:
                d = dict(data[key] or {})
                bad = sorted(set(d) - set(AXES))
                if bad:
                    msg = f'{source}: {key} has keys {bad}; valid: {list(AXES)}'
                    raise TeleopError(msg)
                setattr(m, key, {k: (int(v) if key.startswith('axis') else float(v))
                                 for k, v in d.items()})
        for key in ('axis_angular', 'scale_angular'):
            if key in data:
                d = dict(data[key] or {})
                if sorted(set(d) - {'yaw'}):
                    msg = f'{source}: {key} takes only "yaw", got {sorted(d)}'
                    raise TeleopError(msg)
                setattr(m, key, {k: (int(v) if key.startswith('axis') else float(v))
                                 for k, v in d.items()})
        if 'require_enable_button' in data:
            m.require_enable_button = bool(data['require_enable_button'])
        if 'enable_button' in data:
            m.enable_button = int(data['enable_button'])
        if 'deadzone' in data:
            m.deadzone = float(data['deadzone'])
            if not 0 <= m.deadzone < 1:
                msg = f'{source}: deadzone must be in [0, 1), got {m.deadzone}'
                raise TeleopError(msg)
        for key in ('gripper_button', 'record_button', 'discard_button'):
            if key in data:
                setattr(m, key, None if data[key] is None else int(data[key]))
        return m

    @classmethod
    def load(cls, path: str | Path) -> JoyMapping:
        """The mapping of a YAML file (:meth:`from_dict`).

        Raises:
            TeleopError: the file cannot be read, is not valid YAML, is not a mapping, or fails
                :meth:`from_dict`.
        """
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except OSError as err:
            msg = f'joy mapping {p}: cannot read ({err.strerror})'
            raise TeleopError(msg) from err
        except yaml.YAMLError as err:
            msg = f'joy mapping {p}: not valid YAML ({err})'
            raise TeleopError(msg) from err
        if not isinstance(data, dict):
            msg = f'joy mapping {p}: expected a mapping of keys, got {type(data).__name__}'
            raise TeleopError(msg)
        return cls.from_dict(data, source=f'joy mapping {p}')

    def _pressed(self, buttons: Sequence[int], index: int | None) -> bool:
        if index is None or index < 0 or index >= len(buttons) or not buttons[index]:
            return False
        before = self._previous
        return not (index < len(before) and before[index])

    def map(self, axes: Sequence[float], buttons: Sequence[int]) -> tuple[VelocityCommand,
                                                                         Buttons]:
        """One Joy sample -> command and button presses (rising edges since the last sample)."""
        enabled = (not self.require_enable_button
                   or (0 <= self.enable_button < len(buttons)
                       and bool(buttons[self.enable_button])))
        lin = tuple(_axis(axes, self.axis_linear.get(a), self.deadzone)
                    * self.scale_linear.get(a, 0.0) for a in AXES)
        yaw = _axis(axes, self.axis_angular.get('yaw'), self.deadzone) \
            * self.scale_angular.get('yaw', 0.0)
        events = Buttons(self._pressed(buttons, self.gripper_button),
                         self._pressed(buttons, self.record_button),
                         self._pressed(buttons, self.discard_button))
        self._previous = tuple(int(b) for b in buttons)
        return VelocityCommand((lin[0], lin[1], lin[2]), yaw, enabled), events


def twist_command(linear: Sequence[float], angular: Sequence[float], *, scale_linear: float = 1.0,
                  scale_angular: float = 1.0, max_linear: float = 0.3,
                  max_yaw_rate: float = 1.5) -> VelocityCommand:
    """A Twist (spacenav, MoveIt Servo: m/s and rad/s) -> command, speed-limited.

    The linear part is scaled and its norm limited to ``max_linear``; the yaw rate is
    ``angular.z`` scaled and clipped to ``max_yaw_rate``. A Twist device has no deadman: its
    silence is the stop (``timeout`` of the integrator).

    Raises:
        TeleopError: the linear part is not 3 finite values, or the yaw rate is not finite.
    """
    v = np.asarray(linear, float) * scale_linear
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        msg = f'twist linear must be 3 finite values, got {list(linear)}'
        raise TeleopError(msg)
    n = float(np.linalg.norm(v))
    if n > max_linear:
        v = v * (max_linear / n)
    w = float(angular[2]) * scale_angular
    if not np.isfinite(w):
        msg = f'twist angular.z must be finite, got {angular[2]}'
        raise TeleopError(msg)
    w = float(np.clip(w, -max_yaw_rate, max_yaw_rate))
    return VelocityCommand((float(v[0]), float(v[1]), float(v[2])), w, True)


def quat_mul(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> np.ndarray:
    """Hamilton product of unit quaternions ``[w, x, y, z]``."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def yaw_quat(psi: float) -> np.ndarray:
    return np.array([np.cos(psi / 2), 0.0, 0.0, np.sin(psi / 2)])


@dataclass
class Target:
    """A hand target: position (m, world) and orientation ``[w, x, y, z]``."""

    position: np.ndarray
    quat_wxyz: np.ndarray


class TargetIntegrator:
    r"""Integrates velocity commands into a clamped hand target with deadman and timeout.

    Feed it :meth:`command` (a device sample at time ``now``) and :meth:`measured` (the hand's
    pose); call :meth:`tick` whenever a target is wanted (at once after each device sample, and
    at the command rate while a command is live): it returns the target to publish, or None when
    idle (no deadman, silent device, no command yet, or the hand pose not yet known).

    Event-driven, exact for a sampled device: each sample is held (zero-order hold) until the
    next one, and every call integrates the held command over the time elapsed since the last
    call, whatever the spacing of the calls,
    :math:`p(t) = \Pi_W(p(t_k) + v_k\,(t - t_k))`, :math:`\psi(t) = \psi(t_k) + \omega_k (t - t_k)`
    (steps longer than ``max_step`` are cut to it: a stalled process does not jump the hand).
    A sample first closes the interval of the one before it, so the new velocity only acts from
    its own time on. A command stops acting ``timeout`` s after its sample (silent device).

    The published target leads the integrated pose by ``lead`` s of the live command,
    :math:`p^*(t) = \Pi_W(p(t) + v\,\tau)`, :math:`\psi^* = \psi(t) + \omega\,\tau`: the
    simulation ramps each target in over one target period, so a target sent at :math:`t` is
    where the hand is to be at :math:`t + \tau` (``lead`` = the command period). The first
    target of a motion, sent at the device sample itself, therefore already moves the hand; the
    last one (deadman released, device silent, :meth:`stop`) has no lead: the hand stops exactly
    at :math:`p` of the moment the command ended.

    Raises:
        TeleopError: ``timeout`` <= 0, or ``lead`` outside [0, timeout].
    """

    def __init__(self, workspace: Workspace, *, timeout: float = 0.25,
                 max_step: float = 0.05, resume_distance: float = 0.03,
                 lead: float = 0.0) -> None:
        if not timeout > 0:
            msg = f'timeout must be > 0 s, got {timeout}'
            raise TeleopError(msg)
        if not 0 <= lead <= timeout:
            msg = f'lead must be in [0, timeout = {timeout}] s, got {lead}'
            raise TeleopError(msg)
        self.workspace = workspace
        self.timeout = float(timeout)
        self.max_step = float(max_step)     # longest dt integrated at once (s)
        self.resume_distance = float(resume_distance)   # m: resume from the last target
        self.lead = float(lead)             # s: the target leads the integrated pose by v*lead
        self._cmd = VelocityCommand(enabled=False)
        self._cmd_time = -np.inf
        self._t: float | None = None        # the time p and psi are integrated up to
        self._measured: Target | None = None
        self._origin_quat: np.ndarray | None = None
        self._pos: np.ndarray | None = None
        self._yaw = 0.0
        self.active = False

    def measured(self, position: Sequence[float] | np.ndarray,
                 quat_wxyz: Sequence[float] | np.ndarray) -> None:
        q = np.asarray(quat_wxyz, float)
        self._measured = Target(np.asarray(position, float).copy(), q / np.linalg.norm(q))

    def command(self, cmd: VelocityCommand, now: float) -> None:
        """A device sample at ``now``: the previous sample is integrated up to ``now``, then
        this one is held."""
        if self.active:
            self._integrate(float(now))
        self._cmd = cmd
        self._cmd_time = float(now)

    def stop(self, now: float | None = None) -> None:
        """End the current command (at ``now``, else where it was last integrated); the next
        :meth:`tick` gives the final target, without lead, and the hand holds it."""
        if self.active and now is not None:
            self._integrate(float(now))
        self._cmd = VelocityCommand(enabled=False)

    def live(self, now: float) -> bool:
        """Whether the command is to be applied now: deadman held, device heard recently."""
        return self._cmd.enabled and (now - self._cmd_time) <= self.timeout

    def _integrate(self, now: float) -> None:
        """Advance p and psi by the held command from ``_t`` to ``now`` (to the command's
        timeout at the latest; nothing for a released deadman)."""
        t = self._t
        self._t = now if t is None else max(t, now)
        if t is None or self._pos is None or not self._cmd.enabled:
            return
        end = min(now, self._cmd_time + self.timeout)
        dt = float(np.clip(end - t, 0.0, self.max_step))
        if dt > 0:
            self._pos = self.workspace.clamp(self._pos + np.asarray(self._cmd.linear) * dt)
            self._yaw = float(self._yaw + self._cmd.yaw_rate * dt)

    def tick(self, now: float) -> Target | None:
        now = float(now)
        if not self.live(now) or self._measured is None:
            if self.active and self._pos is not None and self._origin_quat is not None:
                self._integrate(now)          # up to the release / the timeout
                self.active = False           # went idle: one last target where it stopped
                return self._target(lead=False)
            self.active = False
            return None
        if not self.active:                   # (re)start from where the hand is
            near = (self._pos is not None and float(np.linalg.norm(
                self._pos - self._measured.position)) <= self.resume_distance)
            if not near:                      # else: go on from the last target (no jump)
                self._pos = self.workspace.clamp(self._measured.position)
                self._origin_quat = self._measured.quat_wxyz.copy()
                self._yaw = 0.0
            self.active = True
            # the motion starts at the sample's time (at most max_step back)
            self._t = max(min(self._cmd_time, now), now - self.max_step)
        self._integrate(now)
        return self._target(lead=True)

    def _target(self, *, lead: bool) -> Target:
        assert self._pos is not None and self._origin_quat is not None
        pos, yaw = self._pos, self._yaw
        if lead and self.lead > 0:
            pos = self.workspace.clamp(pos + np.asarray(self._cmd.linear) * self.lead)
            yaw = yaw + self._cmd.yaw_rate * self.lead
        return Target(pos.copy(), quat_mul(yaw_quat(yaw), self._origin_quat))

    def resync(self) -> None:
        """Forget the current target (after a scene reset): the next motion starts from the
        measured pose."""
        self.active = False
        self._pos = None
        self._t = None
        self._measured = None


def default_workspace(table_height: float, table_center: Sequence[float],
                      table_half_size: Sequence[float], shoulder: Sequence[float] | None = None,
                      reach: float = float('inf'), *, clearance: float = 0.02,
                      height: float = 0.6, margin: float = 0.6) -> Workspace:
    """The hand's workspace in the stick-grasp scene: within ``reach`` of the shoulder, up to
    ``height`` above the table top, and never inside the table (``clearance`` above its top);
    ``margin`` beyond the table's edges horizontally and below its top."""
    cx, cy = float(table_center[0]), float(table_center[1])
    hx, hy = float(table_half_size[0]), float(table_half_size[1])
    lower = (cx - hx - margin, cy - hy - margin, table_height - margin)
    upper = (cx + hx + margin, cy + hy + margin, table_height + height)
    keep_out = ((cx - hx - clearance, cy - hy - clearance, -1e3),
                (cx + hx + clearance, cy + hy + clearance, table_height + clearance))
    center = None if shoulder is None else tuple(float(v) for v in shoulder)
    return Workspace(lower, upper, center, reach, keep_out)  # type: ignore[arg-type]


@dataclass
class GripperToggle:
    """Open/closed gripper state toggled by a button or key: 0 open, 1 closed."""

    closed: bool = False

    def toggle(self) -> float:
        self.closed = not self.closed
        return self.value

    @property
    def value(self) -> float:
        return 1.0 if self.closed else 0.0
