"""``teleop_demonstrator``: the scripted teleoperator, performing the stick-grasp task over DDS.

Thin: the FSM is :class:`lfd_ros.sim.demonstrator.StickGraspDemonstrator` and the episode (what
the teleoperator sees, and the judgement) :class:`lfd_ros.sim.episode.Episode`, fed from the
stick pose and GripperState topics. For each configuration (the 3 x 3 grid, or seeded random
ones) the node resets the simulation (``/lfd/sim/reset``), starts the recorder when one serves
``/lfd/recorder/start``, drives the hand through the Cartesian teleoperation topics only, publishes
the ground-truth phase on ``/lfd/demo_phase`` at each change and the outcome on
``/lfd/demo_outcome`` (transient local, so that a late subscriber still gets every outcome;
``bag_path`` is not a field of DemoOutcome: the recorder's status names the bag), then stops the
recorder with the outcome. It runs on simulation time. Each outcome is also printed on stdout as
one ``lfd-outcome: {json}`` line (for people reading the log; programs read the topic).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from std_msgs.msg import Float64

from lfd_msgs.msg import DemoOutcome, DemoPhase, GripperState, TaskParameters
from lfd_msgs.srv import ResetSim, StartRecording, StopRecording

from lfd_ros import LfdError, topics
from lfd_ros.client import take_latest
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.specs.teleop_demonstrator import TeleopDemonstratorParams
from lfd_ros.sim.demonstrator import Command, Variation
from lfd_ros.sim.episode import Episode, GripperSample, LatestState
from lfd_ros.sim.person_demo import Operator, make_operator
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.task import TaskConfig, default_configs, random_configs
from lfd_ros.sim.tasks import DEFAULT_TASK, TASKS

#: the state readers keep only the latest sample, best effort
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)

#: s by which the object pose may be older than the gripper state in an observation that is
#: judged (the object pose comes at 100 Hz, the gripper state at 500 Hz)
SYNC_S = 0.05
_NO_RESPONSE = object()     # a service call that ended without a response


def _params_msg(config: TaskConfig) -> TaskParameters:
    return conv.task_parameters(config.object_pose, config.goal_pose, TaskParameters)


class TeleopDemonstratorNode(Node):
    """Runs ``count`` demonstrations one after the other, then reports ``finished``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('teleop_demonstrator', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, True)], **kwargs)
        self.params = p = params.declare(self, TeleopDemonstratorParams)
        robot = load_robot(p.robot, jvrc1_dir=p.jvrc1_dir or None)
        self.robot = robot
        self.hand = robot.grasp_hand
        self.task = p.task
        # a task of the registry (lfd_ros.sim.tasks) brings its scene, range, teleoperator and
        # success criterion; any other name is a recording name for the stick grasp
        self.spec = TASKS.get(self.task) if self.task != DEFAULT_TASK else None
        self.scene = self.spec.scene(robot) if self.spec else scene_config(robot)
        ranges = self.spec.ranges if self.spec else None
        self.configs = (random_configs(self.scene, p.count, seed=p.seed, ranges=ranges)
                        if p.random
                        else default_configs(self.scene, p.count, seed=p.seed, ranges=ranges))
        self.recorder_mode = p.recorder
        self.recorder_wait = p.recorder_wait
        self.settle = p.settle
        self.after = p.after
        self.notes = p.notes
        self.variation = Variation() if p.variation else Variation.none()
        self.style = p.style
        self.as_person = p.as_person
        self._create_interfaces(p.rate)
        # after the interfaces: recorder_wait (the wall time to discover the recorder) starts
        # once its clients exist (started before them, test_demos_as_person went on without
        # the recorder in 4 of 5 runs)
        self.world = LatestState()
        self._object_t = -1.0
        self._grip_t = -1.0
        self._stale: list[float] = []     # ages of the object poses not judged (this demo)
        self._hand: np.ndarray | None = None
        self.state = 'wait'
        self.index = 0
        self._future: Future | None = None
        self._deadline = 0.0
        self._reset_t = 0.0
        self._wall0 = time.monotonic()
        self._use_recorder = False
        self.demo: Operator | None = None
        self.episode = Episode(hand=self.hand, rest_z=self.scene.rest_z,
                               monitor=self.spec.make_monitor if self.spec else None)
        self.outcomes: list[dict[str, Any]] = []
        self.finished = False
        self.get_logger().info(f'{len(self.configs)} demonstrations of {self.task!r} on '
                               f'{robot.name!r} ({self.hand} hand)')

    def _create_interfaces(self, rate: float) -> None:
        """The teleoperation and event publishers, the state subscriptions, the simulation and
        recorder clients, the FSM's timer at ``rate`` Hz."""
        self.target_pub = self.create_publisher(PoseStamped, topics.teleop_target(self.hand), 10)
        self.gripper_pub = self.create_publisher(Float64, topics.teleop_gripper(self.hand), 10)
        self.phase_pub = self.create_publisher(DemoPhase, topics.DEMO_PHASE, 10)
        self.outcome_pub = self.create_publisher(DemoOutcome, topics.DEMO_OUTCOME, QoSProfile(
            depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # the teleoperator acts on the latest state: best effort, depth 1. A reliable reader
        # delivers in order, so one sample lost while this process was starved held every later
        # one back until the writer repaired it (seen: the object pose 1.8 s stale, and a drop
        # of the stick judged when the gripper opened at the goal). The readers belong to a
        # node no executor spins: each tick takes the latest sample of each (about 1 100
        # callbacks a second at the 500 Hz state rate otherwise, for a 50 Hz teleoperator)
        self._state_node = rclpy.create_node(
            f'_{self.get_name()}_state', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._readers = [
            (self._state_node.create_subscription(cls, topic, lambda *_: None, LATEST_QOS,
                                                  raw=True), callback)
            for cls, topic, callback in (
                (PoseStamped, topics.OBJECT_POSE, self.object_callback),
                (PoseStamped, topics.hand_pose(self.hand), self.hand_callback),
                (GripperState, topics.gripper_state(self.hand), self.gripper_callback))]
        self.reset_client = self.create_client(ResetSim, topics.SIM_RESET)
        self.start_client = self.create_client(StartRecording, topics.RECORDER_START)
        self.stop_client = self.create_client(StopRecording, topics.RECORDER_STOP)
        self.create_timer(1.0 / rate, self.timer_callback)

    # ------------------------------------------------------------ observations
    def object_callback(self, msg: PoseStamped) -> None:
        self.world.set_object(conv.pose_to_array(msg.pose))
        self._object_t = conv.stamp_to_sec(msg.header.stamp)

    def hand_callback(self, msg: PoseStamped) -> None:
        self._hand = conv.pose_to_array(msg.pose)

    def gripper_callback(self, msg: GripperState) -> None:
        self.world.set_gripper(self.hand, GripperSample(float(msg.opening), bool(msg.in_contact),
                                                        float(msg.grip_force),
                                                        float(msg.command)))
        self._grip_t = conv.stamp_to_sec(msg.header.stamp)

    def take_state(self) -> None:
        """Hand the latest pending sample of each state reader (if any) to its callback."""
        for sub, callback in self._readers:
            latest = take_latest(sub)
            if latest is not None:
                callback(deserialize_message(latest, sub.msg_type))

    def destroy_node(self) -> None:
        """Destroy the state readers' node too."""
        self._state_node.destroy_node()
        super().destroy_node()

    # ---------------------------------------------------------------- helpers
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds / 1e9

    def _send(self, cmd: Command, now: float) -> None:
        stamp = conv.sec_to_stamp(now, Time)
        msg = conv.array_to_pose_stamped([*cmd.position, *cmd.quat_wxyz], stamp, PoseStamped)
        self.target_pub.publish(msg)
        self.gripper_pub.publish(Float64(data=float(cmd.gripper)))
        if cmd.phase_changed and not self.as_person:
            ph = conv.demo_phase(self.configs[self.index].demo_id, cmd.phase_index, cmd.phase,
                                 stamp, DemoPhase)
            self.phase_pub.publish(ph)
            self.get_logger().info(f'{ph.demo_id}: {cmd.phase}')

    # -------------------------------------------------------------- the FSM
    def timer_callback(self) -> None:
        try:
            self.take_state()
            self._tick()
        except LfdError as err:
            self.get_logger().error(f'demonstration failed: {err}')
            self._finish_demo({'success': False, 'message': str(err), 'max_lift': 0.0,
                               'place_error': float('nan')})

    def _tick(self) -> None:
        """One step of the demonstration FSM: the handler of the current state (``wait``,
        ``resetting``, ``settling``, ``starting``, ``begin``, ``running``, ``after``,
        ``stopping``; ``finished`` has none)."""
        now = self._now()
        config = self.configs[self.index] if self.index < len(self.configs) else None
        handler = getattr(self, f'_on_{self.state}', None)
        if handler is not None:
            handler(now, config)

    def _done(self) -> Any:
        """The answer of the pending service call (None while it is pending)."""
        if not self._future or not self._future.done():
            return None
        res = self._future.result()
        return _NO_RESPONSE if res is None else res

    def _on_wait(self, now: float, config: TaskConfig | None) -> None:
        """Once the simulation (and the recorder, unless ``never``) serves: reset the scene."""
        if now <= 0 or not self.reset_client.service_is_ready():
            return
        if self.recorder_mode == 'never':
            self._use_recorder = False
        elif self.start_client.service_is_ready() and self.stop_client.service_is_ready():
            self._use_recorder = True
        elif time.monotonic() - self._wall0 < self.recorder_wait and self.index == 0:
            return
        elif self.recorder_mode == 'always':
            msg = f'no recorder serves {topics.RECORDER_START}'
            raise LfdError(msg)
        assert config is not None
        req = ResetSim.Request()
        req.parameters = _params_msg(config)
        req.ready = True
        self._future = self.reset_client.call_async(req)
        self.state = 'resetting'

    def _on_resetting(self, now: float, config: TaskConfig | None) -> None:
        res = self._done()
        if res is None:
            return
        if res is _NO_RESPONSE or not res.success:
            msg = f'reset failed: {getattr(res, "message", "no response")}'
            raise LfdError(msg)
        self._reset_t = now
        self.state = 'settling'

    def _on_settling(self, now: float, config: TaskConfig | None) -> None:
        """Settled (and a fresh object pose): start the recorder, if one is used."""
        if now < self._reset_t + self.settle or self._object_t < self._reset_t + 0.05:
            return
        assert config is not None
        if not self._use_recorder:
            self.state = 'begin'
            return
        req = StartRecording.Request()
        req.task = self.task
        req.demo_id = config.demo_id
        req.notes = self.notes
        if not self.as_person:
            req.parameters = _params_msg(config)
        req.robot = self.robot.name
        self._future = self.start_client.call_async(req)
        self.state = 'starting'

    def _on_starting(self, now: float, config: TaskConfig | None) -> None:
        res = self._done()
        if res is None:
            return
        if res is _NO_RESPONSE or not res.success:
            self.get_logger().warning(
                f'recorder did not start: {getattr(res, "message", "no response")}')
            self._use_recorder = False
        self.state = 'begin'

    def _on_begin(self, now: float, config: TaskConfig | None) -> None:
        """The teleoperator of this configuration takes over the hand."""
        assert config is not None and self._hand is not None
        if self.spec is not None:
            self.demo = self.spec.make_demonstrator(
                config, rest_z=self.scene.rest_z, hand=self.hand, variation=self.variation,
                rng=np.random.default_rng(config.seed))
        else:
            self.demo = make_operator(self.style, config, rest_z=self.scene.rest_z,
                                      hand=self.hand, variation=self.variation,
                                      rng=np.random.default_rng(config.seed))
        obs = self.episode.initialize(self.world, config)
        cmd = self.demo.start(now, self._hand[:3], self._hand[3:], obs)
        self._send(cmd, now)
        self.state = 'running'

    def _on_running(self, now: float, config: TaskConfig | None) -> None:
        assert self.demo is not None
        obs = self.episode.observe(self.world, judge=self._synchronized())
        cmd = self.demo.update(now, obs)
        self._send(cmd, now)
        if cmd.done:
            self._deadline = now + self.after
            self.state = 'after'

    def _on_after(self, now: float, config: TaskConfig | None) -> None:
        if now < self._deadline:
            return
        self.episode.observe(self.world, judge=self._synchronized())
        self._finish_demo(self.episode.outcome().as_dict())

    def _on_stopping(self, now: float, config: TaskConfig | None) -> None:
        res = self._done()
        if res is None:
            return
        if res is _NO_RESPONSE or not res.success:
            self.get_logger().warning(
                f'recorder did not stop cleanly: {getattr(res, "message", "no response")}')
        elif res.bag_path:
            self.outcomes[-1]['bag_path'] = res.bag_path
        self._next()

    def _synchronized(self) -> bool:
        """Whether the latest object pose and gripper state are from the same moment (within
        ``SYNC_S``): the outcome is judged only on those -- a stick pose older than the gripper
        state (this node starved, a stream held back) paired with the gripper opening at the
        goal once judged a drop from 11 cm up."""
        age = self._grip_t - self._object_t
        if age <= SYNC_S:
            return True
        self._stale.append(age)
        return False

    def _finish_demo(self, outcome: dict[str, Any]) -> None:
        config = self.configs[min(self.index, len(self.configs) - 1)]
        if self._stale:
            self.get_logger().warning(
                f'{config.demo_id}: {len(self._stale)} observation(s) not judged, their object '
                f'pose older than the gripper state by up to {max(self._stale):.3f} s')
            self._stale = []
        msg = conv.demo_outcome(config.demo_id, outcome, _params_msg(config),
                                self.get_clock().now().to_msg(), DemoOutcome)
        self.outcome_pub.publish(msg)
        record = {'demo_id': config.demo_id, **outcome, **config.parameters()}
        if self.demo is not None:
            record['phases'] = [[p, t] for p, t in self.demo.timeline]
        self.outcomes.append(record)
        self.get_logger().info(f'{config.demo_id}: {"success" if msg.success else "FAILED"} - '
                               f'{msg.message}')
        if self._use_recorder and self.state in ('after', 'running', 'begin'):
            req = StopRecording.Request()
            if not self.as_person:
                req.outcome = msg
            self._future = self.stop_client.call_async(req)
            self.state = 'stopping'
            return
        self._next()

    def _next(self) -> None:
        print('lfd-outcome: ' + json.dumps(self.outcomes[-1], default=float), flush=True)
        self.index += 1
        if self.index >= len(self.configs):
            self.state = 'finished'
            self.finished = True
        else:
            self.state = 'wait'


def _until_finished(node: TeleopDemonstratorNode, stop: runtime.StopRequest) -> int:
    """Wait for the last demonstration (or a stop): 0, or 3 when one failed its task."""
    while not stop.is_set() and not node.finished:
        time.sleep(0.05)
    if stop.is_set() or all(o.get('success') for o in node.outcomes):
        return runtime.EXIT_OK
    return runtime.EXIT_FAILED


COMPONENT = runtime.Component(TeleopDemonstratorNode, 'teleop_demonstrator',
                              loop=_until_finished)


def main(args: list[str] | None = None) -> None:
    sys.exit(COMPONENT.run(args))


if __name__ == '__main__':
    main(sys.argv)
