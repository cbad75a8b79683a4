"""Headless demonstrations recorded as a person's would be: sensors only, truth held aside.

:func:`record_person_demo` runs one demonstration in an in-process :class:`SimWorld` by either
operator style (``'scripted'``: :class:`~lfd_ros.sim.demonstrator.StickGraspDemonstrator`,
``'continuous'``: :class:`~lfd_ros.sim.continuous_operator.ContinuousOperator`), samples what the
simulation bridge publishes (joint states, wrenches, IMU, hand pose / twist / gripper of every
hand, the stick's pose: the topics a recorder puts in a bag, :mod:`lfd_ros.topics`) as messages,
and turns them into a :class:`~lfd_ros.core.demo.Demonstration` with the very extraction a bag
goes through (:class:`lfd_ros.core.features.StreamCollector` and
:func:`~lfd_ros.core.features.resample`). The demonstration has no task parameters, no
ground-truth phases and no outcome, like a person's recording started without parameters; the
operator's phases, the configuration and the outcome are returned beside it, for scoring only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from lfd_ros import topics
from lfd_ros.core.demo import Demonstration
from lfd_ros.core.features import DEFAULT_RATE, NS, StreamCollector, resample
from lfd_ros.sim.continuous_operator import STYLES, ContinuousOperator, PersonStyle
from lfd_ros.sim.demonstrator import Command, Observation, StickGraspDemonstrator, Variation
from lfd_ros.sim.errors import DemonstrationError
from lfd_ros.sim.runner import observe, prepare
from lfd_ros.sim.task import Outcome, OutcomeMonitor, TaskConfig
from lfd_ros.sim.tasks import DEFAULT_TASK
from lfd_ros.sim.world import SimWorld

if TYPE_CHECKING:
    from lfd_ros.sim.tasks import TaskSpec


class Operator(Protocol):
    """What a teleoperator (scripted or person-like) offers the episode loop."""

    timeline: list[tuple[str, float]]

    def start(self, t: float, hand_position: Any, hand_quat: Any,
              obs: Observation) -> Command: ...

    def update(self, t: float, obs: Observation) -> Command: ...


def make_operator(style: str, config: TaskConfig, *, rest_z: float, hand: str,
                  rng: np.random.Generator, variation: Variation | None = None,
                  person: PersonStyle | None = None) -> Operator:
    """The operator of ``style`` (:data:`~lfd_ros.sim.continuous_operator.STYLES`)."""
    if style == 'scripted':
        return StickGraspDemonstrator(config, rest_z=rest_z, hand=hand, variation=variation,
                                      rng=rng)
    if style == 'continuous':
        return ContinuousOperator(config, rest_z=rest_z, hand=hand, style=person, rng=rng)
    msg = f'unknown operator style {style!r}; valid: {list(STYLES)}'
    raise DemonstrationError(msg)


def _stamp(t: float) -> SimpleNamespace:
    sec, nanosec = divmod(int(round(t * NS)), NS)
    return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec), frame_id='world')


def _vec(v: Any) -> SimpleNamespace:
    return SimpleNamespace(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose_msg(t: float, pose: Any) -> SimpleNamespace:
    p = np.asarray(pose, dtype=float)
    q = SimpleNamespace(w=p[3], x=p[4], y=p[5], z=p[6])
    return SimpleNamespace(header=_stamp(t), pose=SimpleNamespace(position=_vec(p[:3]),
                                                                  orientation=q))


def sensor_messages(world: SimWorld) -> list[tuple[str, str, Any]]:
    """``(topic, msgtype, message)`` of every feature topic the sim bridge publishes, now."""
    t = world.time
    robot = world.robot
    names, q, qd, eff = world.joint_state()
    out: list[tuple[str, str, Any]] = [(topics.JOINT_STATES, 'sensor_msgs/msg/JointState',
                                        SimpleNamespace(header=_stamp(t), name=list(names),
                                                        position=q, velocity=qd, effort=eff))]
    for sensor in robot.wrench_sensors:
        force, torque = world.wrench(sensor)
        out.append((topics.wrench(sensor), 'geometry_msgs/msg/WrenchStamped', SimpleNamespace(
            header=_stamp(t), wrench=SimpleNamespace(force=_vec(force), torque=_vec(torque)))))
    if robot.imu is not None:
        quat, gyro, acc = world.imu()
        out.append((topics.IMU, 'sensor_msgs/msg/Imu', SimpleNamespace(
            header=_stamp(t), orientation=SimpleNamespace(w=quat[0], x=quat[1], y=quat[2],
                                                          z=quat[3]),
            angular_velocity=_vec(gyro), linear_acceleration=_vec(acc))))
    for hand in robot.arms:
        pos, quat = world.hand_pose(hand)
        out.append((topics.hand_pose(hand), 'geometry_msgs/msg/PoseStamped',
                    _pose_msg(t, [*pos, *quat])))
        lin, ang = world.hand_twist(hand)
        out.append((topics.hand_twist(hand), 'geometry_msgs/msg/TwistStamped', SimpleNamespace(
            header=_stamp(t), twist=SimpleNamespace(linear=_vec(lin), angular=_vec(ang)))))
    for hand in robot.grippers:
        g = world.gripper(hand)
        out.append((topics.gripper_state(hand), 'lfd_msgs/msg/GripperState', SimpleNamespace(
            header=_stamp(t), hand=hand, opening=g.opening, command=g.command,
            in_contact=g.in_contact, grip_force=g.grip_force)))
    out.append((topics.OBJECT_POSE, 'geometry_msgs/msg/PoseStamped',
                _pose_msg(t, world.object_pose())))
    return out


class SensorLog:
    """Sensor messages of a world over time, as a recorder would keep them."""

    def __init__(self) -> None:
        self.collector = StreamCollector()
        self.t0: float | None = None

    def sample(self, world: SimWorld) -> None:
        if self.t0 is None:
            self.t0 = world.time
        for topic, msgtype, msg in sensor_messages(world):
            self.collector.add(topic, msgtype, 0, msg)

    def demonstration(self, name: str, *, task: str, robot: str,
                      rate: float = DEFAULT_RATE) -> tuple[Demonstration, float]:
        """The features on a ``rate`` Hz base (no parameters, no phases) and its start time."""
        series = resample(self.collector, rate=rate)
        demo = Demonstration(name=name, task=task, robot=robot, t=series.t,
                             features=series.features, feature_names=series.feature_names)
        return demo, series.t0_ns / NS


@dataclass(frozen=True)
class PersonDemo:
    """One headless demonstration: what the learner may read, and the truth held aside."""

    demo: Demonstration                      # sensors only: no parameters, phases, outcome
    style: str
    config: TaskConfig                       # scoring only
    outcome: Outcome                         # scoring only
    timeline: tuple[tuple[str, float], ...]  # (phase, s from the demo's start), scoring only

    def truth_changepoints(self) -> list[int]:
        """Sample indices where the operator's phase changed (the ground-truth cut)."""
        rate = self.demo.rate or DEFAULT_RATE
        n = self.demo.n_samples
        return [int(round(t * rate)) for _, t in self.timeline[1:] if 0 < t * rate < n]


