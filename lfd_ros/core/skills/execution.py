r"""Executing a learned task on a robot, and judging whether it did what the skills say.

:class:`TaskExecution` runs the skills of a :class:`~lfd_ros.core.skills.task.Task` one after
the other on a :class:`Robot` (the skill server's ROS wrapper, or a simulation in-process):

- **closed loop between skills**: every skill after the first is planned again from the measured
  configuration when it starts (the task was first planned whole, so an unreachable pose is
  refused before anything moves);
- **goal switching**: while a skill in the ``object`` frame runs and the object's measured pose
  moves by more than ``switch_threshold`` (when ``switch_goals``) while the gripper does not hold
  it (a held object moves with the hand), the rest of the skill is
  re-planned with its goal moving by Eq. (10) of the paper
  (:meth:`~lfd_ros.core.skills.planner.TaskPlanner.switch_goal`);
- **the gripper channel** rides in each skill's trajectory (the robot sends it);
- **outcome, judged, not assumed**: when a skill's time is over, the robot has up to
  ``settle_timeout`` s more to get there; the skill *reached its planned end* when the measured
  hand pose (forward kinematics of the measured joints) is within the tolerances of the planned
  end pose,

  .. math::

      e_p = \|p - p^*\| \le \epsilon_p, \qquad
      e_R = 2 \arccos |\langle q, q^* \rangle| \le \epsilon_R,

  and the gripper *did what the skill says*: closed (holding something, or shut) when the skill's
  gripper channel ends closed (:math:`\ge 0.5`), open (not holding, not shut) when it ends open
  (a skill whose gripper is open from start to end is judged by the opening alone: touching
  an object with the outside of the open fingers, as a push does, is not holding it).
  The execution succeeds only when every skill did both; running out of time is not success.
  The first skill that fails stops the execution (the arm holds where it is), with its errors
  and tolerances in the message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.skills.errors import SkillError
from lfd_ros.core.skills.planner import SkillPlan, TaskPlanner
from lfd_ros.core.skills.task import Task
from lfd_ros.errors import LfdError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GripperMeasurement:
    """What a gripper reports (the fields of lfd_msgs/GripperState the judgement reads)."""

    opening: float          # distance between the fingers (m)
    in_contact: bool        # a finger touches an object
    grip_force: float       # normal force of the fingers on objects (N)


class Robot(Protocol):
    """The robot an execution runs on (measured state in, trajectories out)."""

    def now(self) -> float:
        """The robot's time (s; simulation time in a simulation)."""
        ...

    def joint_positions(self) -> FloatArray | None:
        """Measured configuration in the planner's ``kin.joint_names`` order; None before the
        first measurement."""
        ...

    def object_pose(self) -> FloatArray | None:
        """The object's measured pose ``[x, y, z, qw, qx, qy, qz]``, None when unknown."""
        ...

    def gripper(self) -> GripperMeasurement | None:
        """The executing hand's gripper, None when nothing measures it."""
        ...

    def send(self, plan: SkillPlan) -> None:
        """Start ``plan`` (its joint trajectory and gripper channel) now."""
        ...

    def hold(self) -> None:
        """Stop the arm where it is."""
        ...

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` pass (sleep on a robot, step a simulation)."""
        ...


@dataclass(frozen=True)
class ExecutionConfig:
    """Tolerances and rates of an execution (module docstring for the judgement)."""

    position_tolerance: float = 0.02      # m, measured hand vs planned end position
    orientation_tolerance: float = 0.35   # rad (20 deg)
    settle_timeout: float = 1.0           # s the robot has after a skill's time to get there
    grip_force: float = 0.5               # N from which touching fingers hold something
    closed_opening: float = 0.004         # m: an opening at most this is shut
    switch_goals: bool = False            # follow the measured object pose (goal switching)
    switch_threshold: float = 0.01        # m the object must move to switch the goal
    duration_scale: float = 1.0           # 0 or 1: the demonstrated speed
    poll: float = 0.05                    # s between checks

    def __post_init__(self) -> None:
        for name in ('position_tolerance', 'orientation_tolerance', 'poll'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                msg = f'{name} must be a finite number > 0, got {v}'
                raise SkillError(msg)
        for name in ('settle_timeout', 'grip_force', 'closed_opening', 'switch_threshold',
                     'duration_scale'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                msg = f'{name} must be a finite number >= 0, got {v}'
                raise SkillError(msg)


@dataclass(frozen=True)
class Feedback:
    """Progress of a running execution (the ExecuteTask feedback fields)."""

    skill: str
    index: int
    count: int
    phase: float        # DMP phase x in (0, 1]
    progress: float     # fraction of the task's planned time done


@dataclass(frozen=True)
class SkillOutcome:
    """How one executed skill ended, measured."""

    name: str
    index: int
    position_error: float        # m (nan: not measured)
    orientation_error: float     # rad
    position_tolerance: float
    orientation_tolerance: float
    gripper_expected: str        # 'open' or 'closed'
    gripper_measured: str        # 'open', 'closed' or 'unmeasured'
    goal_switches: int = 0

    @property
    def reached(self) -> bool:
        return (self.position_error <= self.position_tolerance
                and self.orientation_error <= self.orientation_tolerance)

    @property
    def gripper_ok(self) -> bool:
        return self.gripper_measured == self.gripper_expected

    @property
    def success(self) -> bool:
        return self.reached and self.gripper_ok

    def describe(self) -> str:
        if not np.isfinite(self.position_error):
            where = 'the hand pose was not measured (no joint state)'
        else:
            where = (f'end {self.position_error * 1000:.1f} mm / '
                     f'{math.degrees(self.orientation_error):.1f} deg from the plan '
                     f'(tolerance {self.position_tolerance * 1000:.0f} mm / '
                     f'{math.degrees(self.orientation_tolerance):.0f} deg)')
        grip = (f'gripper {self.gripper_measured}' if self.gripper_ok else
                f'gripper {self.gripper_measured}, the skill says {self.gripper_expected}')
        return f'{self.name}: {where}, {grip}'


@dataclass(frozen=True)
class ExecutionResult:
    """The judged end of an execution. ``status``: 'succeeded', 'failed' (a skill missed its
    end or its gripper state), 'cancelled' or 'stopped' (the caller's stop reason)."""

    status: str
    message: str
    skills: tuple[SkillOutcome, ...] = ()
    skills_executed: int = 0
    goal_switches: tuple[str, ...] = field(default=())

    @property
    def success(self) -> bool:
        return self.status == 'succeeded'


def orientation_error(q: Sequence[float], q_ref: Sequence[float]) -> float:
    """Angle (rad) between two unit quaternions, :math:`2 \\arccos |\\langle q, q^* \\rangle|`."""
    a = np.asarray(q, dtype=float)
    b = np.asarray(q_ref, dtype=float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(2.0 * math.acos(min(1.0, abs(float(a @ b)))))


def gripper_state(g: GripperMeasurement | None, config: ExecutionConfig) -> str:
    """'closed' when holding something (touching with at least ``grip_force``) or shut
    (opening <= ``closed_opening``), 'open' otherwise, 'unmeasured' without a measurement."""
    if g is None or not np.isfinite(g.opening):
        return 'unmeasured'
    holding = bool(g.in_contact) and float(g.grip_force) >= config.grip_force
    return 'closed' if holding or float(g.opening) <= config.closed_opening else 'open'


Stop = Callable[[], 'str | None']


@dataclass
class _Running:
    """The skill being executed: its plan (replaced when its goal switches), the measured
    start of that plan, when the skill started, where the running plan starts within the skill
    (``offset``) and ends (``end``, in the plan's time), the goal switches so far."""

    plan: SkillPlan
    q_start: FloatArray
    t0: float
    offset: float = 0.0
    end: float = 0.0
    switches: int = 0


@dataclass
class _Progress:
    """The execution so far: the planned duration of all skills (``total``) and of the ones
    done, the object's last known position (``obj0``), the outcomes, the skills whose goal
    switched."""

    total: float
    obj0: FloatArray | None
    done: float = 0.0
    outcomes: list[SkillOutcome] = field(default_factory=list)
    switched: list[str] = field(default_factory=list)


class TaskExecution:
    """One execution of ``task`` for task ``parameters`` on ``robot`` (module docstring)."""

    def __init__(self, planner: TaskPlanner, task: Task,
                 parameters: Mapping[str, Sequence[float]], robot: Robot,
                 config: ExecutionConfig | None = None,
                 log: Callable[[str], None] | None = None) -> None:
        self.planner = planner
        self.task = task
        self.params: dict[str, list[float]] = {k: list(v) for k, v in parameters.items()}
        self.robot = robot
        self.cfg = config or ExecutionConfig()
        self.log = log or (lambda text: None)
        self.plans: list[SkillPlan] = []
        self._q0: FloatArray | None = None

    # ------------------------------------------------------------------ helpers
    def _q(self, fallback: FloatArray | None = None) -> FloatArray:
        q = self.robot.joint_positions()
        if q is None:
            if fallback is None:
                msg = 'no measured joint state: the robot publishes none'
                raise SkillError(msg)
            return fallback
        return np.asarray(q, dtype=float)

    def plan(self, q_start: FloatArray | None = None) -> list[SkillPlan]:
        """Plan the whole task from ``q_start`` (default: measured) -- refuses (SkillError)
        an unreachable or invalid task before anything moves."""
        q = self._q() if q_start is None else np.asarray(q_start, dtype=float)
        self._q0 = q
        self.plans = self.planner.plan_task(self.task, q, parameters=self.params,
                                            duration_scale=self.cfg.duration_scale)
        return self.plans

    def _judge(self, plan: SkillPlan, index: int, switches: int) -> SkillOutcome:
        q = self.robot.joint_positions()
        if q is None:
            e_p, e_r = float('nan'), float('nan')
        else:
            pos, quat = self.planner.kin.fk(np.asarray(q, dtype=float), self.planner.hand)
            end = plan.poses[-1]
            e_p = float(np.linalg.norm(np.asarray(pos) - end[:3]))
            e_r = orientation_error(quat, end[3:])
        expected = 'closed' if plan.skill.gripper_end >= 0.5 else 'open'
        g = self.robot.gripper()
        if plan.skill.gripper_start < 0.5 and expected == 'open' and g is not None:
            # the skill keeps the gripper open: touching the object with the outside of the
            # fingers (a push) is not holding it, only shut fingers are closed
            g = GripperMeasurement(g.opening, False, 0.0)
        return SkillOutcome(plan.skill.name, index, e_p, e_r, self.cfg.position_tolerance,
                            self.cfg.orientation_tolerance, expected,
                            gripper_state(g, self.cfg), switches)

    def _settle(self, plan: SkillPlan, index: int, switches: int,
                stop: Stop) -> SkillOutcome | str:
        """Judge the skill's end, giving the robot up to ``settle_timeout`` s to get there;
        the stop reason when stopped meanwhile."""
        deadline = self.robot.now() + self.cfg.settle_timeout
        while True:
            outcome = self._judge(plan, index, switches)
            if outcome.success or self.robot.now() >= deadline:
                return outcome
            reason = stop()
            if reason:
                return reason
            self.robot.wait(self.cfg.poll)

    # --------------------------------------------------------------------- run
    def run(self, stop: Stop | None = None,
            feedback: Callable[[Feedback], None] | None = None) -> ExecutionResult:
        """Execute (planning first unless :meth:`plan` was called); ``stop()`` is polled and a
        non-empty reason ('cancel' or any other) stops the execution with the arm held."""
        stop = stop or (lambda: None)
        feedback = feedback or (lambda fb: None)
        if not self.plans:
            self.plan()
        plans = list(self.plans)
        progress = _Progress(
            total=sum(float(p.joints.t[-1]) for p in plans) or 1e-9,
            obj0=(np.asarray(self.params['object_pose'], dtype=float)
                  if 'object_pose' in self.params else None))
        outcomes, switched = progress.outcomes, progress.switched
        q_prev = self._q0 if self._q0 is not None else self._q()
        for i, planned in enumerate(plans):
            plan = self._replanned(i, planned) if i > 0 else planned
            q_start = self._q(fallback=q_prev)
            self._log_adjustments(plan)
            self.robot.send(plan)
            running = _Running(plan, q_start, self.robot.now(), end=float(plan.joints.t[-1]))
            reason = self._follow(running, progress, i, len(plans), stop, feedback)
            plan = running.plan
            if reason:
                return self._stopped(reason, plan, i, outcomes, switched)
            progress.done += running.end + running.offset
            q_prev = plan.q_end
            judged = self._settle(plan, i, running.switches, stop)
            if isinstance(judged, str):
                return self._stopped(judged, plan, i, outcomes, switched)
            outcomes.append(judged)
            if not judged.success:
                self.robot.hold()
                return ExecutionResult(
                    'failed', f'skill {i + 1} of {len(plans)} did not do what it says: '
                    f'{judged.describe()}', tuple(outcomes), i + 1, tuple(switched))
        worst = max(outcomes, key=lambda o: o.position_error)
        return ExecutionResult(
            'succeeded', f'executed {len(plans)} skills of {self.task.name!r}, each reached its '
            f'planned end (largest error {worst.position_error * 1000:.1f} mm in '
            f'{worst.name}, tolerance {self.cfg.position_tolerance * 1000:.0f} mm) with the '
            'gripper as the skill says', tuple(outcomes), len(plans), tuple(switched))

    def _replanned(self, i: int, planned: SkillPlan) -> SkillPlan:
        """Skill ``i`` re-planned from the measured state (closed loop between skills); the
        plan made at the start when that fails."""
        try:
            return self.planner.plan_in_task(
                self.task, i, self._q(), parameters=self.params,
                duration=planned.duration / planned.joints.retime_factor)
        except LfdError as err:
            self.log(f're-planning {planned.skill.name} from the measured state '
                     f'failed ({err}); running the plan made at the start')
            return planned

    def _log_adjustments(self, plan: SkillPlan) -> None:
        """Say what the planner changed of the learned skill to reach it here."""
        if plan.shape < 1.0:
            self.log(f'{plan.skill.name}: the path with its learned shape is not reachable '
                     f'here; planned with {plan.shape:.0%} of the shape (same start, goal '
                     'and duration)')
        if plan.moved > 0:
            why = f' ({plan.moved_because})' if plan.moved_because else ''
            self.log(f'{plan.skill.name}: its goal is not reachable here{why}; the way point '
                     f'was moved {plan.moved:.0%} of the way towards {plan.moved_towards}')

    def _follow(self, running: _Running, progress: _Progress, i: int, n: int, stop: Stop,
                feedback: Callable[[Feedback], None]) -> str | None:
        """Follow the sent plan of skill ``i`` (of ``n``) to its end, switching its goal when
        the object moved (``switch_goals``) and reporting the progress; the stop reason when
        stopped meanwhile."""
        while True:
            reason = stop()
            if reason:
                return reason
            elapsed = self.robot.now() - running.t0
            obj = self.robot.object_pose() if self.cfg.switch_goals else None
            if obj is not None and gripper_state(self.robot.gripper(), self.cfg) == 'closed':
                progress.obj0, obj = np.asarray(obj, dtype=float), None   # held: moves with us
            obj0 = progress.obj0
            if (running.plan.skill.frame == 'object' and obj is not None and obj0 is not None
                    and np.linalg.norm(np.asarray(obj)[:2] - obj0[:2])
                    > self.cfg.switch_threshold
                    and elapsed - running.offset < running.end - 0.05):
                progress.obj0 = np.asarray(obj, dtype=float)
                self._switch_goal(running, obj, elapsed, progress.switched)
            offset, end = running.offset, running.end
            local = elapsed - offset
            feedback(Feedback(running.plan.skill.name, i, n, running.plan.phase(local + offset),
                              min(1.0, (progress.done + min(elapsed, end + offset))
                                  / progress.total)))
            if local >= end:
                return None
            self.robot.wait(self.cfg.poll)

    def _switch_goal(self, running: _Running, obj: Sequence[float] | FloatArray, elapsed: float,
                     switched: list[str]) -> None:
        """The object moved to ``obj``: switch the running skill's goal (from ``elapsed`` s
        into it), or say why not."""
        new_params = dict(self.params, object_pose=list(map(float, obj)))
        try:
            running.plan = self.planner.switch_goal(running.plan, running.q_start,
                                                    elapsed - running.offset, new_params)
            self.params = new_params
            self.robot.send(running.plan)
            running.offset = elapsed
            running.end = float(running.plan.joints.t[-1])
            running.q_start = self._q(fallback=running.q_start)
            running.switches += 1
            switched.append(running.plan.skill.name)
            self.log(f'object moved: goal switched in {running.plan.skill.name}')
        except LfdError as err:
            self.params = new_params
            self.log(f'goal switch refused: {err}')

    def _stopped(self, reason: str, plan: SkillPlan, index: int,
                 outcomes: list[SkillOutcome], switched: list[str]) -> ExecutionResult:
        self.robot.hold()
        status = 'cancelled' if reason == 'cancel' else 'stopped'
        text = (f'cancelled during skill {plan.skill.name!r}' if status == 'cancelled'
                else f'{reason} (during {plan.skill.name!r})')
        return ExecutionResult(status, text, tuple(outcomes), index, tuple(switched))


def with_tolerances(config: ExecutionConfig, position: float = 0.0,
                    orientation: float = 0.0) -> ExecutionConfig:
    """``config`` with the tolerances that are given (> 0) replaced."""
    changes: dict[str, Any] = {}  # ExecutionConfig fields
    if position > 0:
        changes['position_tolerance'] = float(position)
    if orientation > 0:
        changes['orientation_tolerance'] = float(orientation)
    return replace(config, **changes) if changes else config