def _operator_and_monitor(rest_z: float, config: TaskConfig, hand: str, *, style: str,
                         rng: np.random.Generator, variation: Variation | None,
                         person: PersonStyle | None,
                         spec: TaskSpec | None) -> tuple[Operator, Any]:
    """The operator of ``style`` and the outcome monitor: the stick grasp's (``spec`` None),
    else the task's scripted teleoperator and success criterion."""
    if spec is None:
        op: Operator = make_operator(style, config, rest_z=rest_z, hand=hand,
                                     rng=rng, variation=variation, person=person)
        return op, OutcomeMonitor(config.object_pose, config.goal_pose, rest_z)
    if style != 'scripted':
        msg = f'task {spec.name!r} has only the scripted operator, not {style!r}'
        raise DemonstrationError(msg)
    op = spec.make_demonstrator(config, rest_z=rest_z, hand=hand, rng=rng,
                                variation=variation)
    return op, spec.make_monitor(config.object_pose, config.goal_pose, rest_z)


def record_person_demo(world: SimWorld, config: TaskConfig, *, style: str = 'continuous',
                       rng: np.random.Generator | None = None, rate: float = 100.0,
                       sample_rate: float = 200.0, settle: float = 0.3, after: float = 0.5,
                       variation: Variation | None = None, person: PersonStyle | None = None,
                       task: str = DEFAULT_TASK,
                       on_step: Callable[[SimWorld, Command], None] | None = None,
                       spec: TaskSpec | None = None) -> PersonDemo:
    """Perform and record one demonstration of ``config`` by the ``style`` operator.

    ``rate`` is the teleoperation command rate and ``sample_rate`` the sensor rate (Hz); the
    recording runs from the operator's first command to ``after`` s past its last one.
    ``spec``: another task of :mod:`lfd_ros.sim.tasks` (its scripted teleoperator -- the only
    style it has -- its success criterion and its name); default the stick grasp.
    """
    if not (rate > 0 and sample_rate >= rate):
        msg = f'rate must be > 0 and sample_rate >= rate, got {rate} and {sample_rate}'
        raise DemonstrationError(msg)
    hand = world.robot.grasp_hand
    prepare(world, config, settle=settle)
    gen = rng if rng is not None else np.random.default_rng(config.seed)
    op, monitor = _operator_and_monitor(world.scene.rest_z, config, hand, style=style, rng=gen,
                                        variation=variation, person=person, spec=spec)
    if spec is not None:
        task = spec.name
    dt = world.physics.timestep
    per_sample = max(1, int(round(1.0 / (sample_rate * dt))))
    samples = max(1, int(round(1.0 / (rate * dt))) // per_sample)
    log = SensorLog()
    log.sample(world)
    pos, quat = world.hand_pose(hand)
    cmd = op.start(world.time, pos, quat, observe(world, hand))
    while True:
        world.set_hand_target(hand, cmd.position, cmd.quat_wxyz)
        world.set_gripper(hand, cmd.gripper)
        if on_step is not None:
            on_step(world, cmd)
        for _ in range(samples):
            world.step(per_sample)
            log.sample(world)
        obs = observe(world, hand)
        monitor.update(cmd.phase, obs.object_pose, obs.fingers_touching)
        if cmd.done:
            break
        cmd = op.update(world.time, obs)
    for _ in range(max(1, int(round(after * sample_rate)))):
        world.step(per_sample)
        log.sample(world)
    obs = observe(world, hand)
    outcome = monitor.result(obs.object_pose, obs.fingers_touching)
    demo, t0 = log.demonstration(config.demo_id, task=task, robot=world.robot.name)
    timeline = tuple((name, t - t0) for name, t in op.timeline)
    return PersonDemo(demo, style, config, outcome, timeline)
